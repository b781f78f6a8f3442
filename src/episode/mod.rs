//! One run: graph mode (agents jump along lattice edges, reference sensor) and its decision
//! loop, conflict rules, dual-stage rules and metrics.

mod belief;
mod conflicts;
mod graph_episode;

pub use belief::{approximate_target, collaboration_lists, TeamBelief};
pub use conflicts::{resolve, ConflictRules, Request};
pub use graph_episode::{DecisionKind, EpisodeConfig, EpisodeResult, GraphEpisode, StepRecord};
