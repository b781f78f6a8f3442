//! One run: graph mode (agents jump along lattice edges, reference sensor) and its decision
//! loop, conflict rules, dual-stage rules and metrics.

mod conflicts;
mod graph_episode;

pub use conflicts::ConflictRules;
pub use graph_episode::{DecisionKind, EpisodeConfig, EpisodeResult, GraphEpisode, StepRecord};
