//! Raw terminal bytes from an SSH channel decoded into key events: a pure, streaming state machine.
//!
//! A remote terminal sends what its user types as bytes: plain characters, C0 controls, and escape
//! sequences for arrows and function keys (`ESC [ A`, `ESC O A`, `ESC [ 1 ; 5 C`, `ESC [ 3 ~`).
//! A sequence may arrive split across packets, so the parser keeps the unfinished part between
//! calls; a lone Esc is only known once no continuation follows, so the driver calls
//! [`Parser::timeout`] after [`ESC_TIMEOUT`] of silence. Malformed input is dropped, never an error,
//! and the buffered state is bounded.

use std::time::Duration;

use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyEventState, KeyModifiers};

/// How long an unfinished escape sequence waits for its continuation before it counts as Esc.
pub const ESC_TIMEOUT: Duration = Duration::from_millis(100);

/// Longest escape sequence kept; longer ones are malformed and discarded.
const MAX_SEQUENCE: usize = 32;

/// Where the parser is inside the byte stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
enum State {
    /// Between keys.
    #[default]
    Ground,
    /// After ESC.
    Escape,
    /// After `ESC [`: parameters until a final byte.
    Csi,
    /// After `ESC O`: one final byte.
    Ss3,
    /// Inside a sequence that grew too long: skip to its final byte.
    Discard,
    /// Inside a multi-byte UTF-8 character, with this many continuation bytes to come.
    Utf8(u8),
}

/// The streaming decoder; one per connection.
#[derive(Debug, Clone, Default)]
pub struct Parser {
    state: State,
    /// Bytes of the sequence or character being decoded (at most [`MAX_SEQUENCE`]).
    buf: Vec<u8>,
}

fn key(code: KeyCode, modifiers: KeyModifiers) -> KeyEvent {
    KeyEvent { code, modifiers, kind: KeyEventKind::Press, state: KeyEventState::NONE }
}

/// The modifiers of an xterm parameter (`1;5` is Ctrl): 1 + bit field of shift, alt, ctrl.
fn modifiers_from(param: Option<u32>) -> KeyModifiers {
    let bits = param.unwrap_or(1).saturating_sub(1);
    let mut m = KeyModifiers::NONE;
    if bits & 1 != 0 {
        m |= KeyModifiers::SHIFT;
    }
    if bits & 2 != 0 {
        m |= KeyModifiers::ALT;
    }
    if bits & 4 != 0 {
        m |= KeyModifiers::CONTROL;
    }
    m
}

/// Decodes a complete CSI sequence: `params` are the bytes between `ESC [` and `last`.
fn csi(params: &[u8], last: u8) -> Option<KeyEvent> {
    // Private sequences (`ESC [ <`, `ESC [ ?`: mouse, replies) carry no key we use.
    if params.first().is_some_and(|b| matches!(b, b'<' | b'=' | b'>' | b'?')) {
        return None;
    }
    let text = std::str::from_utf8(params).ok()?;
    let mut numbers = text.split(';').map(|p| p.parse::<u32>().ok());
    let first = numbers.next().flatten();
    let mods = modifiers_from(numbers.next().flatten());
    let code = match last {
        b'A' => KeyCode::Up,
        b'B' => KeyCode::Down,
        b'C' => KeyCode::Right,
        b'D' => KeyCode::Left,
        b'H' => KeyCode::Home,
        b'F' => KeyCode::End,
        b'Z' => return Some(key(KeyCode::BackTab, KeyModifiers::SHIFT)),
        b'P' => KeyCode::F(1),
        b'Q' => KeyCode::F(2),
        b'R' => KeyCode::F(3),
        b'S' => KeyCode::F(4),
        b'~' => match first? {
            1 | 7 => KeyCode::Home,
            2 => KeyCode::Insert,
            3 => KeyCode::Delete,
            4 | 8 => KeyCode::End,
            5 => KeyCode::PageUp,
            6 => KeyCode::PageDown,
            n @ 11..=15 => KeyCode::F((n - 10) as u8),
            n @ 17..=21 => KeyCode::F((n - 11) as u8),
            n @ 23..=24 => KeyCode::F((n - 12) as u8),
            _ => return None,
        },
        _ => return None,
    };
    Some(key(code, mods))
}

