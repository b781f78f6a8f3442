//! MAPF-LNS2 (Li, Chen, Harabor, Stuckey, Koenig, AAAI 2022): repair collisions by large
//! neighbourhood search, optionally followed by anytime cost improvement (MAPF-LNS).

use rand::seq::{IndexedRandom, SliceRandom};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::hash::FxSet;
use super::space_time_astar::{Avoid, SearchFailure, SpaceTimeAStar};
use super::{Cost, Deadline, Instance, PathTable, Sipps, SolverFailure};

/// Agents replanned per iteration (the paper's N).
pub const NEIGHBOURHOOD: usize = 8;
/// Reaction factor of the adaptive destroy-strategy weights.
const REACTION: f64 = 0.1;
/// Iteration cap when no time limit is set (keeps unsolvable instances from running forever).
pub const MAX_ITERATIONS_WITHOUT_LIMIT: usize = 200_000;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Destroy {
    Collision,
    Target,
    Random,
}

const STRATEGIES: [Destroy; 3] = [Destroy::Collision, Destroy::Target, Destroy::Random];

struct Lns2<'i, 'a> {
    inst: &'i Instance<'a>,
    table: PathTable,
    costs: Vec<Cost>,
    /// Collision graph: `adj[a]` = agents whose paths collide with `a`'s.
    adj: Vec<FxSet<usize>>,
    pairs: usize,
    rng: ChaCha8Rng,
    weights: [f64; 3],
}

/// Runs MAPF-LNS2 and returns its first collision-free solution (or, with `anytime` and a
/// deadline, the best one found before the deadline).
///
/// 1. Initial solution: prioritized planning in a seeded random order where each agent takes
///    the path with the fewest collisions with the earlier ones (ties: cheapest), so it always
///    exists but may collide.
/// 2. Repair: choose a destroy strategy by roulette over adaptive weights (collision-based:
///    a connected part of the collision graph; target-based: agents around one agent's goal and
///    path; random: colliding agents), remove up to 8 agents' paths, replan them in random order
///    with the same collision-first search, keep the result if the number of colliding pairs
///    did not grow (and cost did not grow at equal collisions), reward the strategy by the
///    reduction.
pub fn solve(inst: &Instance, seed: u64, anytime: bool, deadline: &Deadline) -> Result<Vec<Vec<usize>>, SolverFailure> {
    let k = inst.num_agents();
    let mut s = Lns2 {
        inst,
        table: PathTable::new(inst.graph.num_vertices(), k, inst.goal_blocking),
        costs: vec![0; k],
        adj: vec![FxSet::default(); k],
        pairs: 0,
        rng: ChaCha8Rng::seed_from_u64(seed),
        weights: [1.0; 3],
    };
    let mut order: Vec<usize> = (0..k).collect();
    order.shuffle(&mut s.rng);
    for &a in &order {
        s.replan_soft(a, deadline)?;
    }
    for a in 0..k {
        s.refresh_collisions(a);
    }
    let mut iterations = 0usize;
    while s.pairs > 0 {
        if deadline.expired() {
            return Err(SolverFailure::Timeout);
        }
        iterations += 1;
        if iterations > MAX_ITERATIONS_WITHOUT_LIMIT && !has_limit(deadline) {
            return Err(SolverFailure::Failed(format!(
                "collisions remain after {MAX_ITERATIONS_WITHOUT_LIMIT} iterations"
            )));
        }
        s.repair_iteration(deadline)?;
    }
    if anytime && has_limit(deadline) {
        s.improve(deadline);
    }
    Ok((0..k).map(|i| s.table.path(i).to_vec()).collect())
}

fn has_limit(deadline: &Deadline) -> bool {
    deadline.is_limited()
}

impl Lns2<'_, '_> {
    fn search(&self, a: usize, avoid: Avoid, deadline: &Deadline) -> Result<Option<super::FoundPath>, SolverFailure> {
        if self.inst.graph.is_unit() {
            let s = Sipps {
                graph: self.inst.graph,
                h: &self.inst.h[a],
                table: &self.table,
                agent: a,
                hard: avoid == Avoid::Hard,
                deadline,
            };
            return match s.search(self.inst.starts[a], self.inst.goals[a]) {
                Ok(p) => Ok(Some(p)),
                Err(SearchFailure::NoPath) => Ok(None),
                Err(SearchFailure::Timeout) => Err(SolverFailure::Timeout),
            };
        }
        let s = SpaceTimeAStar {
            graph: self.inst.graph,
            h: &self.inst.h[a],
            table: &self.table,
            agent: a,
            constraints: None,
            tie_avoid: None,
            avoid,
            deadline,
        };
        match s.search(self.inst.starts[a], self.inst.goals[a]) {
            Ok(p) => Ok(Some(p)),
            Err(SearchFailure::NoPath) => Ok(None),
            Err(SearchFailure::Timeout) => Err(SolverFailure::Timeout),
        }
    }

