//! A MAPF instance (graph, starts, goals) with its per-agent heuristics.

use super::graph::UNREACHABLE;
use super::{Cost, Graph, MapfError};

/// What every solver reads: the graph, start and goal per agent, the goal-blocking switch and
/// each agent's exact cost-to-goal table (computed once, shared by every low-level search).
pub struct Instance<'a> {
    pub graph: &'a Graph,
    pub starts: &'a [usize],
    pub goals: &'a [usize],
    /// Agents stay at (and block) their goals after arriving; otherwise they leave the graph.
    pub goal_blocking: bool,
    /// `h[i][v]` = cost from `v` to agent `i`'s goal.
    pub h: Vec<Vec<Cost>>,
}

impl<'a> Instance<'a> {
    /// Checks the instance and computes the heuristics. Fails on out-of-range or duplicate
    /// starts, on duplicate goals when goals block (unsolvable), and on unreachable goals.
    pub fn new(
        graph: &'a Graph,
        starts: &'a [usize],
        goals: &'a [usize],
        goal_blocking: bool,
    ) -> Result<Self, MapfError> {
        let n = graph.num_vertices();
        if starts.len() != goals.len() {
            return Err(MapfError::InvalidInstance(format!("{} starts but {} goals", starts.len(), goals.len())));
        }
        for (i, (&s, &g)) in starts.iter().zip(goals).enumerate() {
            if s >= n || g >= n {
                return Err(MapfError::InvalidInstance(format!(
                    "agent {i}: start {s} or goal {g} is not a vertex (0..{n})"
                )));
            }
        }
        let mut seen = vec![usize::MAX; n];
        for (i, &s) in starts.iter().enumerate() {
            if seen[s] != usize::MAX {
                return Err(MapfError::InvalidInstance(format!("agents {} and {i} share start vertex {s}", seen[s])));
            }
            seen[s] = i;
        }
        if goal_blocking {
            seen.fill(usize::MAX);
            for (i, &g) in goals.iter().enumerate() {
                if seen[g] != usize::MAX {
                    return Err(MapfError::InvalidInstance(format!(
                        "agents {} and {i} share goal vertex {g}: unsolvable while goals stay blocked",
                        seen[g]
                    )));
                }
                seen[g] = i;
            }
        }
        let mut cache: std::collections::HashMap<usize, usize> = std::collections::HashMap::new();
        let mut h: Vec<Vec<Cost>> = Vec::with_capacity(goals.len());
        for &g in goals {
            if let Some(&j) = cache.get(&g) {
                let copy = h[j].clone();
                h.push(copy);
            } else {
                cache.insert(g, h.len());
                h.push(graph.distances_to(g));
            }
        }
        let unreachable: Vec<usize> = (0..starts.len()).filter(|&i| h[i][starts[i]] == UNREACHABLE).collect();
        if !unreachable.is_empty() {
            return Err(MapfError::Unreachable { agents: unreachable });
        }
        Ok(Instance { graph, starts, goals, goal_blocking, h })
    }

    pub fn num_agents(&self) -> usize {
        self.starts.len()
    }

    /// Sum over agents of the single-agent shortest-path cost: a lower bound on any solution.
    pub fn lower_bound(&self) -> Cost {
        (0..self.num_agents()).map(|i| self.h[i][self.starts[i]]).sum()
    }
}
