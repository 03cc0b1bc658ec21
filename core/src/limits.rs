//! The ranges every number entering the simulator must fall in, and the one check that enforces them.
//!
//! Parsers (scenarios, maps, recordings, ETH/UCY imports) and the binary (CLI flags, tournament
//! settings) call [`check`] with one of these ranges, so a value is refused where it enters and
//! the error names the field; `docs/FORMATS.md` states each range beside its field. The same
//! ranges guard what the program writes (see `Recording::check`), so nothing saved is refused
//! when read back.

/// Largest world side in pixels: keeps the broad-phase grid (20 px cells) under a million cells.
pub const MAX_WORLD_SIZE: f64 = 10_000.0;
/// Most walls, rooms (each) in a map: every wall is tested on every move.
pub const MAX_WALLS: usize = 10_000;
/// Most agents a scenario may make, after expanding `count`, and most `[[agents]]` entries.
pub const MAX_AGENTS: usize = 10_000;
/// Longest episode in seconds (one day), so tick counts stay far from overflow.
pub const MAX_TIME_LIMIT: f64 = 86_400.0;
/// Longest episode in ticks at 60 Hz.
pub const MAX_TICKS: u64 = 86_400 * 60;
/// Largest agent or gem radius in pixels (exclusive for agents).
pub const MAX_RADIUS: f64 = 100.0;
/// Largest grid step in pixels per move.
pub const MAX_GRID_STEP: f64 = 100.0;
/// Largest distance threshold in `[rules]`, in pixels: the diagonal of the largest world.
pub const MAX_DISTANCE: f64 = 15_000.0;
/// Longest hold in `[rules]`, in seconds.
pub const MAX_HOLD: f64 = 3_600.0;
/// Largest sandbox memory cap in MiB.
pub const MAX_MEMORY_MIB: u32 = 4_096;
/// How far outside `[0, MAX_WORLD_SIZE]` a recorded position may lie (imported real tracks can
/// leave the drawn world, and ghosts never collide with walls).
pub const RECORDING_MARGIN: f64 = MAX_WORLD_SIZE;

/// A closed or half-open interval for [`check`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// Whether `lo` itself is allowed.
    pub lo_inclusive: bool,
    /// Whether `hi` itself is allowed.
    pub hi_inclusive: bool,
}

impl Range {
    /// `[lo, hi]`.
    pub const fn closed(lo: f64, hi: f64) -> Self {
        Self { lo, hi, lo_inclusive: true, hi_inclusive: true }
    }

    /// `(lo, hi]`: the usual "positive, at most" range.
    pub const fn positive_up_to(hi: f64) -> Self {
        Self { lo: 0.0, hi, lo_inclusive: false, hi_inclusive: true }
    }

    /// `(lo, hi)`.
    pub const fn open(lo: f64, hi: f64) -> Self {
        Self { lo, hi, lo_inclusive: false, hi_inclusive: false }
    }

    /// True when `v` is finite and inside.
    pub fn contains(&self, v: f64) -> bool {
        v.is_finite()
            && (if self.lo_inclusive { v >= self.lo } else { v > self.lo })
            && (if self.hi_inclusive { v <= self.hi } else { v < self.hi })
    }
}

impl std::fmt::Display for Range {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let open = if self.lo_inclusive { '[' } else { '(' };
        let close = if self.hi_inclusive { ']' } else { ')' };
        write!(f, "{open}{}, {}{close}", self.lo, self.hi)
    }
}

/// World width and height, px.
pub const WORLD_SIZE: Range = Range::closed(1.0, MAX_WORLD_SIZE);
/// Agent radius, px.
pub const RADIUS: Range = Range::open(0.0, MAX_RADIUS);
/// Gem radius, px.
pub const GEM_RADIUS: Range = Range::positive_up_to(MAX_RADIUS);
/// Grid step, px per move.
pub const GRID_STEP: Range = Range::positive_up_to(MAX_GRID_STEP);
/// Headings given in files, degrees (wrapped to [-180, 180) on reading).
pub const HEADING: Range = Range::closed(-360.0, 360.0);
/// Distance thresholds of `[rules]`, px.
pub const DISTANCE: Range = Range::positive_up_to(MAX_DISTANCE);
/// Holds of `[rules]`, seconds.
pub const HOLD: Range = Range::positive_up_to(MAX_HOLD);
/// `time_limit`, seconds: at least one tick.
pub const TIME_LIMIT: Range = Range::closed(1.0 / 60.0, MAX_TIME_LIMIT);
/// A recorded coordinate, px.
pub const RECORDED_COORDINATE: Range = Range::closed(-RECORDING_MARGIN, MAX_WORLD_SIZE + RECORDING_MARGIN);

/// Checks that `v` is finite and inside `range`; the error reads `{field}: must be ... in {range}, got {v}`.
pub fn check(field: &str, v: f64, range: Range) -> Result<f64, String> {
    if range.contains(v) { Ok(v) } else { Err(format!("{field}: must be a finite number in {range}, got {v}")) }
}

/// Checks an integer count against `lo..=hi`.
pub fn check_count(field: &str, v: u64, lo: u64, hi: u64) -> Result<u64, String> {
    if (lo..=hi).contains(&v) { Ok(v) } else { Err(format!("{field}: must be between {lo} and {hi}, got {v}")) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_refuse_non_finite_and_bounds() {
        assert!(check("r", f64::NAN, RADIUS).is_err());
        assert!(check("r", f64::INFINITY, DISTANCE).is_err());
        assert!(check("r", 0.0, RADIUS).is_err());
        assert!(check("r", 100.0, RADIUS).is_err());
        assert!(check("r", 100.0, GEM_RADIUS).is_ok());
        assert_eq!(check("w", 1e7, WORLD_SIZE).unwrap_err(), "w: must be a finite number in [1, 10000], got 10000000");
        assert!(check_count("n", 0, 1, 5).is_err());
    }
}
