//! The learning curve of `sds train dqn`: per-episode CSV and the SVG chart, with the success
//! rate and mean return over the last 100 episodes.

use std::fmt::Write as _;

use sds_dqn::train::EpisodeStats;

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
pub(super) fn svg(rows: &[EpisodeStats], title: &str) -> String {
    let (w, ph, left, top) = (640.0, 200.0, 60.0, 30.0);
    let pw = w - left - 20.0;
    let n = rows.len().max(2) as f64 - 1.0;
    let series: Vec<(f64, f64)> = (0..rows.len()).map(|i| window(&rows[..=i])).collect();
    let (rmin, rmax) = series.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), s| (a.min(s.1), b.max(s.1)));
    let (rmin, rmax) =
        if rmin.is_finite() && rmax > rmin { (rmin, rmax) } else { (rmin.min(0.0) - 1.0, rmin.max(0.0) + 1.0) };
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{}" font-family="sans-serif" font-size="12">"#,
        2.0 * ph + 3.0 * top
    );
    let _ = writeln!(
        s,
        r#"<rect width="100%" height="100%" fill="white"/><text x="{left}" y="18">{}</text>"#,
        title.replace('&', "&amp;").replace('<', "&lt;")
    );
    for (panel, label, lo, hi) in [(0, "success rate (last 100)", 0.0, 1.0), (1, "mean return (last 100)", rmin, rmax)]
    {
        let y0 = top + f64::from(panel) * (ph + top);
        let _ = writeln!(s, r##"<rect x="{left}" y="{y0}" width="{pw}" height="{ph}" fill="none" stroke="#999"/>"##);
        let _ = writeln!(s, r#"<text x="{}" y="{}">{label}</text>"#, left + 5.0, y0 + 14.0);
        let _ =
            writeln!(s, r#"<text x="5" y="{}">{hi:.2}</text><text x="5" y="{}">{lo:.2}</text>"#, y0 + 10.0, y0 + ph);
        let pts: Vec<String> = series
            .iter()
            .enumerate()
            .map(|(i, v)| {
                let val = if panel == 0 { v.0 } else { v.1 };
                let x = left + pw * i as f64 / n;
                let y = y0 + ph - ph * ((val - lo) / (hi - lo)).clamp(0.0, 1.0);
                format!("{x:.1},{y:.1}")
            })
            .collect();
        let _ =
            writeln!(s, r##"<polyline fill="none" stroke="#0072B2" stroke-width="1.5" points="{}"/>"##, pts.join(" "));
    }
    let _ = writeln!(
        s,
        r#"<text x="{left}" y="{}">episode 0 … {}</text>"#,
        2.0 * ph + 2.5 * top,
        rows.len().saturating_sub(1)
    );
    s.push_str("</svg>\n");
    s
}
