//! The `sds` application: the terminal game, scenario catalogue, room store, headless runs, benchmarks.
//!
//! The binary (`main.rs`) only parses arguments and calls into these modules.

pub mod agent_new;
pub mod agentlog;
pub mod agents;
pub mod app;
pub mod bench;
pub mod bounded;
pub mod catalog;
pub mod ethucy;
pub mod eval_predictor;
pub mod input;
pub mod play;
pub mod progress;
pub mod run;
pub mod serve;
pub mod store;
pub mod term;
pub mod tournament;
pub mod train_dqn;
pub mod train_predictor;
pub mod view;

/// An error and its causes on one line, as `sds` prints it: `context: error: cause`, leaving out
/// a cause the link before it already ends with (errors that show their source in their own
/// message, as most `thiserror` types here do, would otherwise print it twice).
pub fn error_line(error: &(dyn std::error::Error + 'static)) -> String {
    let mut line = String::new();
    let mut cause = Some(error);
    while let Some(e) = cause {
        let text = e.to_string();
        if !line.ends_with(&text) {
            if !line.is_empty() {
                line.push_str(": ");
            }
            line.push_str(&text);
        }
        cause = e.source();
    }
    line
}

#[cfg(test)]
mod tests {
    use anyhow::Context as _;

    #[test]
    fn a_cause_is_printed_once() {
        let read = crate::bounded::read_text(std::path::Path::new("/no/such/dir/s.toml"), crate::bounded::Kind::Config);
        let e = read.context("reading scenario /no/such/dir/s.toml").unwrap_err();
        assert_eq!(
            super::error_line(e.as_ref()),
            "reading scenario /no/such/dir/s.toml: /no/such/dir/s.toml: No such file or directory (os error 2)"
        );
        let plain = anyhow::anyhow!("inner").context("middle").context("outer");
        assert_eq!(super::error_line(plain.as_ref()), "outer: middle: inner");
    }
}
