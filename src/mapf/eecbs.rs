//! EECBS (Li, Ruml, Koenig, AAAI 2021): bounded-suboptimal conflict-based search.

use std::collections::BTreeSet;
use std::rc::Rc;

use super::space_time_astar::{Avoid, SearchFailure, SpaceTimeAStar};
use super::{AgentConstraints, Conflict, ConflictKind, Constraint, Cost, Deadline, Instance, PathTable, SolverFailure};

/// Memory budget of the constraint tree: each node holds a path handle, cost and lower bound
/// per agent, so the node cap shrinks with k (about 1 GB; 400 000 nodes at k = 100).
pub const NODE_MEMORY_BYTES: usize = 1 << 30;

/// Largest number of high-level nodes for `k` agents before giving up.
pub fn max_nodes(k: usize) -> usize {
    (NODE_MEMORY_BYTES / (24 * k + 128)).max(1000)
}

const NONE: usize = usize::MAX;

/// Focal bound of the root's single-agent searches. The root takes, per agent, the path with
/// the fewest conflicts among its *shortest* paths, so that the whole suboptimality budget w is
/// spent on resolving conflicts (a root that detours around conflicts inside the bound is
/// conflict-free, accepted at once, and needlessly suboptimal on easy instances).
const ROOT_W: f64 = 1.0;

struct HlNode {
    parent: usize,
    /// The constraint this node added to its parent's (none at the root).
    constraint: Option<(usize, Constraint)>,
    paths: Vec<Rc<Vec<usize>>>,
    costs: Vec<Cost>,
    lbs: Vec<Cost>,
    cost: Cost,
    /// Σ per-agent lower bounds from the focal low level: a lower bound on this node's subtree.
    lb: Cost,
    conflicts: Vec<Conflict>,
    /// Estimated cost of the best solution below this node (cost + learned cost-to-go).
    f_hat: f64,
}

impl HlNode {
    fn d(&self) -> usize {
        self.conflicts.len()
    }
}

/// The three orders of explicit estimation search over the open high-level nodes.
#[derive(Default)]
struct Lists {
    cleanup: BTreeSet<(Cost, usize)>,
    open: BTreeSet<(u64, usize)>,
    focal: BTreeSet<(usize, u64, usize)>,
    bound: f64,
}

fn fkey(f: f64) -> u64 {
    // Non-negative floats order like their bit patterns.
    f.max(0.0).to_bits()
}

struct Eecbs<'i, 'a> {
    inst: &'i Instance<'a>,
    w: f64,
    nodes: Vec<HlNode>,
    lists: Lists,
    table: PathTable,
    table_paths: Vec<Option<Rc<Vec<usize>>>>,
    /// Goal vertices of all agents (low-level tie-breaking away from target conflicts).
    goal_mask: Vec<bool>,
    /// Per agent (unit graphs): distance from its start, and how many vertices lie on its
    /// shortest paths at each time (a width of 1 marks a vertex every shortest path uses).
    from_start: Vec<Vec<Cost>>,
    layer_width: Vec<Vec<u32>>,
    /// Online estimates of the one-step errors in cost and in distance-to-go (conflicts).
    err_cost_sum: f64,
    err_d_sum: f64,
    err_count: usize,
}

