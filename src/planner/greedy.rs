use super::traits::{Decision, Planner, StageRules, TeamView};
use crate::graph::dijkstra;

/// Every agent follows its shortest path to its target on the combined graph (the current
/// belief), replanned at every decision, with no cooperation. An agent whose target is
/// unreachable on the belief waits.
#[derive(Clone, Debug, Default)]
pub struct GreedyPlanner;

impl Planner for GreedyPlanner {
    fn name(&self) -> &str {
        "greedy"
    }
    fn rules(&self) -> StageRules {
        StageRules::SingleStage
    }
    fn decide(&mut self, view: &TeamView, agents: &[usize]) -> anyhow::Result<Vec<Decision>> {
        let order = view.combined.ordered();
        Ok(agents
            .iter()
            .map(|&a| {
                let (from, to) = (view.positions[a], view.targets[a]);
                let tree = dijkstra(&order, from, |k| view.combined.neighbors(k));
                let path = tree.path_to(to);
                Decision::goto(if tree.dist_to(to) < crate::graph::UNREACHED {
                    path.first().copied().unwrap_or(from)
                } else {
                    from
                })
            })
            .collect())
    }
}
