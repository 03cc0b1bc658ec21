//! The terminal game: the app state machine, its screens, keys, the terminal driver, and the
//! sessions `sds play`, `sds watch` and `sds replay` open; plus `sds bench`, which measures it.
//!
//! Only this crate and `sds-serve` name ratatui and crossterm. The app never does IO itself:
//! `term` drives it on a local terminal, `sds-serve` over an SSH channel.

pub mod app;
pub mod bench;
pub mod input;
pub mod session;
pub mod term;
pub mod view;
