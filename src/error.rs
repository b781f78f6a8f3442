//! The crate-wide input error: names the file and the field, maps to exit code 2.

use std::path::{Path, PathBuf};

/// An error caused by bad user input (a file, a field, a flag). The CLI prints it on one line
/// and exits with code 2: line breaks and other control characters that a message quotes from
/// the input (or a path holds) are shown escaped (`\n`).
#[derive(Debug, thiserror::Error)]
#[error("{}: {}", one_line(&path.display().to_string()), one_line(message))]
pub struct InputError {
    /// The file (or flag) the problem is in.
    pub path: PathBuf,
    /// What is wrong, naming the field where there is one.
    pub message: String,
}

impl InputError {
    pub fn new(path: impl AsRef<Path>, message: impl Into<String>) -> Self {
        InputError { path: path.as_ref().to_path_buf(), message: message.into() }
    }
}

/// `text` with its control characters escaped, so that it prints on one line.
fn one_line(text: &str) -> std::borrow::Cow<'_, str> {
    if !text.chars().any(char::is_control) {
        return text.into();
    }
    text.chars().flat_map(|c| if c.is_control() { c.escape_default().collect::<Vec<_>>() } else { vec![c] }).collect()
}

/// Shorthand for results whose error is bad input.
pub type InputResult<T> = Result<T, InputError>;

/// A number for a message: plain when moderate, in exponent form when huge or tiny (so 1e300
/// is not printed as 301 digits).
pub fn num(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e7).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}
