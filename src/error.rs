//! One error type for the whole crate. Each variant names what went wrong and, for bad input,
//! what is allowed, so that the CLI can print it as it is and exit with status 2.

use std::path::PathBuf;

/// Result alias used throughout suspgpu.
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A parameter outside its allowed range (bad user input).
    #[error("invalid {name} = {value}: {}", clip(allowed))]
    Invalid {
        name: String,
        value: String,
        allowed: String,
    },
    /// A malformed input file, with the line where the problem is (1-based).
    #[error("{}:{line}: {}", path.display(), clip(message))]
    Parse {
        path: PathBuf,
        line: usize,
        message: String,
    },
    /// An input that could not be read (the user's to fix).
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// An output that could not be written (a full disk, a folder without permission).
    #[error("cannot write {}: {source}", path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    /// No GPU adapter matched what was asked for; lists what was found.
    #[error("no GPU adapter {wanted}; found: {found}")]
    NoAdapter { wanted: String, found: String },
    /// The GPU failed during a run (device lost, validation error, short chunk).
    #[error("GPU evaluation failed: {0}")]
    Gpu(String),
    /// A run that gave no result: every road of a design at a speed failed.
    #[error("{0}")]
    NoResult(String),
    /// A signal (SIGINT, SIGTERM) stopped the run after the work in flight (a block of
    /// trajectories, a GPU submission, a road).
    #[error("interrupted by signal {signal}")]
    Interrupted { signal: i32 },
}

impl Error {
    /// The process's exit status for this error: 2 for bad input, 128 + the signal for an
    /// interrupt (130 for SIGINT, 143 for SIGTERM), 1 for a failure at run time.
    pub fn exit_code(&self) -> u8 {
        match self {
            Error::Invalid { .. } | Error::Parse { .. } => 2,
            Error::Interrupted { signal } => (128 + signal).clamp(0, 255) as u8,
            Error::Io { .. } => 2,
            Error::Write { .. } | Error::NoAdapter { .. } | Error::Gpu(_) | Error::NoResult(_) => 1,
        }
    }

    /// An invalid-value error; `allowed` says what would have been accepted. The value is
    /// written as [`Shown`] says: bounded, whatever the input.
    pub fn invalid(name: &str, value: impl Shown, allowed: &str) -> Self {
        Error::Invalid {
            name: name.to_string(),
            value: value.shown(),
            allowed: allowed.to_string(),
        }
    }

    /// The same error with an invalid value's name given by `rename` (which axle, which row);
    /// other errors unchanged.
    pub fn renamed(self, rename: impl FnOnce(&str) -> String) -> Self {
        match self {
            Error::Invalid {
                name,
                value,
                allowed,
            } => Error::Invalid {
                name: rename(&name),
                value,
                allowed,
            },
            other => other,
        }
    }
}

/// Longest echo of an input's text within a message, in characters.
const ECHO_CHARS: usize = 40;

/// Longest value of an invalid-value error, in characters: a value the code composed of several
/// inputs (the linear model's) takes some 150.
const VALUE_CHARS: usize = 160;

/// Characters of a message's text kept from its start and its end where it is longer than both:
/// a message that quotes its input (a parser's) stays a line.
const CLIP_HEAD: usize = 200;
const CLIP_TAIL: usize = 100;

/// `text` with its middle cut where it is long: the start says what is wrong, the end what is
/// allowed.
fn clip(text: &str) -> std::borrow::Cow<'_, str> {
    let chars = text.chars().count();
    if chars <= CLIP_HEAD + CLIP_TAIL {
        return text.into();
    }
    let at = |n: usize| text.char_indices().nth(n).map_or(text.len(), |(i, _)| i);
    let (head, tail) = (at(CLIP_HEAD), at(chars - CLIP_TAIL));
    format!(
        "{} ...({} bytes cut)... {}",
        &text[..head],
        tail - head,
        &text[tail..]
    )
    .into()
}

/// `text` as a message echoes it: at most a few dozen characters, a longer text cut with its
/// size, so that a message never grows with its input.
pub fn echo(text: &str) -> String {
    cut(text, ECHO_CHARS)
}

/// `text` up to `max` characters, a longer one cut with its size.
fn cut(text: &str, max: usize) -> String {
    match text.char_indices().nth(max) {
        None => text.to_string(),
        Some((end, _)) => format!("{}... ({} bytes)", &text[..end], text.len()),
    }
}

/// `v` as a message writes it: the shortest text that reads back as `v`, in exponent form where
/// it is very large or small (1e308, not 309 digits), a whole number without ".0".
pub fn num(v: f64) -> String {
    if !v.is_finite() {
        return v.to_string();
    }
    let text = ryu::Buffer::new().format_finite(v).to_string();
    match text.strip_suffix(".0") {
        Some(whole) => whole.to_string(),
        None => text,
    }
}

/// A value as an invalid-value error names it: a number by [`num`], anything else as it is
/// written, cut at [`VALUE_CHARS`].
pub trait Shown {
    fn shown(&self) -> String;
}

