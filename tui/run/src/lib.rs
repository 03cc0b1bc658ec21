//! What every `sds` program shares: the scenario catalogue, the room store, the controller
//! factory, headless runs, room seeding, agent logs, bounded reads and report formatting.
//!
//! No terminal, network or training code lives here; the game (`sds-game`), the SSH server
//! (`sds-serve`) and the lab (`sds-lab`) build on it, and the `sds` binary wires them to a CLI.

pub mod agent_new;
pub mod agentlog;
pub mod agents;
pub mod bounded;
pub mod catalog;
pub mod error;
pub mod progress;
pub mod run;
pub mod seed;
pub mod store;

pub use error::{Error, Result};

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
    use crate::error::{Context as _, Error};

    #[test]
    fn a_cause_is_printed_once() {
        let read = crate::bounded::read_text(std::path::Path::new("/no/such/dir/s.toml"), crate::bounded::Kind::Config);
        let e = read.context("reading scenario /no/such/dir/s.toml").unwrap_err();
        assert_eq!(
            super::error_line(&e),
            "reading scenario /no/such/dir/s.toml: /no/such/dir/s.toml: No such file or directory (os error 2)"
        );
        let plain = Err::<(), _>(Error::Invalid("inner".into())).context("middle").context("outer").unwrap_err();
        assert_eq!(super::error_line(&plain), "outer: middle: inner");
    }
}