/// Decodes a single byte in the ground state that is not part of a longer unit.
fn control_or_ascii(b: u8) -> Option<KeyEvent> {
    Some(match b {
        b'\r' | b'\n' => key(KeyCode::Enter, KeyModifiers::NONE),
        b'\t' => key(KeyCode::Tab, KeyModifiers::NONE),
        0x7f | 0x08 => key(KeyCode::Backspace, KeyModifiers::NONE),
        0x00 => key(KeyCode::Char(' '), KeyModifiers::CONTROL),
        0x01..=0x1a => key(KeyCode::Char((b - 1 + b'a') as char), KeyModifiers::CONTROL),
        0x1c..=0x1f => return None,
        0x20..=0x7e => key(KeyCode::Char(b as char), KeyModifiers::NONE),
        _ => return None,
    })
}

/// Length of a UTF-8 character from its first byte, if it starts one of two or more bytes.
fn utf8_len(b: u8) -> Option<u8> {
    match b {
        0xc2..=0xdf => Some(1),
        0xe0..=0xef => Some(2),
        0xf0..=0xf4 => Some(3),
        _ => None,
    }
}

impl Parser {
    /// A parser between keys.
    pub fn new() -> Self {
        Self::default()
    }

    /// True while an unfinished sequence waits for more bytes (the driver then arms the timeout).
    pub fn is_pending(&self) -> bool {
        self.state != State::Ground
    }

    /// Decodes `bytes`, appending complete key presses to `out`.
    pub fn feed(&mut self, bytes: &[u8], out: &mut Vec<KeyEvent>) {
        for &b in bytes {
            self.byte(b, out);
        }
    }

    /// No continuation came: an unfinished sequence is resolved (a lone ESC is the Esc key).
    pub fn timeout(&mut self, out: &mut Vec<KeyEvent>) {
        match self.state {
            State::Escape => out.push(key(KeyCode::Esc, KeyModifiers::NONE)),
            // `ESC [` or `ESC O` alone: Alt+[ or Alt+O, as terminals do.
            State::Csi if self.buf.is_empty() => out.push(key(KeyCode::Char('['), KeyModifiers::ALT)),
            State::Ss3 => out.push(key(KeyCode::Char('O'), KeyModifiers::ALT)),
            _ => {}
        }
        self.reset();
    }

    fn reset(&mut self) {
        self.state = State::Ground;
        self.buf.clear();
    }

    fn byte(&mut self, b: u8, out: &mut Vec<KeyEvent>) {
        match self.state {
            State::Ground => self.ground(b, out),
            State::Escape => match b {
                b'[' => self.state = State::Csi,
                b'O' => self.state = State::Ss3,
                // ESC ESC: the first was a lone Esc, the second starts again.
                0x1b => out.push(key(KeyCode::Esc, KeyModifiers::NONE)),
                0x20..=0x7e => {
                    out.push(key(KeyCode::Char(b as char), KeyModifiers::ALT));
                    self.reset();
                }
                _ => {
                    out.push(key(KeyCode::Esc, KeyModifiers::NONE));
                    self.reset();
                    self.ground(b, out);
                }
            },
            State::Csi => match b {
                0x20..=0x3f => {
                    self.buf.push(b);
                    if self.buf.len() > MAX_SEQUENCE {
                        self.buf.clear();
                        self.state = State::Discard;
                    }
                }
                0x40..=0x7e => {
                    if let Some(k) = csi(&self.buf, b) {
                        out.push(k);
                    }
                    self.reset();
                }
                // A control byte cannot be inside a sequence: drop the sequence, keep the byte.
                _ => {
                    self.reset();
                    self.ground(b, out);
                }
            },
            State::Ss3 => {
                let code = match b {
                    b'A' => Some(KeyCode::Up),
                    b'B' => Some(KeyCode::Down),
                    b'C' => Some(KeyCode::Right),
                    b'D' => Some(KeyCode::Left),
                    b'H' => Some(KeyCode::Home),
                    b'F' => Some(KeyCode::End),
                    b'M' => Some(KeyCode::Enter),
                    b'P'..=b'S' => Some(KeyCode::F(b - b'P' + 1)),
                    _ => None,
                };
                if let Some(code) = code {
                    out.push(key(code, KeyModifiers::NONE));
                }
                self.reset();
            }
            State::Discard => {
                if (0x40..=0x7e).contains(&b) {
                    self.reset();
                } else if !(0x20..=0x3f).contains(&b) {
                    self.reset();
                    self.ground(b, out);
                }
            }
            State::Utf8(left) => {
                if b & 0xc0 != 0x80 {
                    // A broken character: drop it and read this byte afresh.
                    self.reset();
                    self.ground(b, out);
                    return;
                }
                self.buf.push(b);
                if left > 1 {
                    self.state = State::Utf8(left - 1);
                    return;
                }
                if let Some(c) = std::str::from_utf8(&self.buf).ok().and_then(|s| s.chars().next()) {
                    out.push(key(KeyCode::Char(c), KeyModifiers::NONE));
                }
                self.reset();
            }
        }
    }

