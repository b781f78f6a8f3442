use std::collections::BinaryHeap;

use rustc_hash::FxHashMap as HashMap;

use super::greedy::greedy_step;
use super::traits::{Decision, Planner, StageRules, TeamView};
use crate::graph::{node_coords, MinItem, NodeKey};

/// Extra cost factor of an edge that only the freespace assumption allows (see
/// [`OptimisticPlanner`]): such an edge costs `(1 + UNVERIFIED_PENALTY)` × its length.
pub const UNVERIFIED_PENALTY: f64 = 1.0;

fn len(a: NodeKey, b: NodeKey) -> f64 {
    let (p, q) = (node_coords(a), node_coords(b));
    ((p.0 - q.0).powi(2) + (p.1 - q.1).powi(2)).sqrt()
}

/// Replanning under the freespace assumption (the navigation use of D* Lite): space that the
/// team has not observed is passable. Edges of the combined graph (the prior overwritten by
/// observations) cost their length; edges that only the current graph's optimistic set allows
/// (lines free of *observed* obstacles, i.e. through unverified prior obstacles or unknown
/// space) cost `1 + UNVERIFIED_PENALTY` times their length. Every step, distances to each
/// agent's target are recomputed on that union graph and the agent moves to the combined-graph
/// neighbour that minimises step + distance: moves stay on belief edges, and sensing along the
/// way verifies or removes the optimistic ones. Where the union graph does not reach the
/// target, it falls back to the greedy rule (the reachable node nearest the target).
///
/// Nodes where finished agents park are avoided (the default conflict rules keep them
/// occupied). It reads the belief only. It separates the failures of belief-only planners (a true route
/// through space the prior believes blocked) from what learning adds.
#[derive(Clone, Debug, Default)]
pub struct OptimisticPlanner;

/// Distances to `target` over the union graph (combined-graph edges at their length, edges
/// that only the freespace assumption allows at `1 + UNVERIFIED_PENALTY` times it), without
/// the nodes in `blocked`. Reads the belief only.
pub fn optimistic_distances(view: &TeamView, target: NodeKey, blocked: &[NodeKey]) -> HashMap<NodeKey, f64> {
    let mut dist: HashMap<NodeKey, f64> = HashMap::default();
    let mut heap = BinaryHeap::new();
    dist.insert(target, 0.0);
    heap.push(MinItem(0.0, target));
    while let Some(MinItem(d, k)) = heap.pop() {
        if d > dist[&k] {
            continue;
        }
        let belief = view.combined.neighbors(k).unwrap_or(&[]);
        let optimistic = view.current.neighbors_free(k).unwrap_or(&[]);
        let mut relax = |m: NodeKey, factor: f64| {
            if m == k || blocked.contains(&m) {
                return;
            }
            let nd = d + factor * len(k, m);
            if dist.get(&m).is_none_or(|&old| nd < old) {
                dist.insert(m, nd);
                heap.push(MinItem(nd, m));
            }
        };
        for &m in belief {
            relax(m, 1.0);
        }
        for &m in optimistic {
            if !belief.contains(&m) {
                relax(m, 1.0 + UNVERIFIED_PENALTY);
            }
        }
    }
    dist
}

impl Planner for OptimisticPlanner {
    fn name(&self) -> &str {
        "optimistic"
    }
    fn rules(&self) -> StageRules {
        StageRules::SingleStage
    }
    fn decide(&mut self, view: &TeamView, agents: &[usize]) -> anyhow::Result<Vec<Decision>> {
        let mut tables: HashMap<NodeKey, HashMap<NodeKey, f64>> = HashMap::default();
        // Finished agents hold their node (the default conflict rules): route around them.
        let parked: Vec<NodeKey> =
            (0..view.positions.len()).filter(|&j| view.done[j]).map(|j| view.positions[j]).collect();
        let mut out = Vec::with_capacity(agents.len());
        for &a in agents {
            let (from, to) = (view.positions[a], view.targets[a]);
            let table = tables.entry(to).or_insert_with(|| optimistic_distances(view, to, &parked));
            let best = view
                .combined
                .neighbors(from)
                .unwrap_or(&[])
                .iter()
                .copied()
                .filter(|&q| q != from && !parked.contains(&q))
                .filter_map(|q| table.get(&q).map(|&d| (len(from, q) + d, q)))
                .min_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
            let next = match best {
                Some((_, q)) => q,
                None => greedy_step(view, from, to),
            };
            out.push(Decision::goto(next));
        }
        Ok(out)
    }
}
