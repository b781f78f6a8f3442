//! Errors of the recording layer.

use crate::error::InputError;

/// Why a recording could not be created or written.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The output path cannot be created (bad user input: exit code 2).
    #[error("cannot create the recording")]
    Create(#[from] InputError),
    #[error("writing the recording: {0}")]
    Io(#[from] std::io::Error),
    #[error("writing the recording: {0}")]
    Mcap(#[from] mcap::McapError),
    #[error("encoding a message: {0}")]
    Cdr(#[from] cdr::Error),
    #[error("robot index {robot} out of range (the recording has {count} robots)")]
    NoSuchRobot { robot: usize, count: usize },
    #[error("robot {robot}: scan has {got} ranges, its LiDAR has {expected} beams")]
    ScanLength { robot: usize, got: usize, expected: usize },
    #[error("robot {robot}: scan has {got} intensities; expected 0 or {expected}")]
    IntensityLength { robot: usize, got: usize, expected: usize },
    #[error("{topic}: grid is {width}x{height} but has {len} cells")]
    GridSize { topic: &'static str, width: u32, height: u32, len: usize },
    #[error("robot name {name:?}: {why} (letters, digits and '_', starting with a letter)")]
    RobotName { name: String, why: &'static str },
    #[error("tf for {got} robots; the recording has {expected}")]
    TfCount { got: usize, expected: usize },
}
