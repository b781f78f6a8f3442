use super::traits::{Decision, Planner, StageRules, TeamView};
use crate::graph::{node_coords, DijkstraResult, GraphSpace, NodeKey, TieBreak, UNREACHED};

/// The node a belief-graph planner aims for: the target when the combined graph reaches it,
/// else the reachable node nearest (Euclidean) to the target. `tree` is a Dijkstra run from
/// the agent's node over the combined graph in `order`.
pub fn belief_goal(order: &[NodeKey], tree: &DijkstraResult, from: NodeKey, to: NodeKey) -> NodeKey {
    if tree.dist_to(to) < UNREACHED {
        return to;
    }
    let (tx, ty) = node_coords(to);
    let d = |k: NodeKey| {
        let (x, y) = node_coords(k);
        (x - tx).powi(2) + (y - ty).powi(2)
    };
    order
        .iter()
        .copied()
        .filter(|&k| tree.dist_to(k) < UNREACHED)
        .min_by(|&p, &q| d(p).total_cmp(&d(q)))
        .unwrap_or(from)
}

/// The greedy planner's move for one agent: the first node of the belief shortest path to
/// `belief_goal`, or `from` (wait) when there is none.
pub fn greedy_step(view: &TeamView, from: NodeKey, to: NodeKey) -> NodeKey {
    greedy_step_in(&combined_space(view), from, to)
}

/// The combined graph laid out for searches: its nodes in node order, with their edges.
pub fn combined_space(view: &TeamView) -> GraphSpace {
    GraphSpace::new(&view.combined.ordered(), TieBreak::NodeOrder, |k| view.combined.neighbors(k))
}

/// [`greedy_step`] on the combined graph's [`combined_space`], already at hand (one per team
/// decision instead of one per agent).
pub fn greedy_step_in(space: &GraphSpace, from: NodeKey, to: NodeKey) -> NodeKey {
    // The search may stop once it settles the target: the target's path is final then, and
    // when the target is unreachable it runs to the end as a full search would.
    let target: rustc_hash::FxHashSet<NodeKey> = [to].into_iter().collect();
    let tree = space.dijkstra_until(from, &target);
    let goal = belief_goal(space.nodes(), &tree, from, to);
    tree.path_to(goal).first().copied().unwrap_or(from)
}

/// Every agent follows its shortest path to its target on the combined graph (the current
/// belief), replanned at every decision, with no cooperation. When the belief has no path to
/// the target (the true route runs through space the prior believes blocked), the agent heads
/// for the reachable node nearest to its target (Euclidean) instead, so that sensing there can
/// reveal the way; it waits only when it already stands on that node.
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
        let space = combined_space(view);
        Ok(agents
            .iter()
            .map(|&a| Decision::goto(greedy_step_in(&space, view.positions[a], view.targets[a])))
            .collect())
    }
}
