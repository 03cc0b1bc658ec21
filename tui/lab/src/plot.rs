//! Every SVG the lab writes, on plotters' SVG backend: line charts (learning and loss curves),
//! panels of bars with interval whiskers (tournament metrics) and Fig. 3-style trajectory plots.
//!
//! Plotters escapes text and lays out axes; no font is loaded (the SVG names `sans-serif` and the
//! viewer draws it), so nothing here reads a file or needs a system library.

use plotters::coord::Shift;
use plotters::prelude::*;

/// Colours for series (Okabe-Ito, distinguishable with colour-blindness).
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(0x00, 0x72, 0xB2),
    RGBColor(0xE6, 0x9F, 0x00),
    RGBColor(0x00, 0x9E, 0x73),
    RGBColor(0xCC, 0x79, 0xA7),
    RGBColor(0x56, 0xB4, 0xE9),
    RGBColor(0xD5, 0x5E, 0x00),
    RGBColor(0xF0, 0xE4, 0x42),
    RGBColor(0x99, 0x99, 0x99),
];

const FONT: &str = "sans-serif";

/// A chart could not be drawn (plotters reports its backend's failure; for a string backend
/// that is a bug, but it is an error, not a panic).
#[derive(Debug, thiserror::Error)]
#[error("drawing {what}: {message}")]
pub struct PlotError {
    /// Which chart.
    pub what: String,
    /// Plotters' message.
    pub message: String,
}

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// Runs `draw` on a `w` x `h` SVG and returns the document.
fn svg(
    what: &str,
    (w, h): (u32, u32),
    draw: impl FnOnce(&Area<'_>) -> Result<(), Box<dyn std::error::Error>>,
) -> Result<String, PlotError> {
    let mut out = String::new();
    let failed = |e: &dyn std::fmt::Display| PlotError { what: what.to_string(), message: e.to_string() };
    {
        let root = SVGBackend::with_string(&mut out, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| failed(&e))?;
        draw(&root).map_err(|e| failed(&e))?;
        root.present().map_err(|e| failed(&e))?;
    }
    Ok(out)
}

/// A round axis maximum at or above `x` (1, 2, 2.5 or 5 times a power of ten).
pub fn nice_max(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let step = 10f64.powf(x.log10().floor());
    [1.0, 2.0, 2.5, 5.0, 10.0].iter().map(|m| m * step).find(|&v| v >= x).unwrap_or(10.0 * step)
}

/// One line of a line chart.
pub struct Series<'a> {
    /// Legend entry.
    pub label: &'a str,
    /// The points, x ascending; non-finite ones are skipped.
    pub points: Vec<(f64, f64)>,
}

/// One panel of a line chart.
pub struct LinePanel<'a> {
    /// Its y axis label.
    pub y_label: &'a str,
    /// The y range; `None`: from 0 to a round maximum over the data.
    pub y_range: Option<(f64, f64)>,
    /// Its lines, coloured from [`PALETTE`] in order.
    pub series: Vec<Series<'a>>,
}

/// Panels of lines stacked vertically, sharing the x axis (`x_label`), under `title`.
pub fn lines(title: &str, x_label: &str, panels: &[LinePanel<'_>]) -> Result<String, PlotError> {
    let n = u32::try_from(panels.len().max(1)).unwrap_or(1);
    svg(title, (640, 40 + 260 * n), |root| {
        let body = root.titled(title, (FONT, 15))?;
        for (panel, area) in panels.iter().zip(body.split_evenly((panels.len().max(1), 1))) {
            let finite = || panel.series.iter().flat_map(|s| &s.points).filter(|p| p.0.is_finite() && p.1.is_finite());
            let x_max = finite().map(|p| p.0).fold(1.0, f64::max);
            let x_min = finite().map(|p| p.0).fold(x_max, f64::min).min(0.0);
            let (lo, hi) = panel.y_range.unwrap_or((0.0, nice_max(finite().map(|p| p.1).fold(0.0, f64::max))));
            let hi = if hi > lo { hi } else { lo + 1.0 };
            let mut chart = ChartBuilder::on(&area)
                .margin(8)
                .x_label_area_size(32)
                .y_label_area_size(56)
                .build_cartesian_2d(x_min..x_max, lo..hi)?;
            chart
                .configure_mesh()
                .x_desc(x_label)
                .y_desc(panel.y_label)
                .label_style((FONT, 12))
                .light_line_style(WHITE.mix(0.0))
                .draw()?;
            for (k, s) in panel.series.iter().enumerate() {
                let colour = PALETTE[k % PALETTE.len()];
                let pts = s.points.iter().copied().filter(|p| p.0.is_finite() && p.1.is_finite());
                chart
                    .draw_series(LineSeries::new(pts, colour.stroke_width(2)))?
                    .label(s.label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2)));
            }
            if panel.series.len() > 1 {
                chart
                    .configure_series_labels()
                    .position(SeriesLabelPosition::UpperRight)
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK.mix(0.3))
                    .label_font((FONT, 12))
                    .draw()?;
            }
        }
        Ok(())
    })
}