/// Runs EECBS with suboptimality bound `w`. Returns the paths and the proven lower bound
/// (the smallest `lb` among unexpanded nodes when the solution was chosen); the solution's
/// SoC is at most `w` times that bound, and the number of high-level nodes generated.
///
/// Low level: focal search (bound `w`; 1 at the root, see [`ROOT_W`]) minimising collisions
/// with the other agents' paths, ties broken away from other agents' goals.
/// High level: EES with CLEANUP (by lower bound), OPEN (by f̂ = cost + ĥ) and FOCAL (by the
/// number of conflicts among nodes with f̂ ≤ w·min f̂), ĥ learned online from the one-step
/// errors as in the paper. Conflicts are split cardinal first (see `choose_conflict`); a child that keeps the cost and
/// has fewer conflicts is adopted by its parent instead of branching (bypassing).
pub fn solve(inst: &Instance, w: f64, deadline: &Deadline) -> Result<(Vec<Vec<usize>>, Cost, usize), SolverFailure> {
    let k = inst.num_agents();
    let mut s = Eecbs {
        inst,
        w: w.max(1.0),
        nodes: Vec::new(),
        lists: Lists::default(),
        table: PathTable::new(inst.graph.num_vertices(), k, inst.goal_blocking),
        table_paths: vec![None; k],
        goal_mask: {
            let mut m = vec![false; inst.graph.num_vertices()];
            for &g in inst.goals {
                m[g] = true;
            }
            m
        },
        err_cost_sum: 0.0,
        err_d_sum: 0.0,
        err_count: 0,
        from_start: Vec::new(),
        layer_width: Vec::new(),
    };
    if inst.graph.is_unit() {
        for i in 0..k {
            let ds = inst.graph.distances_to(inst.starts[i]);
            let c = inst.h[i][inst.starts[i]];
            let mut width = vec![0u32; c as usize + 1];
            for v in 0..inst.graph.num_vertices() {
                if ds[v] != super::UNREACHABLE && inst.h[i][v] != super::UNREACHABLE && ds[v] + inst.h[i][v] == c {
                    width[ds[v] as usize] += 1;
                }
            }
            s.from_start.push(ds);
            s.layer_width.push(width);
        }
    }
    s.root(deadline)?;
    loop {
        if deadline.expired() {
            return Err(SolverFailure::Timeout);
        }
        let Some(id) = s.select() else {
            return Err(SolverFailure::Failed("every constraint tree branch is infeasible".into()));
        };
        if s.nodes[id].conflicts.is_empty() {
            let lb = s.lists.cleanup.first().map_or(s.nodes[id].lb, |&(l, _)| l.min(s.nodes[id].lb));
            let paths = s.nodes[id].paths.iter().map(|p| p.as_ref().clone()).collect();
            return Ok((paths, lb, s.nodes.len()));
        }
        if s.nodes.len() > max_nodes(k) {
            return Err(SolverFailure::Failed(format!("more than {} high-level nodes", max_nodes(k))));
        }
        s.expand(id, deadline)?;
    }
}

impl Eecbs<'_, '_> {
    fn low_level(
        &self,
        agent: usize,
        cons: &AgentConstraints,
        w: f64,
        deadline: &Deadline,
    ) -> Result<Option<super::FoundPath>, SolverFailure> {
        let search = SpaceTimeAStar {
            graph: self.inst.graph,
            h: &self.inst.h[agent],
            table: &self.table,
            agent,
            constraints: Some(cons),
            tie_avoid: Some(&self.goal_mask),
            avoid: Avoid::Focal(w),
            deadline,
        };
        match search.search(self.inst.starts[agent], self.inst.goals[agent]) {
            Ok(p) => Ok(Some(p)),
            Err(SearchFailure::NoPath) => Ok(None),
            Err(SearchFailure::Timeout) => Err(SolverFailure::Timeout),
        }
    }

    /// Makes the reservation table hold exactly `paths`.
    fn sync_table(&mut self, node: usize) {
        for i in 0..self.inst.num_agents() {
            let p = &self.nodes[node].paths[i];
            if self.table_paths[i].as_ref().is_none_or(|q| !Rc::ptr_eq(p, q)) {
                self.table.insert(i, p);
                self.table_paths[i] = Some(p.clone());
            }
        }
    }

    fn root(&mut self, deadline: &Deadline) -> Result<(), SolverFailure> {
        let k = self.inst.num_agents();
        let (mut paths, mut costs, mut lbs) = (Vec::with_capacity(k), Vec::with_capacity(k), Vec::with_capacity(k));
        for i in 0..k {
            let cons = AgentConstraints::new(self.inst.goals[i], []);
            let Some(found) = self.low_level(i, &cons, ROOT_W, deadline)? else {
                return Err(SolverFailure::Failed(format!("agent {i} has no path")));
            };
            self.table.insert(i, &found.path);
            let p = Rc::new(found.path);
            self.table_paths[i] = Some(p.clone());
            paths.push(p);
            costs.push(found.cost);
            lbs.push(found.lower_bound.max(self.inst.h[i][self.inst.starts[i]]));
        }
        let mut conflicts = Vec::new();
        let mut buf = Vec::new();
        for (i, p) in paths.iter().enumerate() {
            buf.clear();
            self.table.conflicts_of(i, p, &mut buf);
            conflicts.extend(buf.iter().filter(|c| c.b > i));
        }
        let node = HlNode {
            parent: NONE,
            constraint: None,
            cost: costs.iter().sum(),
            lb: lbs.iter().sum(),
            paths,
            costs,
            lbs,
            conflicts,
            f_hat: 0.0,
        };
        self.push(node);
        Ok(())
    }

