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
    /// `orion` without the dual stage (the paper's "w/o dual-stage" ablation).
    pub single_stage: bool,
    /// `orion` with the network ablations its weights were trained with.
    pub ablation: super::ablation::Ablation,
}

impl PlannerSpec {
    /// Checks the name and loads the weights a network planner needs.
    pub fn new(name: &str, weights: Option<&Path>) -> InputResult<Self> {
        match name {
            "greedy" | "optimistic" | "eecbs" | "lns2" | "pibt" => {
                Ok(PlannerSpec { name: name.into(), net: None, single_stage: false, ablation: Default::default() })
            }
            "orion" => {
                let net = match weights {
                    Some(w) => PolicyNet::load(w)?,
                    None => PolicyNet::shipped()?,
                };
                Ok(PlannerSpec {
                    name: name.into(),
                    net: Some(Arc::new(net)),
                    single_stage: false,
                    ablation: Default::default(),
                })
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
            "orion" => {
                let net = self.net.clone().expect("orion spec holds weights");
                let p: Box<dyn Planner> = if self.single_stage {
                    Box::new(OrionPlanner::single_stage(net))
                } else {
                    Box::new(OrionPlanner::new(net))
                };
                if self.ablation.is_none() {
                    p
                } else {
                    Box::new(super::ablation::AblatedPlanner::new(p, self.ablation))
                }
            }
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
