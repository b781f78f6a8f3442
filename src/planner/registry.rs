use super::greedy::GreedyPlanner;
use super::mapf_replan::MapfReplanner;
use super::optimistic::OptimisticPlanner;
use super::orion::OrionPlanner;
use super::traits::Planner;
use crate::error::{InputError, InputResult};
use crate::mapf::Solver;
use crate::nn::PolicyNet;
use std::path::Path;
use std::sync::Arc;

/// Planner names accepted by the CLI and scenarios.
pub const PLANNER_NAMES: &[&str] = &["greedy", "optimistic", "orion", "eecbs", "lns2", "pibt"];

/// A validated planner choice with its loaded weights; `build` makes one planner per episode
/// (weights are shared, not reloaded).
#[derive(Clone, Debug)]
pub struct PlannerSpec {
    pub name: String,
    net: Option<Arc<PolicyNet>>,
}

impl PlannerSpec {
    /// Checks the name and loads the weights a network planner needs.
    pub fn new(name: &str, weights: Option<&Path>) -> InputResult<Self> {
        match name {
            "greedy" | "optimistic" | "eecbs" | "lns2" | "pibt" => Ok(PlannerSpec { name: name.into(), net: None }),
            "orion" => {
                let w = weights.ok_or_else(|| {
                    InputError::new("--weights", "the orion planner needs --weights FILE (.pth or .safetensors)")
                })?;
                Ok(PlannerSpec { name: name.into(), net: Some(Arc::new(PolicyNet::load(w)?)) })
            }
            other => Err(InputError::new(
                "--planner",
                format!("unknown planner `{other}` (available: {})", PLANNER_NAMES.join(", ")),
            )),
        }
    }

    /// The loaded network of a network planner.
    pub fn net(&self) -> Option<&Arc<PolicyNet>> {
        self.net.as_ref()
    }

    pub fn build(&self) -> Box<dyn Planner> {
        match self.name.as_str() {
            "orion" => Box::new(OrionPlanner::new(self.net.clone().expect("orion spec holds weights"))),
            "eecbs" => Box::new(MapfReplanner::new("eecbs", Solver::Eecbs)),
            "lns2" => Box::new(MapfReplanner::new("lns2", Solver::Lns2)),
            "pibt" => Box::new(MapfReplanner::new("pibt", Solver::Pibt)),
            "optimistic" => Box::new(OptimisticPlanner),
            _ => Box::new(GreedyPlanner),
        }
    }
}

/// Builds a planner by name. `weights` is required by network planners.
pub fn planner_by_name(name: &str, weights: Option<&Path>) -> InputResult<Box<dyn Planner>> {
    Ok(PlannerSpec::new(name, weights)?.build())
}
