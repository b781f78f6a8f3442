//! One run: graph mode (agents jump along lattice edges, reference sensor) or physics mode
//! (rapier2d bodies, LiDAR), both driving one `TeamBelief`; decision loops, conflict rules,
//! dual-stage rules and metrics.

mod belief;
mod conflicts;
mod flow;
mod graph_episode;
mod physics_episode;

pub use belief::{approximate_target, collaboration_lists, TeamBelief};
pub use conflicts::{resolve, resolve_to_nodes, ConflictRules, Request, Resolved};
pub use flow::{flow_step, lane_pos, FlowAgent, FlowGraph, LANE_SPACING};
pub use graph_episode::{DecisionKind, EpisodeConfig, EpisodeResult, GraphEpisode, StepRecord};
pub use physics_episode::{ContactRecord, PhysicsEpisode, PhysicsResult, RobotResult, StepProfile, StepView};
