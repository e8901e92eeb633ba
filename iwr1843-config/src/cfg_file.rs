//! A whole `.cfg` file: commands, `%` comments and blank lines, each with its line number.

use std::fmt;

use crate::{CliCommand, num::ArgKind};

/// The longest line accepted, in characters. The firmware reads at most 255 bytes per line; TI's
/// files stay far below this, so anything longer is not a configuration.
pub const MAX_LINE_CHARS: usize = 10_000;

/// Why a `.cfg` text could not be parsed. Line numbers count from 1.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ParseError {
    /// The file holds no command at all.
    #[error("the configuration is empty: expected at least one command")]
    Empty,
    /// The bytes are not UTF-8 text.
    #[error("line {line_no}: not UTF-8 text: expected a plain-text .cfg file")]
    NotUtf8 {
        /// Line holding the first invalid byte.
        line_no: usize,
    },
    /// The bytes contain NUL or other control characters: a binary file.
    #[error(
        "line {line_no}: binary data (control character {byte:#04x}): expected a plain-text .cfg file"
    )]
    Binary {
        /// Line holding the first control character.
        line_no: usize,
        /// The offending byte.
        byte: u8,
    },
    /// A line longer than [`MAX_LINE_CHARS`].
    #[error("line {line_no}: {len_chars} characters long, expected at most {max_chars}")]
    LineTooLong {
        /// The line.
        line_no: usize,
        /// Its length.
        len_chars: usize,
        /// The limit.
        max_chars: usize,
    },
    /// The first word is not a command this crate knows.
    #[error("line {line_no}: unknown command `{name}`")]
    UnknownCommand {
        /// The line.
        line_no: usize,
        /// The word found.
        name: String,
    },
    /// The command has the wrong number of arguments.
    #[error("line {line_no}: `{command}` takes {expected}, got {got}")]
    WrongArgCount {
        /// The line.
        line_no: usize,
        /// The command.
        command: &'static str,
        /// What it takes.
        expected: String,
        /// How many arguments were given.
        got: usize,
    },
    /// An argument is not a number of the right kind.
    #[error("line {line_no}: `{command}` argument {arg} is `{token}`, expected {expected}")]
    BadNumber {
        /// The line.
        line_no: usize,
        /// The command.
        command: &'static str,
        /// The argument's name.
        arg: &'static str,
        /// The token found (shortened when long).
        token: String,
        /// What was expected.
        expected: ArgKind,
    },
}

impl ParseError {
    /// The line the error is on, if any.
    pub fn line_no(&self) -> Option<usize> {
        match self {
            Self::Empty => None,
            Self::NotUtf8 { line_no }
            | Self::Binary { line_no, .. }
            | Self::LineTooLong { line_no, .. }
            | Self::UnknownCommand { line_no, .. }
            | Self::WrongArgCount { line_no, .. }
            | Self::BadNumber { line_no, .. } => Some(*line_no),
        }
    }
}

/// A value with the line it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Spanned<T> {
    /// Line number, from 1.
    pub line_no: usize,
    /// The value.
    pub value: T,
}

/// What one line of a `.cfg` holds.
#[derive(Debug, Clone, PartialEq)]
#[expect(
    clippy::large_enum_variant,
    reason = "a cfg holds tens of lines, and boxing every command would burden each match"
)]
pub enum LineContent {
    /// Only whitespace (kept as written).
    Blank(String),
    /// A `%` comment, as written (the firmware answers `Skipped`).
    Comment(String),
    /// A command.
    Command(CliCommand),
}

/// One line of a `.cfg`.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    /// Line number, from 1.
    pub line_no: usize,
    /// What it holds.
    pub content: LineContent,
    /// The line as written, for a command line whose spacing differs from the canonical single
    /// spaces; printed instead of the command while it still says the same thing.
    raw: Option<String>,
    /// Whether the line ended with `\r\n`.
    crlf: bool,
}

impl Line {
    /// A line holding `content`, ending in `\n`.
    pub fn new(line_no: usize, content: LineContent) -> Self {
        Self { line_no, content, raw: None, crlf: false }
    }