    /// Replans `a` against every stored path with the collision-first search and stores it.
    fn replan_soft(&mut self, a: usize, deadline: &Deadline) -> Result<(), SolverFailure> {
        self.table.remove(a);
        let found = self
            .search(a, Avoid::SoftFirst, deadline)?
            .ok_or_else(|| SolverFailure::Failed(format!("agent {a} has no path at all")))?;
        self.costs[a] = found.cost;
        self.table.insert(a, &found.path);
        Ok(())
    }

    /// Recomputes `a`'s edges in the collision graph from its stored path.
    fn refresh_collisions(&mut self, a: usize) {
        for b in std::mem::take(&mut self.adj[a]) {
            if self.adj[b].remove(&a) {
                self.pairs -= 1;
            }
        }
        let mut buf = Vec::new();
        self.table.conflicts_of(a, self.table.path(a), &mut buf);
        for c in buf {
            let b = c.b;
            if self.adj[a].insert(b) {
                self.adj[b].insert(a);
                self.pairs += 1;
            }
        }
    }

    fn pairs_touching(&self, set: &[usize]) -> usize {
        let mut count = 0;
        for &a in set {
            for &b in &self.adj[a] {
                // Count pairs inside the set once.
                if !set.contains(&b) || a < b {
                    count += 1;
                }
            }
        }
        count
    }

    fn choose_strategy(&mut self) -> usize {
        let total: f64 = self.weights.iter().sum();
        let mut r = self.rng.random::<f64>() * total;
        for (i, &w) in self.weights.iter().enumerate() {
            if r < w {
                return i;
            }
            r -= w;
        }
        STRATEGIES.len() - 1
    }

    fn colliding_agents(&self) -> Vec<usize> {
        (0..self.inst.num_agents()).filter(|&a| !self.adj[a].is_empty()).collect()
    }

    /// Adds agents near the set's paths (found by random walks along them) until it has `N`.
    fn grow_by_walks(&mut self, set: &mut Vec<usize>) {
        let mut tries = 0;
        while set.len() < NEIGHBOURHOOD && tries < 4 * NEIGHBOURHOOD {
            tries += 1;
            let &a = set.choose(&mut self.rng).expect("non-empty");
            let path = self.table.path(a);
            let t = self.rng.random_range(0..path.len());
            let v = path[t];
            // Agents that pass v or one of its neighbours at about the same time compete for space.
            let mut found: Vec<usize> = Vec::new();
            for u in std::iter::once(v).chain(self.inst.graph.neighbors(v).map(|(u, _)| u)) {
                for &(tv, b) in self.table.visitors(u) {
                    let (tv, b) = (tv as usize, b as usize);
                    if tv + 1 >= t && tv <= t + 1 && !set.contains(&b) && !found.contains(&b) {
                        found.push(b);
                    }
                }
            }
            found.sort_unstable();
            if let Some(&b) = found.choose(&mut self.rng) {
                set.push(b);
            }
        }
    }

