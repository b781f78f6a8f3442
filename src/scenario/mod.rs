//! Scenario files: which world, robots, planner, noise, seeds, rates and limits make up a run.

mod scenario;
mod spec;

pub use scenario::{LoadedScenario, Scenario, KNOWN_PLANNERS};
pub use spec::{LidarOverrides, NoiseOverrides, PlannerSpec, RobotSpec};