    /// The command on this line, if any.
    pub fn command(&self) -> Option<&CliCommand> {
        match &self.content {
            LineContent::Command(c) => Some(c),
            _ => None,
        }
    }
}

impl fmt::Display for Line {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.content {
            LineContent::Blank(text) | LineContent::Comment(text) => f.write_str(text),
            LineContent::Command(cmd) => {
                let canonical = cmd.to_string();
                match &self.raw {
                    Some(raw) if raw.split_ascii_whitespace().eq(canonical.split(' ')) => {
                        f.write_str(raw)
                    }
                    _ => f.write_str(&canonical),
                }
            }
        }
    }
}

/// A parsed `.cfg` file. `Display` gives back the text it was parsed from, byte for byte.
///
/// # Examples
///
/// ```
/// use iwr1843_config::CfgFile;
/// let text = "% RadarTrack\nsensorStop\nframeCfg 0 2 182 0 100 1 0\n";
/// let cfg = CfgFile::parse(text)?;
/// assert_eq!(cfg.commands().count(), 2);
/// assert_eq!(cfg.to_string(), text);
/// # Ok::<(), iwr1843_config::ParseError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CfgFile {
    /// The lines, in order.
    pub lines: Vec<Line>,
    /// Whether the last line ends with a line break.
    pub trailing_newline: bool,
    /// Whether the text started with a UTF-8 byte-order mark (Windows editors write one).
    bom: bool,
}

impl CfgFile {
    /// Parses `.cfg` text.
    ///
    /// # Errors
    ///
    /// The first [`ParseError`] met, with its line; [`ParseError::Empty`] when there is no command.
    pub fn parse(text: &str) -> Result<Self, ParseError> {
        let (text, bom) = match text.strip_prefix('\u{feff}') {
            Some(rest) => (rest, true),
            None => (text, false),
        };
        let mut lines = Vec::new();
        let body = text.strip_suffix('\n');
        let trailing_newline = body.is_some();
        let body = body.unwrap_or(text);
        if !text.is_empty() {
            for (idx, piece) in body.split('\n').enumerate() {
                lines.push(parse_line(idx + 1, piece)?);
            }
        }
        let cfg = Self { lines, trailing_newline, bom };
        if cfg.commands().next().is_none() {
            return Err(ParseError::Empty);
        }
        Ok(cfg)
    }

    /// Parses raw bytes, refusing binary data and text that is not UTF-8.
    ///
    /// # Errors
    ///
    /// [`ParseError::NotUtf8`] or [`ParseError::Binary`] with the line of the first bad byte, else as
    /// [`parse`](Self::parse).
    pub fn parse_bytes(bytes: &[u8]) -> Result<Self, ParseError> {
        let line_of = |pos: usize| 1 + bytes[..pos].iter().filter(|&&b| b == b'\n').count();
        if let Some(pos) =
            bytes.iter().position(|&b| b < 0x20 && !b"\t\r\n".contains(&b) || b == 0x7f)
        {
            return Err(ParseError::Binary { line_no: line_of(pos), byte: bytes[pos] });
        }
        match std::str::from_utf8(bytes) {
            Ok(text) => Self::parse(text),
            Err(err) => Err(ParseError::NotUtf8 { line_no: line_of(err.valid_up_to()) }),
        }
    }

    /// Reads and parses the `.cfg` file at `path` (at most 1 MiB).
    ///
    /// # Errors
    ///
    /// [`Error::Read`](crate::Error::Read) naming the file when it cannot be read,
    /// [`Error::TooLarge`](crate::Error::TooLarge), or [`Error::Parse`](crate::Error::Parse).
    pub fn read(path: impl AsRef<std::path::Path>) -> Result<Self, crate::Error> {
        let bytes = crate::error::read_small_file(".cfg file", path.as_ref())?;
        Ok(Self::parse_bytes(&bytes)?)
    }

