//! Aggregate tables over episodes (Table I of the ORION paper).

mod summary;

pub use summary::{MeanStd, Summary};
