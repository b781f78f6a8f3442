//! ORION observation tensors (orion-reference.md §6–§7), one per agent, and their JSON form.

mod builder;
mod observation;

pub use builder::{build_observation, BuiltObservation, ObsInput};
pub use observation::{Observation, FEATURE_DIM};
