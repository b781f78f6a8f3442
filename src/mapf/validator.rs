//! An independent solution checker: it shares no code with the solvers beyond the graph.

use std::collections::HashMap;

use super::{Cost, Graph};

/// What a valid solution costs, recomputed from the paths alone.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SolutionStats {
    /// Sum of the agents' costs (unit graphs: sum of last arrival times).
    pub soc: Cost,
    /// Largest last-arrival time, in steps.
    pub makespan: usize,
    /// Cost per agent.
    pub costs: Vec<Cost>,
}

/// Why a solution is invalid.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ValidationError {
    #[error("expected {expected} paths, got {got}")]
    PathCount { expected: usize, got: usize },
    #[error("agent {agent}: empty path")]
    Empty { agent: usize },
    #[error("agent {agent}: starts at {got}, its start is {expected}")]
    Start { agent: usize, expected: usize, got: usize },
    #[error("agent {agent}: ends at {got}, its goal is {expected}")]
    Goal { agent: usize, expected: usize, got: usize },
    #[error("agent {agent}: illegal move {from} -> {to} at t={t}")]
    Move { agent: usize, from: usize, to: usize, t: usize },
    #[error("vertex conflict: agents {a} and {b} at vertex {v} at t={t}")]
    Vertex { a: usize, b: usize, v: usize, t: usize },
    #[error("swap conflict: agents {a} and {b} on edge {u}-{v} at t={t}")]
    Swap { a: usize, b: usize, u: usize, v: usize, t: usize },
}

/// Checks starts, goals, legal moves (edges or waits), vertex and swap conflicts, and recomputes
/// the sum of costs and makespan. With `goal_blocking`, an agent stays at its goal forever after
/// its path ends; without, it leaves the graph when its path ends.
pub fn validate(
    graph: &Graph,
    starts: &[usize],
    goals: &[usize],
    paths: &[Vec<usize>],
    goal_blocking: bool,
) -> Result<SolutionStats, ValidationError> {
    let k = starts.len();
    if paths.len() != k {
        return Err(ValidationError::PathCount { expected: k, got: paths.len() });
    }
    let mut costs = Vec::with_capacity(k);
    let mut makespan = 0;
    for (i, p) in paths.iter().enumerate() {
        let (Some(&first), Some(&last)) = (p.first(), p.last()) else {
            return Err(ValidationError::Empty { agent: i });
        };
        if first != starts[i] {
            return Err(ValidationError::Start { agent: i, expected: starts[i], got: first });
        }
        if last != goals[i] {
            return Err(ValidationError::Goal { agent: i, expected: goals[i], got: last });
        }
        // The last arrival: after it the agent never leaves its goal.
        let mut arrival = p.len() - 1;
        while arrival > 0 && p[arrival - 1] == goals[i] {
            arrival -= 1;
        }
        let mut cost = 0;
        for t in 0..p.len() - 1 {
            let (u, v) = (p[t], p[t + 1]);
            let step = if u == v {
                graph.wait_cost()
            } else {
                graph.edge_cost(u, v).ok_or(ValidationError::Move { agent: i, from: u, to: v, t })?
            };
            if t < arrival {
                cost += step;
            }
        }
        costs.push(cost);
        makespan = makespan.max(arrival);
    }
    let horizon = paths.iter().map(|p| p.len()).max().unwrap_or(0);
    let at = |i: usize, t: usize| -> Option<usize> {
        let p = &paths[i];
        if t < p.len() {
            Some(p[t])
        } else if goal_blocking {
            Some(goals[i])
        } else {
            None
        }
    };
    // One step past the longest path is enough: after it every present agent is still.
    for t in 0..=horizon {
        let mut occupied: HashMap<usize, usize> = HashMap::new();
        let mut moves: HashMap<(usize, usize), usize> = HashMap::new();
        for i in 0..k {
            let Some(v) = at(i, t) else { continue };
            if let Some(&j) = occupied.get(&v) {
                return Err(ValidationError::Vertex { a: j, b: i, v, t });
            }
            occupied.insert(v, i);
            if let Some(w) = at(i, t + 1) {
                if w != v {
                    if let Some(&j) = moves.get(&(w, v)) {
                        return Err(ValidationError::Swap { a: j, b: i, u: v, v: w, t });
                    }
                    moves.insert((v, w), i);
                }
            }
        }
    }
    Ok(SolutionStats { soc: costs.iter().sum(), makespan, costs })
}
