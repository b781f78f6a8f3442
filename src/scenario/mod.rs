//! Scenario files: which world, robots, planner, noise, seeds, rates and limits make up a run.

mod schema;
mod spec;

pub use schema::{LoadedScenario, MappingSettings, Scenario, ScenarioEdit, KNOWN_PLANNERS, MAX_TIME_LIMIT_S};
pub use spec::{LidarOverrides, NoiseOverrides, NoiseProfile, PlannerSpec, RobotSpec};
