use super::greedy::GreedyPlanner;
use super::traits::Planner;
use crate::error::{InputError, InputResult};
use std::path::Path;

/// Planner names accepted by the CLI and scenarios.
pub const PLANNER_NAMES: &[&str] = &["greedy"];

/// Builds a planner by name. `weights` is required by network planners.
pub fn planner_by_name(name: &str, weights: Option<&Path>) -> InputResult<Box<dyn Planner>> {
    let _ = weights;
    match name {
        "greedy" => Ok(Box::new(GreedyPlanner)),
        other => Err(InputError::new(
            "--planner",
            format!(
                "unknown planner `{other}` (available: {})",
                PLANNER_NAMES.join(", ")
            ),
        )),
    }
}
