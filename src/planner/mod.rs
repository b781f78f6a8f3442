//! The planner interface shared by the ORION network, the classical baselines and physics
//! mode; the greedy baseline, the ORION planner and the name registry.

mod ablation;
mod greedy;
mod mapf_replan;
mod optimistic;
mod orion;
mod registry;
mod traits;

pub use ablation::{AblatedPlanner, Ablation, ABLATION_NAMES};
pub use greedy::{belief_goal, GreedyPlanner};
pub use mapf_replan::MapfReplanner;
pub use optimistic::{optimistic_distances, OptimisticPlanner, UNVERIFIED_PENALTY};
pub use orion::OrionPlanner;
pub use registry::{planner_by_name, PlannerSpec, PLANNER_NAMES};
pub use traits::{Decision, Planner, StageRules, TeamView};
