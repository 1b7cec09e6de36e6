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
    /// A file that could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// No GPU adapter matched what was asked for; lists what was found.
    #[error("no GPU adapter {wanted}; found: {found}")]
    NoAdapter { wanted: String, found: String },
    /// The GPU failed during a run (device lost, validation error, short chunk).
    #[error("GPU evaluation failed: {0}")]
    Gpu(String),
}

impl Error {
    /// An invalid-value error; `allowed` says what would have been accepted.
    pub fn invalid(name: &str, value: impl std::fmt::Display, allowed: &str) -> Self {
        Error::Invalid {
            name: name.to_string(),
            value: value.to_string(),
            allowed: allowed.to_string(),
        }
    }

    /// Whether the error is the user's input (exit status 2) rather than a failure at run time.
    pub fn is_usage(&self) -> bool {
        matches!(
            self,
            Error::Invalid { .. }
                | Error::Parse { .. }
                | Error::Io { .. }
                | Error::NoAdapter { .. }
        )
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