    fn neighbourhood(&mut self, strategy: Destroy) -> Vec<usize> {
        let colliding = self.colliding_agents();
        let &seed_agent = colliding.choose(&mut self.rng).expect("collisions exist");
        let mut set = vec![seed_agent];
        match strategy {
            Destroy::Collision => {
                // The seed's connected component of the collision graph, by a random walk
                // when it is larger than N.
                let mut comp = vec![seed_agent];
                let mut i = 0;
                while i < comp.len() {
                    let mut next: Vec<usize> =
                        self.adj[comp[i]].iter().copied().filter(|b| !comp.contains(b)).collect();
                    next.sort_unstable();
                    comp.extend(next);
                    i += 1;
                }
                if comp.len() <= NEIGHBOURHOOD {
                    set = comp;
                    self.grow_by_walks(&mut set);
                } else {
                    let mut cur = seed_agent;
                    let mut steps = 0;
                    while set.len() < NEIGHBOURHOOD && steps < 10 * NEIGHBOURHOOD {
                        steps += 1;
                        let mut nb: Vec<usize> = self.adj[cur].iter().copied().collect();
                        nb.sort_unstable();
                        cur = *nb.choose(&mut self.rng).expect("component member has a neighbour");
                        if !set.contains(&cur) {
                            set.push(cur);
                        }
                    }
                }
            }
            Destroy::Target => {
                // Agents that cross the seed's goal, and agents whose goals lie on its path.
                let goal = self.inst.goals[seed_agent];
                let path: FxSet<usize> = self.table.path(seed_agent).iter().copied().collect();
                let mut cands: Vec<usize> = (0..self.inst.num_agents())
                    .filter(|&b| b != seed_agent)
                    .filter(|&b| path.contains(&self.inst.goals[b]) || self.table.path(b).contains(&goal))
                    .collect();
                cands.shuffle(&mut self.rng);
                set.extend(cands.into_iter().take(NEIGHBOURHOOD - 1));
                self.grow_by_walks(&mut set);
            }
            Destroy::Random => {
                let mut cands: Vec<usize> = colliding.into_iter().filter(|&b| b != seed_agent).collect();
                cands.shuffle(&mut self.rng);
                set.extend(cands.into_iter().take(NEIGHBOURHOOD - 1));
                while set.len() < NEIGHBOURHOOD.min(self.inst.num_agents()) {
                    let b = self.rng.random_range(0..self.inst.num_agents());
                    if !set.contains(&b) {
                        set.push(b);
                    }
                }
            }
        }
        set
    }

    fn repair_iteration(&mut self, deadline: &Deadline) -> Result<(), SolverFailure> {
        let si = self.choose_strategy();
        let original = self.neighbourhood(STRATEGIES[si]);
        let old_pairs = self.pairs_touching(&original);
        let old: Vec<(Vec<usize>, Cost)> =
            original.iter().map(|&a| (self.table.path(a).to_vec(), self.costs[a])).collect();
        for &a in &original {
            self.table.remove(a);
        }
        let mut set = original.clone();
        set.shuffle(&mut self.rng);
        for &a in &set {
            self.replan_soft(a, deadline)?;
        }
        // Colliding pairs touching the set, recomputed from the new paths.
        let mut buf = Vec::new();
        let mut partners: FxSet<(usize, usize)> = FxSet::default();
        for &a in &set {
            buf.clear();
            self.table.conflicts_of(a, self.table.path(a), &mut buf);
            for c in &buf {
                partners.insert((a.min(c.b), a.max(c.b)));
            }
        }
        let new_pairs = partners.len();
        let old_cost: Cost = old.iter().map(|o| o.1).sum();
        let new_cost: Cost = set.iter().map(|&a| self.costs[a]).sum();
        let accept = new_pairs < old_pairs || (new_pairs == old_pairs && new_cost <= old_cost);
        let reward = old_pairs.saturating_sub(new_pairs) as f64;
        self.weights[si] = (REACTION * reward + (1.0 - REACTION) * self.weights[si]).max(1e-3);
        if accept {
            for &a in &set {
                self.refresh_collisions(a);
            }
        } else {
            self.restore(&original, old);
        }
        Ok(())
    }

    fn restore(&mut self, agents: &[usize], old: Vec<(Vec<usize>, Cost)>) {
        for &a in agents {
            self.table.remove(a);
        }
        for (&a, (path, cost)) in agents.iter().zip(old) {
            self.table.insert(a, &path);
            self.costs[a] = cost;
        }
    }

    /// Anytime cost improvement (MAPF-LNS): replan random groups of agents around everyone
    /// else's (hard) paths and keep the result when the sum of costs drops.
    fn improve(&mut self, deadline: &Deadline) {
        let k = self.inst.num_agents();
        if k < 2 {
            return;
        }
        while !deadline.expired() {
            let mut set: Vec<usize> = (0..k).collect();
            set.shuffle(&mut self.rng);
            set.truncate(NEIGHBOURHOOD.min(k));
            let old: Vec<(Vec<usize>, Cost)> =
                set.iter().map(|&a| (self.table.path(a).to_vec(), self.costs[a])).collect();
            let old_cost: Cost = old.iter().map(|o| o.1).sum();
            for &a in &set {
                self.table.remove(a);
            }
            let mut ok = true;
            for &a in &set {
                match self.search(a, Avoid::Hard, deadline) {
                    Ok(Some(p)) => {
                        self.costs[a] = p.cost;
                        self.table.insert(a, &p.path);
                    }
                    _ => {
                        ok = false;
                        break;
                    }
                }
            }
            let new_cost: Cost = set.iter().filter(|&&a| self.table.has_path(a)).map(|&a| self.costs[a]).sum();
            if !ok || new_cost >= old_cost {
                self.restore(&set, old);
            }
        }
    }
}