impl Shown for f64 {
    fn shown(&self) -> String {
        num(*self)
    }
}

impl<T: Shown + ?Sized> Shown for &T {
    fn shown(&self) -> String {
        (**self).shown()
    }
}

/// Types shown as they are written, cut.
macro_rules! shown_as_written {
    ($($t:ty),*) => {$(
        impl Shown for $t {
            fn shown(&self) -> String {
                cut(&self.to_string(), VALUE_CHARS)
            }
        }
    )*};
}
shown_as_written!(str, String, usize, u64, u32, i32, std::path::Display<'_>);

/// Checks that `value` is finite and strictly positive.
pub fn positive(name: &str, value: f64, unit: &str) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(
            name,
            value,
            format!("must be a finite number > 0 {unit}").trim_end(),
        ))
    }
}

/// Checks that `value` is finite and not negative.
pub fn non_negative(name: &str, value: f64, unit: &str) -> Result<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(
            name,
            value,
            format!("must be a finite number >= 0 {unit}").trim_end(),
        ))
    }
}

/// Parses a kind (a `clap::ValueEnum`) by its command-line name, case-insensitive; an error
/// lists the names allowed.
pub fn parse_kind<T: clap::ValueEnum>(name: &str, text: &str) -> Result<T> {
    T::from_str(text.trim(), true).map_err(|_| {
        let names: Vec<String> = T::value_variants()
            .iter()
            .filter_map(|v| v.to_possible_value().map(|p| p.get_name().to_string()))
            .collect();
        Error::invalid(name, text, &format!("one of {}", names.join(", ")))
    })
}

/// Largest input file [`read_text`] reads, bytes: a road profile's text (the largest input).
pub const MAX_INPUT_BYTES: u64 = 4 << 30;

/// Largest configuration, schedule or speed profile read, bytes (they are a few kB).
pub const MAX_SMALL_INPUT_BYTES: u64 = 16 << 20;

/// Largest results.json, checkpoint or design table read, bytes.
pub const MAX_TABLE_INPUT_BYTES: u64 = 1 << 30;

/// Reads a text file of at most `limit` bytes, naming it in the error: a regular file's size is
/// checked before it is read, a device (/dev/zero) is refused, and the read of a pipe stops
/// past the limit; never a read until memory runs out.
pub fn read_bounded(path: &std::path::Path, limit: u64) -> Result<String> {
    let io = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let meta = file.metadata().map_err(io)?;
    let refuse = |why: String| Err(Error::invalid("input file", path.display(), &why));
    if is_device(&meta) {
        return refuse("is a device, not a file: give a regular file or a pipe".into());
    }
    if meta.len() > limit {
        return refuse(format!(
            "is {} bytes, above the limit of {limit}",
            meta.len()
        ));
    }
    match read_limited(file, limit).map_err(io)? {
        Some(text) => Ok(text),
        None => refuse(format!("holds more than the limit of {limit} bytes")),
    }
}

#[cfg(unix)]
fn is_device(meta: &std::fs::Metadata) -> bool {
    use std::os::unix::fs::FileTypeExt;
    meta.file_type().is_char_device() || meta.file_type().is_block_device()
}

#[cfg(not(unix))]
fn is_device(_: &std::fs::Metadata) -> bool {
    false
}

/// Reads text from `from` up to `limit` bytes; None where it holds more.
pub fn read_limited(from: impl std::io::Read, limit: u64) -> std::io::Result<Option<String>> {
    use std::io::Read as _;
    let mut text = String::new();
    from.take(limit.saturating_add(1))
        .read_to_string(&mut text)?;
    Ok((text.len() as u64 <= limit).then_some(text))
}

/// Reads a text file of at most [`MAX_INPUT_BYTES`], naming it in the error.
pub fn read_text(path: &std::path::Path) -> Result<String> {
    read_bounded(path, MAX_INPUT_BYTES)
}

/// A parse error at `line` (1-based) of the file at `path`.
pub fn parse_error(path: &std::path::Path, line: usize, message: String) -> Error {
    Error::Parse {
        path: path.to_path_buf(),
        line,
        message,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_shortest_and_text_is_cut() {
        for (v, text) in [
            (1e308, "1e308"),
            (16000.0, "16000"),
            (0.1, "0.1"),
            (-2.5e-7, "-2.5e-7"),
            (f64::NAN, "NaN"),
            (f64::INFINITY, "inf"),
        ] {
            assert_eq!(num(v), text);
        }
        let long = "x".repeat(1000);
        assert_eq!(echo(&long), format!("{}... (1000 bytes)", &long[..40]));
        let e = Error::invalid("speeds", long.as_str(), "a list");
        assert!(e.to_string().len() < 220, "{e}");
        let message = format!("unknown field `{long}`, expected `ks`");
        let e = parse_error(std::path::Path::new("d.csv"), 1, message);
        assert!(e.to_string().len() < 400 && e.to_string().ends_with("expected `ks`"));
    }
}
