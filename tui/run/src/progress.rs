//! Progress bars for the long commands (tournaments, trainers), through indicatif: drawn on
//! stderr only when it is a terminal, never with `--quiet`, and redrawn at most 10 times a second.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle};

/// The counting bar: `{prefix}` is the unit, `{per_min}` a key of [`bar`]'s style.
const BAR: &str = "[{bar:24}] {pos}/{len} {prefix}  {per_min}/min  eta {eta_precise}  {msg}";
/// The status bar of a trainer: its message is the epoch line.
const STATUS: &str = "[{bar:16}] {msg}  {elapsed}";

/// A bar over `total` steps of `unit` (for example "episodes"), starting at `done` (steps a
/// resumed run already has, which do not count toward the rate). Hidden when `quiet` or when
/// stderr is not a terminal, so log files get no control characters.
#[must_use]
pub fn bar(total: u64, done: u64, unit: &str, quiet: bool) -> ProgressBar {
    let target = if quiet { ProgressDrawTarget::hidden() } else { ProgressDrawTarget::stderr_with_hz(10) };
    let bar = ProgressBar::with_draw_target(Some(total), target).with_position(done);
    let style = ProgressStyle::with_template(BAR)
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("#-")
        .with_key("per_min", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
            let _ = write!(w, "{:.1}", s.per_sec() * 60.0);
        });
    bar.set_style(style);
    bar.set_prefix(unit.to_owned());
    bar.reset_eta();
    bar
}

/// A bar whose whole content is the message (a trainer's epoch line), with the elapsed time.
#[must_use]
pub fn status(total: u64, quiet: bool) -> ProgressBar {
    let target = if quiet { ProgressDrawTarget::hidden() } else { ProgressDrawTarget::stderr_with_hz(10) };
    let bar = ProgressBar::with_draw_target(Some(total), target);
    let style =
        ProgressStyle::with_template(STATUS).unwrap_or_else(|_| ProgressStyle::default_bar()).progress_chars("#-");
    bar.set_style(style);
    bar
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quiet_bar_is_hidden_and_still_counts() {
        let b = bar(10, 3, "episodes", true);
        assert!(b.is_hidden());
        b.inc(2);
        assert_eq!(b.position(), 5);
        assert_eq!(b.length(), Some(10));
        let s = status(4, true);
        assert!(s.is_hidden());
    }

    #[test]
    fn the_templates_parse() {
        // A template that does not parse would silently fall back to indicatif's default look.
        assert!(ProgressStyle::with_template(BAR).is_ok());
        assert!(ProgressStyle::with_template(STATUS).is_ok());
        assert_eq!(bar(1, 0, "episodes", true).prefix(), "episodes");
    }
}
