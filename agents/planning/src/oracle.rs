//! An analysis bound, never a default: a [`Predictor`] that reads the replayed walkers' true
//! future from their recordings (the host's `oracle-ghosts` asset, packed by
//! the core's `oracle` module), so an experiment can show how much any forecast could buy.
//!
//! A neighbour is matched to a recorded track by its exact position on the tick it is first
//! seen; live agents match no track and are predicted at constant velocity.

use std::fmt;

use crate::geometry::P2;
use crate::predict::{ConstantVelocity, History, Prediction, Predictor};

/// The magic the asset starts with (the core's `ORACLE_MAGIC`).
const MAGIC: &[u8; 8] = b"SDSORCL1";

/// Why an oracle asset cannot be read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OracleError(String);

impl fmt::Display for OracleError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "oracle asset: {}", self.0)
    }
}

impl std::error::Error for OracleError {}

/// One recorded track: the tick of its first frame and the centre at each tick from there.
#[derive(Debug, Clone, PartialEq)]
struct Track {
    start: u64,
    points: Vec<P2>,
}

impl Track {
    fn at(&self, tick: u64) -> Option<P2> {
        let k = usize::try_from(tick.checked_sub(self.start)?).ok()?;
        self.points.get(k).copied()
    }
}

/// The true-future predictor.
#[derive(Debug, Clone, Default)]
pub struct Oracle {
    tracks: Vec<Track>,
    /// Neighbour id → matched track (`None`: tried and found none, so a live agent).
    matched: Vec<(u32, Option<usize>)>,
}

struct Reader<'a>(&'a [u8]);

impl Reader<'_> {
    fn take<const N: usize>(&mut self, what: &str) -> Result<[u8; N], OracleError> {
        if self.0.len() < N {
            return Err(OracleError(format!("truncated in {what}")));
        }
        let (head, rest) = self.0.split_at(N);
        self.0 = rest;
        Ok(head.try_into().unwrap_or([0; N]))
    }
}

impl Oracle {
    /// Reads the packed tracks.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, OracleError> {
        let mut r = Reader(bytes);
        if &r.take::<8>("the magic")? != MAGIC {
            return Err(OracleError("not an oracle asset (bad magic)".into()));
        }
        let count = u32::from_le_bytes(r.take("the track count")?) as usize;
        let mut tracks = Vec::with_capacity(count.min(bytes.len() / 12));
        for t in 0..count {
            let start = u64::from_le_bytes(r.take("a start tick")?);
            let n = u32::from_le_bytes(r.take("a frame count")?) as usize;
            if r.0.len() / 16 < n {
                return Err(OracleError(format!("track {t}: {n} frames announced, fewer present")));
            }
            let mut points = Vec::with_capacity(n);
            for _ in 0..n {
                let x = f64::from_le_bytes(r.take("a frame")?);
                let y = f64::from_le_bytes(r.take("a frame")?);
                if !(x.is_finite() && y.is_finite()) {
                    return Err(OracleError(format!("track {t}: a non-finite position")));
                }
                points.push(P2::new(x, y));
            }
            tracks.push(Track { start, points });
        }
        if !r.0.is_empty() {
            return Err(OracleError(format!("{} bytes after the last track", r.0.len())));
        }
        Ok(Self { tracks, matched: Vec::new() })
    }

    fn track_of(&mut self, id: u32, tick: u64, at: P2) -> Option<usize> {
        if let Some(&(_, t)) = self.matched.iter().find(|(i, _)| *i == id) {
            return t;
        }
        // Replayed poses are copied from the recording, so the match is exact.
        let t = self.tracks.iter().position(|tr| tr.at(tick).is_some_and(|p| p.distance(at) < 1e-9));
        self.matched.push((id, t));
        t
    }
}

impl Predictor for Oracle {
    fn name(&self) -> &'static str {
        "oracle"
    }

    fn predict(&mut self, history: &History, horizon: usize) -> Vec<Prediction> {
        let tick = history.tick();
        let mut cv = ConstantVelocity;
        cv.predict(history, horizon)
            .into_iter()
            .map(|p| {
                let Some((_, track)) = history.current().find(|(id, _)| *id == p.id) else { return p };
                let now = track[track.len() - 1].state;
                let Some(t) = self.track_of(p.id, tick, P2::new(now.x, now.y)) else { return p };
                let tr = &self.tracks[t];
                // The forecast stops where the recording does: the walker then leaves the world.
                let positions: Vec<P2> = (1..=horizon as u64).map_while(|d| tr.at(tick + d)).collect();
                Prediction { actions: vec![(0.0, 0.0); positions.len()], positions, ..p }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mpc::State;
    use crate::predict::Seen;

    fn pack(tracks: &[(u64, Vec<(f64, f64)>)]) -> Vec<u8> {
        let mut out = MAGIC.to_vec();
        out.extend_from_slice(&(tracks.len() as u32).to_le_bytes());
        for (start, pts) in tracks {
            out.extend_from_slice(&start.to_le_bytes());
            out.extend_from_slice(&(pts.len() as u32).to_le_bytes());
            for (x, y) in pts {
                out.extend_from_slice(&x.to_le_bytes());
                out.extend_from_slice(&y.to_le_bytes());
            }
        }
        out
    }

    fn seen(tick: u64, x: f64, y: f64) -> Seen {
        Seen {
            tick,
            state: State { x, y, theta: 0.0 },
            last_action: Some((2.0, 0.0)),
            radius: 10.0,
            goal: None,
            ghost: true,
        }
    }

    #[test]
    fn reads_the_recorded_future_and_stops_where_the_recording_ends() {
        let walk: Vec<(f64, f64)> = (0..5).map(|k| (100.0, 100.0 + 3.0 * k as f64)).collect();
        let mut o = Oracle::from_bytes(&pack(&[(10, walk)])).unwrap();
        let mut h = History::new(4);
        h.observe(11, [(7, seen(11, 100.0, 103.0))]);
        let p = o.predict(&h, 6);
        let ys: Vec<f64> = p[0].positions.iter().map(|q| q.y).collect();
        assert_eq!(ys, vec![106.0, 109.0, 112.0]);
    }

    #[test]
    fn an_unmatched_neighbour_is_predicted_at_constant_velocity() {
        let mut o = Oracle::from_bytes(&pack(&[(0, vec![(5.0, 5.0)])])).unwrap();
        let mut h = History::new(4);
        h.observe(0, [(3, seen(0, 50.0, 50.0))]);
        let p = o.predict(&h, 2);
        assert_eq!(p[0].positions, vec![P2::new(52.0, 50.0), P2::new(54.0, 50.0)]);
    }

    #[test]
    fn bad_assets_are_errors() {
        assert!(Oracle::from_bytes(b"nope").is_err());
        let mut b = pack(&[(0, vec![(1.0, 2.0)])]);
        b.truncate(b.len() - 3);
        assert!(Oracle::from_bytes(&b).unwrap_err().to_string().contains("fewer present"));
        let nan = pack(&[(0, vec![(f64::NAN, 2.0)])]);
        assert!(Oracle::from_bytes(&nan).is_err());
    }
}