    fn ground(&mut self, b: u8, out: &mut Vec<KeyEvent>) {
        if b == 0x1b {
            self.state = State::Escape;
        } else if let Some(n) = utf8_len(b) {
            self.buf.clear();
            self.buf.push(b);
            self.state = State::Utf8(n);
        } else if let Some(k) = control_or_ascii(b) {
            out.push(k);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn keys(chunks: &[&[u8]], timeout: bool) -> Vec<KeyEvent> {
        let mut p = Parser::new();
        let mut out = Vec::new();
        for c in chunks {
            p.feed(c, &mut out);
        }
        if timeout {
            p.timeout(&mut out);
        }
        out
    }

    fn check(chunks: &[&[u8]], expected: &[(KeyCode, KeyModifiers)]) {
        let got: Vec<(KeyCode, KeyModifiers)> = keys(chunks, true).iter().map(|k| (k.code, k.modifiers)).collect();
        assert_eq!(got, expected, "input {chunks:?}");
    }

    const N: KeyModifiers = KeyModifiers::NONE;

    #[test]
    fn arrows_in_both_cursor_modes() {
        check(
            &[b"\x1b[A\x1b[B\x1b[C\x1b[D"],
            &[(KeyCode::Up, N), (KeyCode::Down, N), (KeyCode::Right, N), (KeyCode::Left, N)],
        );
        check(&[b"\x1bOA\x1bOD"], &[(KeyCode::Up, N), (KeyCode::Left, N)]);
    }

    #[test]
    fn wasd_and_controls() {
        check(
            &[b"wAsd q"],
            &[
                (KeyCode::Char('w'), N),
                (KeyCode::Char('A'), N),
                (KeyCode::Char('s'), N),
                (KeyCode::Char('d'), N),
                (KeyCode::Char(' '), N),
                (KeyCode::Char('q'), N),
            ],
        );
        check(
            &[b"\x03\r\x7f"],
            &[(KeyCode::Char('c'), KeyModifiers::CONTROL), (KeyCode::Enter, N), (KeyCode::Backspace, N)],
        );
    }

    #[test]
    fn sequences_split_across_packets() {
        check(&[b"\x1b", b"[", b"A"], &[(KeyCode::Up, N)]);
        check(&[b"x\x1b[1;", b"5C"], &[(KeyCode::Char('x'), N), (KeyCode::Right, KeyModifiers::CONTROL)]);
        check(&[b"\xc3", b"\xa9"], &[(KeyCode::Char('é'), N)]);
    }

    #[test]
    fn a_lone_escape_needs_the_timeout() {
        assert!(keys(&[b"\x1b"], false).is_empty());
        check(&[b"\x1b"], &[(KeyCode::Esc, N)]);
        check(&[b"\x1b\x1b"], &[(KeyCode::Esc, N), (KeyCode::Esc, N)]);
        check(&[b"\x1bq"], &[(KeyCode::Char('q'), KeyModifiers::ALT)]);
    }

    #[test]
    fn tilde_keys_and_unknown_sequences() {
        check(&[b"\x1b[3~\x1b[15~\x1b[99~\x1b[<0;1;1M"], &[(KeyCode::Delete, N), (KeyCode::F(5), N)]);
    }

    #[test]
    fn malformed_bytes_are_dropped() {
        check(&[b"\xff\xc3a\x80"], &[(KeyCode::Char('a'), N)]);
        let long = [b"\x1b[".as_slice(), &[b'1'; 100], b"Aw"].concat();
        check(&[&long], &[(KeyCode::Char('w'), N)]);
    }

    proptest! {
        #[test]
        fn arbitrary_bytes_never_panic_and_splitting_does_not_matter(
            bytes in proptest::collection::vec(any::<u8>(), 0..200),
            cut in 0usize..200,
        ) {
            let cut = cut.min(bytes.len());
            let whole = keys(&[&bytes], true);
            let split = keys(&[&bytes[..cut], &bytes[cut..]], true);
            prop_assert_eq!(whole, split);
            let mut p = Parser::new();
            let mut out = Vec::new();
            p.feed(&bytes, &mut out);
            prop_assert!(p.buf.len() <= MAX_SEQUENCE + 4);
        }
    }
}
