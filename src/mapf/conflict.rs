//! Conflicts between two agents' paths and the constraints that resolve them.

/// A conflict between agents `a` and `b` (a < b is not required).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Conflict {
    pub a: usize,
    pub b: usize,
    pub kind: ConflictKind,
}

/// Where and when two agents collide.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ConflictKind {
    /// Both at vertex `v` at time `t` (also when one of them already sits at its goal `v`:
    /// a target conflict, resolved by the same pair of vertex constraints).
    Vertex { v: usize, t: usize },
    /// `a` moves `u → v` while `b` moves `v → u` between `t` and `t + 1`.
    Swap { u: usize, v: usize, t: usize },
}

impl Conflict {
    /// The time the conflict happens (for picking the earliest one).
    pub fn time(&self) -> usize {
        match self.kind {
            ConflictKind::Vertex { t, .. } | ConflictKind::Swap { t, .. } => t,
        }
    }

    /// The two constraints that split the conflict: the first for `a`, the second for `b`.
    pub fn constraints(&self) -> [(usize, Constraint); 2] {
        match self.kind {
            ConflictKind::Vertex { v, t } => {
                [(self.a, Constraint::Vertex { v, t }), (self.b, Constraint::Vertex { v, t })]
            }
            ConflictKind::Swap { u, v, t } => {
                [(self.a, Constraint::Edge { u, v, t }), (self.b, Constraint::Edge { u: v, v: u, t })]
            }
        }
    }
}

/// A negative constraint on one agent.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Constraint {
    /// Not at `v` at time `t`. At the agent's goal (with goal blocking) this also forbids
    /// finishing at or before `t`.
    Vertex { v: usize, t: usize },
    /// Not moving `u → v` between `t` and `t + 1`.
    Edge { u: usize, v: usize, t: usize },
}
