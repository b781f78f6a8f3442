//! The planner interface shared by the ORION network, the classical baselines and physics
//! mode, plus the greedy baseline and the name registry.

mod greedy;
mod registry;
mod traits;

pub use greedy::GreedyPlanner;
pub use registry::{planner_by_name, PLANNER_NAMES};
pub use traits::{Decision, Planner, StageRules, TeamView};
