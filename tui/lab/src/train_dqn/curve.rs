//! The learning curve of `sds train dqn`: per-episode CSV and the SVG chart, with the success
//! rate and mean return over the last 100 episodes.

use std::fmt::Write as _;

use sds_dqn::train::EpisodeStats;

use crate::plot::{self, LinePanel, PlotError, Series};

pub(super) fn csv(rows: &[EpisodeStats]) -> String {
    let mut out = String::from(
        "episode,steps,return,success,contacts,epsilon,loss,final_distance,success_rate_100,mean_return_100\n",
    );
    for (i, r) in rows.iter().enumerate() {
        let (rate, mean) = window(&rows[..=i]);
        let _ = writeln!(
            out,
            "{},{},{:.4},{},{},{:.4},{:.6},{:.1},{:.3},{:.4}",
            r.episode,
            r.steps,
            r.ret,
            u8::from(r.success),
            r.contacts,
            r.epsilon,
            r.loss,
            r.final_distance,
            rate,
            mean
        );
    }
    out
}

/// Success rate and mean return over the last 100 episodes of `rows`.
pub(super) fn window(rows: &[EpisodeStats]) -> (f64, f64) {
    let last = &rows[rows.len().saturating_sub(100)..];
    if last.is_empty() {
        return (0.0, 0.0);
    }
    let n = last.len() as f64;
    (last.iter().filter(|r| r.success).count() as f64 / n, last.iter().map(|r| r.ret).sum::<f64>() / n)
}

/// A two-panel learning curve: success rate and mean return over the trailing 100 episodes.
pub(super) fn svg(rows: &[EpisodeStats], title: &str) -> Result<String, PlotError> {
    let series: Vec<(f64, (f64, f64))> = (0..rows.len()).map(|i| (i as f64, window(&rows[..=i]))).collect();
    let (rmin, rmax) = series.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), s| (a.min(s.1.1), b.max(s.1.1)));
    let returns =
        if rmin.is_finite() && rmax > rmin { (rmin, rmax) } else { (rmin.min(0.0) - 1.0, rmin.max(0.0) + 1.0) };
    plot::lines(
        title,
        "episode",
        &[
            LinePanel {
                y_label: "success rate (last 100)",
                y_range: Some((0.0, 1.0)),
                series: vec![Series { label: "success rate", points: series.iter().map(|&(x, v)| (x, v.0)).collect() }],
            },
            LinePanel {
                y_label: "mean return (last 100)",
                y_range: Some(returns),
                series: vec![Series { label: "mean return", points: series.iter().map(|&(x, v)| (x, v.1)).collect() }],
            },
        ],
    )
}
