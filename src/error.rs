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
pub fn one_line(text: &str) -> std::borrow::Cow<'_, str> {
    if !text.chars().any(char::is_control) {
        return text.into();
    }
    text.chars().flat_map(|c| if c.is_control() { c.escape_default().collect::<Vec<_>>() } else { vec![c] }).collect()
}

/// A command that did its job but whose result failed what the caller asked of it (a
/// validation gate, a robot that did not arrive under `run --require-arrival`): exit code 1.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct ResultFailed(pub String);

/// The process exit code of an error, the same for every subcommand:
/// - 1: the command ran, its result failed ([`ResultFailed`]);
/// - 2: bad input or environment: a file, field, flag or path ([`InputError`]), or an I/O error;
/// - 3: anything else, an internal error (a bug).
///
/// Success is 0.
pub fn exit_code(err: &anyhow::Error) -> i32 {
    if err.chain().any(|e| e.downcast_ref::<InputError>().is_some()) {
        2
    } else if err.chain().any(|e| e.downcast_ref::<ResultFailed>().is_some()) {
        1
    } else if err.chain().any(|e| e.downcast_ref::<std::io::Error>().is_some()) {
        2
    } else {
        3
    }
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

#[cfg(test)]
mod exit_code_tests {
    use super::*;

    #[test]
    fn one_exit_code_per_kind_of_failure() {
        let input: anyhow::Error = InputError::new("s.toml", "field `x`: bad").into();
        assert_eq!(exit_code(&input), 2);
        assert_eq!(exit_code(&input.context("loading")), 2, "context keeps the kind");
        let io: anyhow::Error = std::io::Error::new(std::io::ErrorKind::PermissionDenied, "denied").into();
        assert_eq!(exit_code(&io), 2);
        assert_eq!(exit_code(&ResultFailed("2 of 3 robots did not arrive".into()).into()), 1);
        assert_eq!(exit_code(&anyhow::anyhow!("index out of range")), 3);
    }
}