    fn h_hat(&self, cost: Cost, d: usize) -> f64 {
        if self.err_count == 0 {
            return cost as f64;
        }
        let n = self.err_count as f64;
        let ed = (self.err_d_sum / n).min(0.99);
        let ec = (self.err_cost_sum / n).max(0.0);
        let d_hat = d as f64 / (1.0 - ed);
        cost as f64 + ec * d_hat
    }

    fn push(&mut self, mut node: HlNode) -> usize {
        node.f_hat = self.h_hat(node.cost, node.d());
        let id = self.nodes.len();
        self.nodes.push(node);
        self.insert_lists(id);
        id
    }

    fn insert_lists(&mut self, id: usize) {
        let n = &self.nodes[id];
        let fk = fkey(n.f_hat);
        self.lists.cleanup.insert((n.lb, id));
        self.lists.open.insert((fk, id));
        if n.f_hat <= self.lists.bound {
            self.lists.focal.insert((n.d(), fk, id));
        }
        self.refresh_focal();
    }

    /// Keeps FOCAL = { n in OPEN : f̂(n) ≤ w · min f̂ } after the minimum moved.
    fn refresh_focal(&mut self) {
        let Some(&(fmin, _)) = self.lists.open.first() else {
            self.lists.focal.clear();
            return;
        };
        let nb = self.w * f64::from_bits(fmin);
        let ob = self.lists.bound;
        if nb > ob {
            let lo = if ob < 0.0 { 0 } else { fkey(ob) + 1 };
            for &(fk, id) in self.lists.open.range((lo, 0)..) {
                if f64::from_bits(fk) > nb {
                    break;
                }
                self.lists.focal.insert((self.nodes[id].d(), fk, id));
            }
        } else if nb < ob {
            let drop: Vec<(u64, usize)> = self
                .lists
                .open
                .range((fkey(nb) + 1, 0)..)
                .take_while(|&&(fk, _)| f64::from_bits(fk) <= ob)
                .copied()
                .collect();
            for (fk, id) in drop {
                self.lists.focal.remove(&(self.nodes[id].d(), fk, id));
            }
        }
        self.lists.bound = nb;
    }

    fn remove_lists(&mut self, id: usize) {
        let n = &self.nodes[id];
        let fk = fkey(n.f_hat);
        self.lists.cleanup.remove(&(n.lb, id));
        self.lists.open.remove(&(fk, id));
        self.lists.focal.remove(&(n.d(), fk, id));
        self.refresh_focal();
    }

    /// EES node selection (the paper's SELECTNODE).
    fn select(&mut self) -> Option<usize> {
        let &(lb_min, best_lb) = self.lists.cleanup.first()?;
        let bound = self.w * lb_min as f64;
        let pick = match self.lists.focal.first() {
            Some(&(_, _, id)) if self.nodes[id].cost as f64 <= bound => id,
            _ => match self.lists.open.first() {
                Some(&(_, id)) if self.nodes[id].cost as f64 <= bound => id,
                _ => best_lb,
            },
        };
        self.remove_lists(pick);
        Some(pick)
    }

    /// `agent`'s constraints at `node` (collected along the path to the root) plus `extra`.
    fn constraints_for(&self, mut node: usize, agent: usize, extra: Constraint) -> AgentConstraints {
        let mut list = vec![extra];
        while node != NONE {
            if let Some((a, c)) = self.nodes[node].constraint {
                if a == agent {
                    list.push(c);
                }
            }
            node = self.nodes[node].parent;
        }
        AgentConstraints::new(self.inst.goals[agent], list)
    }

