//! The set of CBS constraints one agent's low-level search must respect.

use super::hash::FxSet;
use super::Constraint;

/// One agent's constraints, indexed for O(1) lookups during search.
#[derive(Clone, Debug, Default)]
pub struct AgentConstraints {
    vertex: FxSet<(u32, u32)>,
    edge: FxSet<(u32, u32, u32)>,
    /// Largest constrained time (the search's time horizon must pass it).
    max_t: usize,
    /// Largest time of a vertex constraint at the goal: the agent cannot finish before it.
    goal_last: Option<usize>,
}

impl AgentConstraints {
    /// Indexes `constraints` for an agent whose goal is `goal`.
    pub fn new(goal: usize, constraints: impl IntoIterator<Item = Constraint>) -> Self {
        let mut s = AgentConstraints::default();
        for c in constraints {
            match c {
                Constraint::Vertex { v, t } => {
                    s.vertex.insert((v as u32, t as u32));
                    s.max_t = s.max_t.max(t);
                    if v == goal {
                        s.goal_last = Some(s.goal_last.map_or(t, |g| g.max(t)));
                    }
                }
                Constraint::Edge { u, v, t } => {
                    s.edge.insert((u as u32, v as u32, t as u32));
                    s.max_t = s.max_t.max(t + 1);
                }
            }
        }
        s
    }

    #[inline]
    pub fn forbids_vertex(&self, v: usize, t: usize) -> bool {
        !self.vertex.is_empty() && self.vertex.contains(&(v as u32, t as u32))
    }

    #[inline]
    pub fn forbids_edge(&self, u: usize, v: usize, t: usize) -> bool {
        !self.edge.is_empty() && self.edge.contains(&(u as u32, v as u32, t as u32))
    }

    pub fn max_time(&self) -> usize {
        self.max_t
    }

    /// The earliest time the agent may finish at its goal.
    pub fn earliest_finish(&self) -> usize {
        self.goal_last.map_or(0, |t| t + 1)
    }
}
