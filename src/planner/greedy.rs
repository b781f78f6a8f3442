use super::traits::{Decision, Planner, StageRules, TeamView};
use crate::graph::{node_coords, DijkstraResult, GraphSpace, NodeKey, SearchSpace, TieBreak, UNREACHED};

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
    let space = SearchSpace::new(&view.combined.ordered(), TieBreak::NodeOrder);
    let tree = space.dijkstra_until(from, &target_set(to), |k| view.combined.neighbors(k));
    first_step(space.nodes(), &tree, from, to)
}

/// The combined graph prepared for many searches: its nodes in node order, with their edges
/// laid out as searches reach them.
pub fn combined_space<'v>(view: &TeamView<'v>) -> GraphSpace<impl FnMut(NodeKey) -> Option<&'v [NodeKey]> + 'v> {
    let combined = view.combined;
    GraphSpace::new(&combined.ordered(), TieBreak::NodeOrder, move |k| combined.neighbors(k))
}

/// [`greedy_step`] in the combined graph's [`combined_space`], already at hand (one per team
/// decision instead of one per agent); the same move.
pub fn greedy_step_in<'a>(
    space: &mut GraphSpace<impl FnMut(NodeKey) -> Option<&'a [NodeKey]>>,
    from: NodeKey,
    to: NodeKey,
) -> NodeKey {
    let tree = space.dijkstra_until(from, &target_set(to));
    first_step(space.nodes(), &tree, from, to)
}

/// The search may stop once it settles the target: the target's path is final then, and when
/// the target is unreachable it runs to the end as a full search would.
fn target_set(to: NodeKey) -> rustc_hash::FxHashSet<NodeKey> {
    [to].into_iter().collect()
}

fn first_step(order: &[NodeKey], tree: &DijkstraResult, from: NodeKey, to: NodeKey) -> NodeKey {
    let goal = belief_goal(order, tree, from, to);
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
        // One search needs no edges laid out.
        if let [a] = *agents {
            return Ok(vec![Decision::goto(greedy_step(view, view.positions[a], view.targets[a]))]);
        }
        let mut space = combined_space(view);
        let mut step = |a: usize| Decision::goto(greedy_step_in(&mut space, view.positions[a], view.targets[a]));
        Ok(agents.iter().map(|&a| step(a)).collect())
    }
}
