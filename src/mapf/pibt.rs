//! PIBT: priority inheritance with backtracking (Okumura et al., IJCAI 2019).

use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{Deadline, Instance, SolverFailure};

const NONE: usize = usize::MAX;

/// Runs PIBT step by step until every agent stands on its goal at the same time.
///
/// Each step, agents decide in priority order (priority = steps since last at goal + a seeded
/// random tie-breaker in [0, 1)); an agent takes its best free neighbour by distance to goal
/// and, if another undecided agent stands there, passes its priority on so that one moves out
/// first (backtracking when it cannot). Vertex and swap conflicts never occur by construction.
/// PIBT reaches every goal on graphs where each pair of adjacent vertices lies on a cycle but
/// does not guarantee all agents rest at their goals at once: two agents that must pass each
/// other in a corridor can push each other back and forth forever (seen on the MovingAI
/// warehouse from k = 50 on). A step cap (4 × |V|, at least 1000) turns that livelock into a
/// clear failure.
pub fn solve(inst: &Instance, seed: u64, deadline: &Deadline) -> Result<Vec<Vec<usize>>, SolverFailure> {
    let k = inst.num_agents();
    let n = inst.graph.num_vertices();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let tie: Vec<f64> = (0..k).map(|_| rng.random::<f64>()).collect();
    let mut elapsed = vec![0usize; k];
    let mut pos: Vec<usize> = inst.starts.to_vec();
    let mut history: Vec<Vec<usize>> = pos.iter().map(|&v| vec![v]).collect();
    let mut occupant = vec![NONE; n];
    for (i, &v) in pos.iter().enumerate() {
        occupant[v] = i;
    }
    let mut reserved = vec![NONE; n];
    let mut next = vec![NONE; k];
    let max_steps = (4 * n).max(1000);
    let mut state =
        Pibt { inst, pos: &mut pos, occupant: &mut occupant, reserved: &mut reserved, next: &mut next, rng: &mut rng };
    for step in 0..max_steps {
        if (0..k).all(|i| state.pos[i] == inst.goals[i]) {
            for (i, hist) in history.iter_mut().enumerate() {
                super::space_time_astar::trim_goal_waits(hist, inst.goals[i]);
            }
            return Ok(history);
        }
        if step % 16 == 0 && deadline.expired() {
            return Err(SolverFailure::Timeout);
        }
        let mut order: Vec<usize> = (0..k).collect();
        order.sort_by(|&a, &b| (elapsed[b] as f64 + tie[b]).total_cmp(&(elapsed[a] as f64 + tie[a])));
        for &a in &order {
            if state.next[a] == NONE {
                state.decide(a, NONE);
            }
        }
        for i in 0..k {
            let (from, to) = (state.pos[i], state.next[i]);
            state.reserved[to] = NONE;
            if state.occupant[from] == i {
                state.occupant[from] = NONE;
            }
            history[i].push(to);
        }
        for i in 0..k {
            let to = state.next[i];
            state.pos[i] = to;
            state.occupant[to] = i;
            state.next[i] = NONE;
            elapsed[i] = if to == inst.goals[i] { 0 } else { elapsed[i] + 1 };
        }
    }
    Err(SolverFailure::Failed(format!("agents were not all at their goals after {max_steps} steps")))
}

struct Pibt<'s, 'a> {
    inst: &'s Instance<'a>,
    pos: &'s mut Vec<usize>,
    occupant: &'s mut Vec<usize>,
    reserved: &'s mut Vec<usize>,
    next: &'s mut Vec<usize>,
    rng: &'s mut ChaCha8Rng,
}

impl Pibt<'_, '_> {
    /// Chooses agent `a`'s next vertex; `parent` is the agent that pushed it (or `NONE`).
    /// Returns false when `a` has to stay where it is.
    fn decide(&mut self, a: usize, parent: usize) -> bool {
        let here = self.pos[a];
        let h = &self.inst.h[a];
        let mut cands: Vec<usize> =
            std::iter::once(here).chain(self.inst.graph.neighbors(here).map(|(v, _)| v)).collect();
        cands.shuffle(self.rng);
        // Closer to the goal first; among equals, a vertex nobody stands on (fewer pushes).
        let occ = &self.occupant;
        cands.sort_by_key(|&v| (h[v], (occ[v] != NONE && occ[v] != a) as u8));
        let parent_pos = if parent == NONE { NONE } else { self.pos[parent] };
        for v in cands {
            if self.reserved[v] != NONE || v == parent_pos {
                continue;
            }
            self.next[a] = v;
            self.reserved[v] = a;
            let b = self.occupant[v];
            if b != NONE && b != a && self.next[b] == NONE && !self.decide(b, a) {
                // `b` stays at `v` (it re-reserved it); try the next candidate.
                continue;
            }
            return true;
        }
        self.next[a] = here;
        self.reserved[here] = a;
        false
    }
}
