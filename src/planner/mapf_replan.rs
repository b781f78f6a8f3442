use super::greedy::belief_goal;
use super::traits::{Decision, Planner, StageRules, TeamView};
use crate::graph::{dijkstra, node_coords, NodeKey};
use crate::mapf::{solve, Graph, SolveOptions, Solver};
use std::collections::HashMap;
use std::time::Duration;

/// A classical MAPF solver deployed as the ORION paper deployed its baselines: at every
/// decision step, plan for the whole team on the current belief (the combined graph, metric
/// edge lengths, vertex and swap conflicts, finished agents parked on their node), execute each
/// agent's first waypoint, replan at the next step. An agent whose target the belief cannot
/// reach aims for the reachable node nearest to it (as the greedy planner). When the solver
/// fails within its time limit, the step falls back to independent shortest paths (counted in
/// `fallbacks`).
#[derive(Clone, Debug)]
pub struct MapfReplanner {
    name: String,
    options: SolveOptions,
    pub fallbacks: usize,
}

impl MapfReplanner {
    pub fn new(name: &str, solver: Solver) -> Self {
        MapfReplanner {
            name: name.to_string(),
            options: SolveOptions {
                solver,
                w: 1.2,
                time_limit: Some(Duration::from_secs(10)),
                seed: 0,
                goal_blocking: true,
                anytime: false,
            },
            fallbacks: 0,
        }
    }
}

impl Planner for MapfReplanner {
    fn name(&self) -> &str {
        &self.name
    }
    fn rules(&self) -> StageRules {
        StageRules::SingleStage
    }
    fn decide(&mut self, view: &TeamView, agents: &[usize]) -> anyhow::Result<Vec<Decision>> {
        let order = view.combined.ordered();
        let index: HashMap<NodeKey, usize> = order.iter().enumerate().map(|(i, &k)| (k, i)).collect();
        let positions: Vec<[f64; 2]> = order.iter().map(|&k| [node_coords(k).0, node_coords(k).1]).collect();
        let mut edges = Vec::new();
        for (i, &k) in order.iter().enumerate() {
            for nb in view.combined.neighbors(k).unwrap_or(&[]) {
                if let Some(&j) = index.get(nb) {
                    if i < j {
                        edges.push((i, j));
                    }
                }
            }
        }
        let graph = Graph::metric(positions, &edges, None);
        let n = view.positions.len();
        let mut starts = Vec::with_capacity(n);
        let mut goals = Vec::with_capacity(n);
        let mut first_hops = Vec::with_capacity(n);
        for a in 0..n {
            let from = view.positions[a];
            let tree = dijkstra(&order, from, |k| view.combined.neighbors(k));
            let goal = if view.done[a] { from } else { belief_goal(&order, &tree, from, view.targets[a]) };
            first_hops.push(tree.path_to(goal).first().copied().unwrap_or(from));
            starts.push(index[&from]);
            goals.push(index[&goal]);
        }
        let next: Vec<NodeKey> = match solve(&graph, &starts, &goals, &self.options) {
            Ok(sol) => sol.next_vertices().into_iter().map(|v| order[v]).collect(),
            Err(_) => {
                self.fallbacks += 1;
                first_hops
            }
        };
        Ok(agents.iter().map(|&a| Decision::goto(next[a])).collect())
    }
}