    /// A copy without the commands `firmware` does not implement (comments, blank lines and line
    /// numbers kept), and the commands dropped: the SDK demo's processing commands for studio_cli,
    /// studio_cli's own commands for the demo.
    ///
    /// # Examples
    ///
    /// ```
    /// use iwr1843_config::{CfgFile, Firmware};
    /// let cfg = CfgFile::parse("sensorStop\ncfarCfg -1 0 2 8 4 3 0 15 1\nlowPower 0 0\n")?;
    /// let (kept, dropped) = cfg.for_firmware(Firmware::StudioCli);
    /// assert_eq!(kept.to_string(), "sensorStop\nlowPower 0 0\n");
    /// assert_eq!(dropped[0].line_no, 2);
    /// # Ok::<(), iwr1843_config::ParseError>(())
    /// ```
    pub fn for_firmware(&self, firmware: crate::Firmware) -> (Self, Vec<Spanned<CliCommand>>) {
        let mut dropped = Vec::new();
        let lines = self
            .lines
            .iter()
            .filter(|l| match l.command() {
                Some(cmd) if !firmware.accepts(cmd.name()) => {
                    dropped.push(Spanned { line_no: l.line_no, value: cmd.clone() });
                    false
                }
                _ => true,
            })
            .cloned()
            .collect();
        (Self { lines, trailing_newline: self.trailing_newline, bom: self.bom }, dropped)
    }

    /// A file of `commands`, one per line, numbered from 1.
    pub fn from_commands(commands: impl IntoIterator<Item = CliCommand>) -> Self {
        let lines = commands
            .into_iter()
            .enumerate()
            .map(|(idx, cmd)| Line::new(idx + 1, LineContent::Command(cmd)))
            .collect();
        Self { lines, trailing_newline: true, bom: false }
    }

    /// The commands with their line numbers, in file order.
    pub fn commands(&self) -> impl Iterator<Item = Spanned<&CliCommand>> {
        self.lines
            .iter()
            .filter_map(|l| l.command().map(|value| Spanned { line_no: l.line_no, value }))
    }

    /// The commands as owned values with their line numbers.
    pub fn spanned_commands(&self) -> Vec<Spanned<CliCommand>> {
        self.commands().map(|s| Spanned { line_no: s.line_no, value: s.value.clone() }).collect()
    }
}

fn parse_line(line_no: usize, piece: &str) -> Result<Line, ParseError> {
    let (text, crlf) = match piece.strip_suffix('\r') {
        Some(t) => (t, true),
        None => (piece, false),
    };
    let len_chars = text.chars().count();
    if len_chars > MAX_LINE_CHARS {
        return Err(ParseError::LineTooLong { line_no, len_chars, max_chars: MAX_LINE_CHARS });
    }
    if let Some(byte) = text.bytes().find(|&b| b < 0x20 && b != b'\t' || b == 0x7f) {
        return Err(ParseError::Binary { line_no, byte });
    }
    let trimmed = text.trim_start();
    let (content, raw) = if trimmed.is_empty() {
        (LineContent::Blank(text.to_owned()), None)
    } else if trimmed.starts_with('%') {
        (LineContent::Comment(text.to_owned()), None)
    } else {
        let tokens: Vec<&str> = text.split_ascii_whitespace().collect();
        let cmd = CliCommand::from_tokens(line_no, &tokens)?;
        let raw = (cmd.to_string() != text).then(|| text.to_owned());
        (LineContent::Command(cmd), raw)
    };
    Ok(Line { line_no, content, raw, crlf })
}

impl fmt::Display for CfgFile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.bom {
            f.write_str("\u{feff}")?;
        }
        for (idx, line) in self.lines.iter().enumerate() {
            if idx > 0 {
                f.write_str(if self.lines[idx - 1].crlf { "\r\n" } else { "\n" })?;
            }
            write!(f, "{line}")?;
        }
        let crlf = self.lines.last().is_some_and(|l| l.crlf);
        if self.trailing_newline {
            f.write_str(if crlf { "\r\n" } else { "\n" })?;
        } else if crlf {
            // A last line ending in a lone `\r` keeps it.
            f.write_str("\r")?;
        }
        Ok(())
    }
}

impl std::str::FromStr for CfgFile {
    type Err = ParseError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::parse(s)
    }
}

#[cfg(test)]
mod tests;
