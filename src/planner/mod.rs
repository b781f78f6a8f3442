//! The planner interface shared by the ORION network, the classical baselines and physics
//! mode, plus the greedy baseline.

mod greedy;
mod traits;

pub use greedy::GreedyPlanner;
pub use traits::{Decision, Planner, StageRules, TeamView};