    /// Whether agent `a` at `node` surely cannot avoid (v, t) without a cost increase: its path
    /// is a shortest path and every shortest path passes v at t, or it sits at its goal v by t
    /// (a target conflict: the constraint makes it finish later).
    fn must_use(&self, node: usize, a: usize, v: usize, t: usize) -> bool {
        let n = &self.nodes[node];
        let len = n.paths[a].len();
        if self.inst.goal_blocking && v == self.inst.goals[a] && t + 1 >= len {
            return true;
        }
        if self.layer_width.is_empty() {
            return false;
        }
        let c = self.inst.h[a][self.inst.starts[a]];
        n.costs[a] == c
            && self.from_start[a][v] == t as Cost
            && self.inst.h[a][v] + t as Cost == c
            && self.layer_width[a][t] == 1
    }

    /// Conflict prioritisation: cardinal (both agents' costs must rise) before semi-cardinal
    /// before the rest, detected cheaply from shortest-path layers; then the earliest.
    fn choose_conflict(&self, node: usize) -> Conflict {
        let rank = |c: &Conflict| -> usize {
            match c.kind {
                ConflictKind::Vertex { v, t } => {
                    self.must_use(node, c.a, v, t) as usize + self.must_use(node, c.b, v, t) as usize
                }
                ConflictKind::Swap { u, v, t } => {
                    (self.must_use(node, c.a, u, t) && self.must_use(node, c.a, v, t + 1)) as usize
                        + (self.must_use(node, c.b, v, t) && self.must_use(node, c.b, u, t + 1)) as usize
                }
            }
        };
        *self.nodes[node]
            .conflicts
            .iter()
            .min_by_key(|c| (2 - rank(c), c.time(), c.a.min(c.b), c.a.max(c.b)))
            .expect("has conflicts")
    }

    fn expand(&mut self, id: usize, deadline: &Deadline) -> Result<(), SolverFailure> {
        let conflict = self.choose_conflict(id);
        self.sync_table(id);
        let mut children: Vec<HlNode> = Vec::with_capacity(2);
        for (agent, constraint) in conflict.constraints() {
            let with_new = self.constraints_for(id, agent, constraint);
            let Some(found) = self.low_level(agent, &with_new, self.w, deadline)? else {
                continue;
            };
            let parent = &self.nodes[id];
            let mut conflicts: Vec<Conflict> =
                parent.conflicts.iter().filter(|c| c.a != agent && c.b != agent).copied().collect();
            self.table.conflicts_of(agent, &found.path, &mut conflicts);
            let mut paths = parent.paths.clone();
            let mut costs = parent.costs.clone();
            let mut lbs = parent.lbs.clone();
            paths[agent] = Rc::new(found.path);
            costs[agent] = found.cost;
            lbs[agent] = lbs[agent].max(found.lower_bound);
            children.push(HlNode {
                parent: id,
                constraint: Some((agent, constraint)),
                cost: parent.cost - parent.costs[agent] + found.cost,
                lb: parent.lb - parent.lbs[agent] + lbs[agent],
                paths,
                costs,
                lbs,
                conflicts,
                f_hat: 0.0,
            });
        }
        if children.is_empty() {
            return Ok(());
        }
        // Learn the one-step errors from the best child.
        let (pc, pd) = (self.nodes[id].cost, self.nodes[id].d());
        let best = children.iter().min_by_key(|c| (c.cost, c.d())).expect("non-empty");
        self.err_cost_sum += best.cost as f64 - pc as f64;
        self.err_d_sum += best.d() as f64 - (pd as f64 - 1.0);
        self.err_count += 1;
        // Bypass: adopt a child's path when it costs no more and has fewer conflicts.
        if let Some(pos) = children.iter().position(|c| c.cost <= pc && c.d() < pd) {
            let child = children.swap_remove(pos);
            let (agent, _) = child.constraint.expect("child has a constraint");
            let node = &mut self.nodes[id];
            node.paths[agent] = child.paths[agent].clone();
            node.costs[agent] = child.costs[agent];
            node.cost = child.cost;
            node.conflicts = child.conflicts;
            let (cost, d) = (node.cost, node.d());
            self.nodes[id].f_hat = self.h_hat(cost, d);
            self.insert_lists(id);
            return Ok(());
        }
        for c in children {
            self.push(c);
        }
        Ok(())
    }
}
