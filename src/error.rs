//! One error type for the whole crate. Each variant names what went wrong and, for bad input,
//! what is allowed, so that the CLI can print it as it is and exit with status 2.

use std::path::PathBuf;

/// Result alias used throughout suspgpu.
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A parameter outside its allowed range (bad user input).
    #[error("invalid {name} = {value}: {allowed}")]
    Invalid {
        name: String,
        value: String,
        allowed: String,
    },
    /// A malformed input file, with the line where the problem is (1-based).
    #[error("{}:{line}: {message}", path.display())]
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
    /// A signal (SIGINT, SIGTERM) stopped the run after the batch in flight.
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

    /// An invalid-value error; `allowed` says what would have been accepted.
    pub fn invalid(name: &str, value: impl std::fmt::Display, allowed: &str) -> Self {
        Error::Invalid {
            name: name.to_string(),
            value: value.to_string(),
            allowed: allowed.to_string(),
        }
    }
}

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

/// Reads a text file, naming it in the error.
pub fn read_text(path: &std::path::Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// A parse error at `line` (1-based) of the file at `path`.
pub fn parse_error(path: &std::path::Path, line: usize, message: String) -> Error {
    Error::Parse {
        path: path.to_path_buf(),
        line,
        message,
    }
}
