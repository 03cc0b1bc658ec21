//! The `sds` binary driven as a user drives it: the CLI, hostile files, the figures, Python agents, SSH (russh and OpenSSH) and the terminal in tmux.
//!
//! One test binary for the crate (each file a module), so the integration tests link once.

mod cli;
mod figures;
mod hostile;
mod python_agent;
mod serve;
mod serve_openssh;
mod tmux;
