//! ORION observation tensors (orion-reference.md §7), one per agent, and their JSON form.

mod observation;

pub use observation::{Observation, FEATURE_DIM};
