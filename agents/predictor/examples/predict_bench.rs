//! Times `RnnPredictor::predict` for 11 goal-revealed agents (plus the observer) per tick.
//!
//! `cargo run --release -p sds-predictor --example predict_bench`

use std::time::Instant;

use sds_planning::predict::{History, Predictor};
use sds_planning::{GoalKind, Seen, State};
use sds_predictor::features::FeatureConfig;
use sds_predictor::model::{GoalScope, PredictorModel};
use sds_predictor::rnn::{ModelSet, RnnPredictor};

fn main() {
    let mut h = History::new(60);
    let observe = |t: u64, h: &mut History| {
        let s = |i: u32| {
            let a = f64::from(i) * 0.5 + t as f64 * 0.01;
            let goal = Some(GoalKind::SOCIAL[i as usize % 5]);
            Seen {
                tick: t,
                state: State { x: 300.0 + 150.0 * a.cos(), y: 300.0 + 150.0 * a.sin(), theta: 0.0 },
                last_action: Some((1.0, 0.5)),
                radius: 10.0,
                goal,
                ghost: false,
            }
        };
        h.observe_self(Seen { goal: None, ..s(99) });
        h.observe(t, (0..11).map(|i| (i, s(i))));
    };
    for t in 0..60 {
        observe(t, &mut h);
    }
    let m = PredictorModel::new(FeatureConfig::conditioned(), GoalScope::Conditioned, 1);
    let x: Vec<f32> =
        (0..11 * m.features().window_len()).map(|i| [300.0, 250.0, 0.5, 0.8, 1.0, 0.5, 600.0][i % 7]).collect();
    let start = Instant::now();
    for _ in 0..50 {
        std::hint::black_box(m.predict_raw(&x, 11));
    }
    println!("network alone, batch 11: {:.3} ms", start.elapsed().as_secs_f64() * 1e3 / 50.0);
    let start = Instant::now();
    for _ in 0..50 {
        for _ in 0..11 {
            std::hint::black_box(m.predict_raw(&x[..m.features().window_len()], 1));
        }
    }
    println!("network alone, 11 × batch 1: {:.3} ms", start.elapsed().as_secs_f64() * 1e3 / 50.0);
    for refresh in [1usize, 2, 6] {
        let mut rnn = RnnPredictor::with_refresh(ModelSet::from_blobs(&[m.to_bytes()]).unwrap_or_default(), refresh);
        let mut hh = h.clone();
        let start = Instant::now();
        let n = 120;
        for t in 60..60 + n {
            observe(t, &mut hh);
            std::hint::black_box(rnn.predict(&hh, 60));
        }
        let per = start.elapsed().as_secs_f64() * 1e3 / n as f64;
        println!("refresh {refresh}: {per:.3} ms per tick, {} forward passes in {n} ticks", rnn.forward_passes);
    }
}