/// A bar with its 95% interval.
#[derive(Debug, Clone, Copy)]
pub struct Bar {
    /// Its height; a NaN bar is not drawn.
    pub mean: f64,
    /// Interval bounds; drawn as a whisker when both are finite.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
}

/// One panel of a bar chart: a group of bars per x label, a bar per legend entry.
pub struct BarPanel<'a> {
    /// Panel title.
    pub title: &'a str,
    /// A rate (axis 0-100%) or a quantity (axis 0 to a round maximum).
    pub rate: bool,
    /// `bars[group][entry]`, `None` where that pair has no result.
    pub bars: Vec<Vec<Option<Bar>>>,
}

/// Panels of grouped bars, two per row, with a shared legend of `entries` and an optional note.
pub fn bars(
    title: &str,
    groups: &[&str],
    entries: &[&str],
    panels: &[BarPanel<'_>],
    note: Option<&str>,
) -> Result<String, PlotError> {
    let rows = u32::try_from(panels.len().div_ceil(2).max(1)).unwrap_or(1);
    let legend_rows = u32::try_from(entries.len().div_ceil(4)).unwrap_or(1);
    let legend_h = 10 + 18 * legend_rows;
    let (w, h) = (900u32, 30 + legend_h + 250 * rows + 20);
    svg(title, (w, h), |root| {
        let body = root.titled(title, (FONT, 15))?;
        let (legend, rest) = body.split_vertically(legend_h);
        for (k, e) in entries.iter().enumerate() {
            let x = 10 + 220 * i32::try_from(k % 4).unwrap_or(0);
            let y = 4 + 18 * i32::try_from(k / 4).unwrap_or(0);
            legend.draw(&Rectangle::new([(x, y), (x + 12, y + 12)], PALETTE[k % PALETTE.len()].filled()))?;
            legend.draw(&Text::new(e.to_string(), (x + 16, y), (FONT, 12)))?;
        }
        let (grid, foot) = rest.split_vertically(250 * rows);
        for (panel, area) in panels.iter().zip(grid.split_evenly((rows as usize, 2))) {
            bar_panel(&area, groups, entries.len(), panel)?;
        }
        if let Some(note) = note {
            foot.draw(&Text::new(
                note.to_string(),
                (10, 2),
                (FONT, 11).into_font().color(&RGBColor(0x66, 0x66, 0x66)),
            ))?;
        }
        Ok(())
    })
}

fn bar_panel(
    area: &Area<'_>,
    groups: &[&str],
    entries: usize,
    panel: &BarPanel<'_>,
) -> Result<(), Box<dyn std::error::Error>> {
    let drawn = || panel.bars.iter().flatten().flatten().filter(|b| !b.mean.is_nan());
    let top = if panel.rate {
        1.0
    } else {
        nice_max(
            drawn().map(|b| if b.hi.is_finite() { b.hi } else { b.mean }).filter(|v| v.is_finite()).fold(0.0, f64::max),
        )
    };
    let n_groups = groups.len().max(1) as f64;
    let mut chart = ChartBuilder::on(area)
        .caption(panel.title, (FONT, 13))
        .margin(8)
        .x_label_area_size(22)
        .y_label_area_size(48)
        .build_cartesian_2d(0.0..n_groups, 0.0..top)?;
    let rate = panel.rate;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(groups.len().max(1) * 2 + 1)
        .x_label_formatter(&|x| {
            // Labels sit at the middle of each group (x = i + 0.5); other ticks stay blank.
            let i = x - 0.5;
            if (i - i.round()).abs() < 1e-6 && i >= 0.0 {
                groups.get(i.round() as usize).map(|g| (*g).to_string()).unwrap_or_default()
            } else {
                String::new()
            }
        })
        .y_labels(5)
        .y_label_formatter(&|v| if rate { format!("{:.0}%", 100.0 * v) } else { format!("{v}") })
        .label_style((FONT, 11))
        .draw()?;
    let bar_w = (0.8 / entries.max(1) as f64).min(0.4);
    for (gi, group) in panel.bars.iter().enumerate() {
        let left = gi as f64 + (1.0 - bar_w * entries as f64) / 2.0;
        for (ei, bar) in group.iter().enumerate() {
            let Some(b) = bar.filter(|b| !b.mean.is_nan()) else { continue };
            let (x0, x1) = (left + bar_w * ei as f64, left + bar_w * (ei as f64 + 0.9));
            let colour = PALETTE[ei % PALETTE.len()];
            chart.draw_series(std::iter::once(Rectangle::new(
                [(x0, 0.0), (x1, b.mean.clamp(0.0, top))],
                colour.filled(),
            )))?;
            if b.lo.is_finite() && b.hi.is_finite() {
                let (cx, d) = ((x0 + x1) / 2.0, bar_w * 0.15);
                let (lo, hi) = (b.lo.clamp(0.0, top), b.hi.clamp(0.0, top));
                let style = RGBColor(0x22, 0x22, 0x22).stroke_width(1);
                chart.draw_series([
                    PathElement::new(vec![(cx, lo), (cx, hi)], style),
                    PathElement::new(vec![(cx - d, lo), (cx + d, lo)], style),
                    PathElement::new(vec![(cx - d, hi), (cx + d, hi)], style),
                ])?;
            }
        }
    }
    Ok(())
}

/// A path on a trajectory plot.
pub struct Track {
    /// Its points in world coordinates (y up).
    pub points: Vec<(f64, f64)>,
    /// Drawn dashed (a live agent other than the subject) rather than solid (a ghost).
    pub dashed: bool,
}

/// What a trajectory plot shows, in world coordinates (y up).
pub struct TrajectoryPlot<'a> {
    /// Title line.
    pub title: &'a str,
    /// World size.
    pub width: f64,
    /// World height.
    pub height: f64,
    /// Walls as (min, max) corners.
    pub walls: Vec<((f64, f64), (f64, f64))>,
    /// Gems as (centre, radius, colour name).
    pub gems: Vec<((f64, f64), f64, &'static str)>,
    /// The others' paths, coloured from [`PALETTE`].
    pub others: Vec<Track>,
    /// The subject's path, in black.
    pub subject: Vec<(f64, f64)>,
    /// The subject's disc radius (start hollow, end filled).
    pub radius: f64,
    /// The subject's target, drawn as a cross.
    pub target: Option<(f64, f64)>,
}

fn gem_colour(name: &str) -> RGBColor {
    match name {
        "blue" => RGBColor(0x00, 0x00, 0xFF),
        "green" => RGBColor(0x00, 0x80, 0x00),
        _ => RGBColor(0xFF, 0x00, 0x00),
    }
}

/// A Fig. 3-style trajectory plot: walls, gems, the others' paths in colour, the subject's in
/// black from a hollow start disc to a filled end disc.
pub fn trajectory(t: &TrajectoryPlot<'_>) -> Result<String, PlotError> {
    let (w, h) = (t.width.clamp(1.0, 4000.0).round() as u32 + 20, t.height.clamp(1.0, 4000.0).round() as u32 + 44);
    svg(t.title, (w, h), |root| {
        let body = root.titled(t.title, (FONT, 13))?;
        let mut chart = ChartBuilder::on(&body).margin(10).build_cartesian_2d(0.0..t.width, 0.0..t.height)?;
        chart.plotting_area().draw(&Rectangle::new([(0.0, 0.0), (t.width, t.height)], RGBColor(0x33, 0x33, 0x33)))?;
        chart.draw_series(t.walls.iter().map(|&(a, b)| Rectangle::new([a, b], RGBColor(0x55, 0x55, 0x55).filled())))?;
        chart.draw_series(t.gems.iter().map(|&(c, r, name)| {
            let px = chart_px(r, t.width, w);
            Circle::new(c, px, gem_colour(name).mix(0.7).filled())
        }))?;
        for (k, o) in t.others.iter().enumerate() {
            let colour = PALETTE[(k + usize::from(o.dashed) * 3) % PALETTE.len()];
            if o.dashed {
                chart.draw_series(DashedLineSeries::new(o.points.iter().copied(), 4, 3, colour.stroke_width(1)))?;
            } else {
                chart.draw_series(LineSeries::new(o.points.iter().copied(), colour.mix(0.75).stroke_width(1)))?;
            }
        }
        chart.draw_series(LineSeries::new(t.subject.iter().copied(), BLACK.stroke_width(3)))?;
        let r = chart_px(t.radius, t.width, w);
        if let (Some(&first), Some(&last)) = (t.subject.first(), t.subject.last()) {
            chart.draw_series([Circle::new(first, r, WHITE.filled()), Circle::new(first, r, BLACK.stroke_width(2))])?;
            chart.draw_series(std::iter::once(Circle::new(last, r, BLACK.filled())))?;
        }
        if let Some((x, y)) = t.target {
            let d = 7.0 * t.width / f64::from(w.saturating_sub(20).max(1));
            let style = BLACK.stroke_width(2);
            chart.draw_series([
                PathElement::new(vec![(x - d, y - d), (x + d, y + d)], style),
                PathElement::new(vec![(x - d, y + d), (x + d, y - d)], style),
            ])?;
        }
        Ok(())
    })
}

/// A world length in pixels of a plot `w` px wide showing `world_w` world units.
fn chart_px(len: f64, world_w: f64, w: u32) -> u32 {
    let scale = f64::from(w.saturating_sub(20).max(1)) / world_w.max(1.0);
    (len * scale).round().clamp(1.0, 1000.0) as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_maxima_are_round() {
        assert_eq!(nice_max(0.7), 1.0);
        assert_eq!(nice_max(13.0), 20.0);
        assert_eq!(nice_max(230.0), 250.0);
        assert_eq!(nice_max(f64::NAN), 1.0);
    }

    #[test]
    fn text_is_escaped_and_bad_numbers_are_skipped() {
        let s = lines(
            "a <b> & \"c\"",
            "epoch",
            &[LinePanel {
                y_label: "loss",
                y_range: None,
                series: vec![
                    Series { label: "train", points: vec![(0.0, 1.0), (1.0, f64::NAN), (2.0, 0.5)] },
                    Series { label: "validation", points: vec![(0.0, 2.0), (2.0, f64::INFINITY)] },
                ],
            }],
        )
        .unwrap();
        assert!(s.starts_with("<svg") && s.trim_end().ends_with("</svg>"));
        assert!(s.contains("a &lt;b&gt; &amp; &quot;c&quot;"), "{s}");
        assert!(!s.contains("NaN") && !s.contains("inf"), "a bad number reached the SVG");
        assert!(s.contains("validation"));
    }

    #[test]
    fn bars_draw_every_finite_bar_and_whisker() {
        let bar = |mean: f64| Some(Bar { mean, lo: mean - 0.1, hi: mean + 0.1 });
        let s = bars(
            "t",
            &["room-1", "room-2"],
            &["a", "b"],
            &[BarPanel {
                title: "success rate",
                rate: true,
                bars: vec![vec![bar(0.5), bar(f64::NAN)], vec![bar(0.9), None]],
            }],
            Some("note"),
        )
        .unwrap();
        for needle in ["room-1", "room-2", "success rate", "50%", "note"] {
            assert!(s.contains(needle), "{needle} missing");
        }
        // Two bars drawn (the NaN one and the missing one are not) over the white background,
        // the legend's two swatches and the panel's frame.
        let filled = s.matches("fill=\"#0072B2\"").count() + s.matches("fill=\"#E69F00\"").count();
        assert_eq!(filled, 2 + 2, "{s}");
    }
}
