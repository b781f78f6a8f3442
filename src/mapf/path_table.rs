//! Where every planned agent is at every time: the reservation table shared by the solvers.

use super::{Conflict, ConflictKind};

/// The paths of a set of agents, indexed by vertex so that "who is at v at t?" is cheap.
///
/// An agent's path occupies `path[t]` at each `t < len`; with goal blocking it then occupies its
/// goal for every `t >= len` (its *tail*). Used as hard reservations (prioritized planning, SIPP)
/// and as soft obstacles counted as collisions (EECBS low level, LNS2).
#[derive(Clone, Debug)]
pub struct PathTable {
    goal_blocking: bool,
    visits: Vec<Vec<(u32, u32)>>,
    tails: Vec<Vec<(u32, u32)>>,
    paths: Vec<Vec<usize>>,
    horizon: usize,
}

impl PathTable {
    pub fn new(num_vertices: usize, num_agents: usize, goal_blocking: bool) -> Self {
        PathTable {
            goal_blocking,
            visits: vec![Vec::new(); num_vertices],
            tails: vec![Vec::new(); num_vertices],
            paths: vec![Vec::new(); num_agents],
            horizon: 0,
        }
    }

    pub fn goal_blocking(&self) -> bool {
        self.goal_blocking
    }

    /// An upper bound on every stored path's length: after it, the table no longer changes.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// Stores `path` for `agent` (replacing its old one).
    pub fn insert(&mut self, agent: usize, path: &[usize]) {
        self.remove(agent);
        for (t, &v) in path.iter().enumerate() {
            self.visits[v].push((t as u32, agent as u32));
        }
        if self.goal_blocking {
            if let Some(&g) = path.last() {
                self.tails[g].push((path.len() as u32, agent as u32));
            }
        }
        self.horizon = self.horizon.max(path.len());
        self.paths[agent] = path.to_vec();
    }

    /// Removes `agent`'s path, if any.
    pub fn remove(&mut self, agent: usize) {
        let path = std::mem::take(&mut self.paths[agent]);
        let a = agent as u32;
        for (t, &v) in path.iter().enumerate() {
            let list = &mut self.visits[v];
            if let Some(i) = list.iter().position(|&e| e == (t as u32, a)) {
                list.swap_remove(i);
            }
        }
        if let Some(&g) = path.last() {
            self.tails[g].retain(|&(_, b)| b != a);
        }
    }

    /// `agent`'s stored path (empty if none).
    pub fn path(&self, agent: usize) -> &[usize] {
        &self.paths[agent]
    }

    pub fn has_path(&self, agent: usize) -> bool {
        !self.paths[agent].is_empty()
    }

    /// Where `agent` is at `t` (`None` when it has no path, or left the graph at its goal).
    #[inline]
    pub fn position(&self, agent: usize, t: usize) -> Option<usize> {
        let p = &self.paths[agent];
        if t < p.len() {
            Some(p[t])
        } else if self.goal_blocking {
            p.last().copied()
        } else {
            None
        }
    }

    /// Every (time, agent) visit stored at `v` (tails excluded).
    pub fn visitors(&self, v: usize) -> &[(u32, u32)] {
        &self.visits[v]
    }

    /// How many agents other than `skip` are at `v` at `t`.
    #[inline]
    pub fn vertex_count(&self, v: usize, t: usize, skip: usize) -> usize {
        let (t, s) = (t as u32, skip as u32);
        self.visits[v].iter().filter(|&&(tv, b)| tv == t && b != s).count()
            + self.tails[v].iter().filter(|&&(from, b)| from <= t && b != s).count()
    }

    /// How many agents other than `skip` move `v → u` between `t` and `t + 1` (a swap with `u → v`).
    #[inline]
    pub fn swap_count(&self, u: usize, v: usize, t: usize, skip: usize) -> usize {
        let (t32, s) = (t as u32, skip as u32);
        self.visits[v]
            .iter()
            .filter(|&&(tv, b)| tv == t32 && b != s && self.position(b as usize, t + 1) == Some(u))
            .count()
    }

    /// How many visits of agents other than `skip` fall on `v` at times `>= t` (what an agent
    /// that stays at `v` forever from `t` on would collide with).
    pub fn future_count(&self, v: usize, t: usize, skip: usize) -> usize {
        let (t, s) = (t as u32, skip as u32);
        self.visits[v].iter().filter(|&&(tv, b)| tv >= t && b != s).count()
            + self.tails[v].iter().filter(|&&(_, b)| b != s).count()
    }

    /// The last time an agent other than `skip` visits `v` (tails excluded).
    pub fn last_visit(&self, v: usize, skip: usize) -> Option<usize> {
        let s = skip as u32;
        self.visits[v].iter().filter(|e| e.1 != s).map(|e| e.0 as usize).max()
    }

    /// Sorted times at which agents other than `skip` occupy `v`, and the time from which `v`
    /// is occupied forever (a tail), if any.
    pub fn occupied_times(&self, v: usize, skip: usize) -> (Vec<usize>, Option<usize>) {
        let s = skip as u32;
        let mut times: Vec<usize> = self.visits[v].iter().filter(|e| e.1 != s).map(|e| e.0 as usize).collect();
        times.sort_unstable();
        times.dedup();
        let tail = self.tails[v].iter().filter(|e| e.1 != s).map(|e| e.0 as usize).min();
        (times, tail)
    }

    /// Every conflict between `path` (for `agent`, not necessarily stored) and the stored paths of
    /// the other agents.
    pub fn conflicts_of(&self, agent: usize, path: &[usize], out: &mut Vec<Conflict>) {
        let a = agent as u32;
        for (t, &v) in path.iter().enumerate() {
            for &(tv, b) in &self.visits[v] {
                if tv as usize == t && b != a {
                    out.push(Conflict { a: agent, b: b as usize, kind: ConflictKind::Vertex { v, t } });
                }
            }
            for &(from, b) in &self.tails[v] {
                if from as usize <= t && b != a {
                    out.push(Conflict { a: agent, b: b as usize, kind: ConflictKind::Vertex { v, t } });
                }
            }
            if t + 1 < path.len() {
                let w = path[t + 1];
                if w != v {
                    for &(tw, b) in &self.visits[w] {
                        if tw as usize == t && b != a && self.position(b as usize, t + 1) == Some(v) {
                            out.push(Conflict { a: agent, b: b as usize, kind: ConflictKind::Swap { u: v, v: w, t } });
                        }
                    }
                }
            }
        }
        if self.goal_blocking {
            if let Some(&g) = path.last() {
                for &(tv, b) in &self.visits[g] {
                    if tv as usize >= path.len() && b != a {
                        out.push(Conflict {
                            a: agent,
                            b: b as usize,
                            kind: ConflictKind::Vertex { v: g, t: tv as usize },
                        });
                    }
                }
            }
        }
    }
}
