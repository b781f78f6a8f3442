//! The crate-wide input error: names the file and the field, maps to exit code 2.

use std::path::{Path, PathBuf};

/// An error caused by bad user input (a file, a field, a flag). The CLI prints it on one line
/// and exits with code 2.
#[derive(Debug, thiserror::Error)]
#[error("{}: {message}", path.display())]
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

/// Shorthand for results whose error is bad input.
pub type InputResult<T> = Result<T, InputError>;
