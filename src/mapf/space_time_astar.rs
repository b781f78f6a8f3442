//! Single-agent search in (vertex, time) against a reservation table: plain A*, collision-first
//! A* (for LNS2 repairs) and focal search (the EECBS low level).

use std::cmp::Reverse;
use std::collections::{BTreeSet, BinaryHeap};

use super::hash::FxMap;
use super::{AgentConstraints, Cost, Deadline, Graph, PathTable};

/// How the other agents' paths in the table are treated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Avoid {
    /// Never share a vertex or swap with them (prioritized planning).
    Hard,
    /// Minimise the number of collisions with them first, then cost (LNS2's repair objective;
    /// on unit graphs LNS2 uses the equivalent, faster [`super::Sipps`]).
    SoftFirst,
    /// Bounded-suboptimal focal search: cost ≤ w · (lower bound), fewest collisions among those
    /// (the EECBS low level).
    Focal(f64),
}

/// Why a search returned no path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SearchFailure {
    /// The (finite, see [`SpaceTimeAStar`]) search space holds no path.
    NoPath,
    /// The deadline passed.
    Timeout,
}

/// A found path with what the search learned about it.
#[derive(Clone, Debug)]
pub struct FoundPath {
    /// Vertex per timestep, from the start to the last arrival at the goal.
    pub path: Vec<usize>,
    /// Cost of the path (moves and waits up to the last arrival).
    pub cost: Cost,
    /// A lower bound on the cost of any path satisfying the constraints (focal search: f_min).
    pub lower_bound: Cost,
    /// Collisions with the table's paths (0 under [`Avoid::Hard`]).
    pub collisions: usize,
}

/// Space-time A* with a reservation table.
///
/// The time dimension is made finite: after the table's horizon and the last constraint nothing
/// changes any more, so every time `t ≥ cap` is merged into one layer `cap` (and waiting there is
/// pointless). The search therefore always terminates, reporting `NoPath` when the goal cannot be
/// reached (e.g. blocked forever by an agent sitting at its goal).
pub struct SpaceTimeAStar<'a> {
    pub graph: &'a Graph,
    /// Cost-to-goal of every vertex (a perfect single-agent heuristic, admissible and consistent).
    pub h: &'a [Cost],
    pub table: &'a PathTable,
    pub agent: usize,
    pub constraints: Option<&'a AgentConstraints>,
    pub avoid: Avoid,
    /// Vertices to steer clear of when it costs nothing (ties after collisions and f): the
    /// goals of the other agents, where a path that passes after their arrival would collide.
    pub tie_avoid: Option<&'a [bool]>,
    pub deadline: &'a Deadline,
}

#[derive(Clone, Copy)]
struct Node {
    v: u32,
    t: u32,
    c: u32,
    /// Visits to `tie_avoid` vertices (a tie-breaker only).
    p: u32,
    terminal: bool,
    parent: u32,
    g: Cost,
    f: Cost,
}

const NONE: u32 = u32::MAX;

impl<'a> SpaceTimeAStar<'a> {
    /// Finds a path from `start` (at time 0) to `goal`.
    pub fn search(&self, start: usize, goal: usize) -> Result<FoundPath, SearchFailure> {
        if self.h[start] == super::graph::UNREACHABLE {
            return Err(SearchFailure::NoPath);
        }
        let hard = self.avoid == Avoid::Hard;
        if hard && self.table.vertex_count(start, 0, self.agent) > 0 {
            return Err(SearchFailure::NoPath);
        }
        let cmax = self.constraints.map_or(0, |c| c.max_time());
        let cap = self.table.horizon().max(cmax) + 1;
        // A goal constraint at t forbids *finishing* by t only when the agent stays there;
        // an agent that leaves the graph on arrival is unaffected by later goal constraints.
        let earliest = if self.table.goal_blocking() { self.constraints.map_or(0, |c| c.earliest_finish()) } else { 0 };
        // On unit graphs cost = finishing time, so a finishing-time floor tightens f: CBS goal
        // constraints always; without collision budget (hard, collision-first), also the last
        // time another agent visits the goal. Focal's f must stay a bound on paths that may
        // collide, so it only takes the constraint floor.
        let floor: Cost = if !self.graph.is_unit() {
            0
        } else {
            let last_visit = match self.avoid {
                Avoid::Focal(_) => None,
                _ if self.table.goal_blocking() => self.table.last_visit(goal, self.agent),
                _ => None,
            };
            earliest.max(last_visit.map_or(0, |t| t + 1)) as Cost
        };
        let mut nodes: Vec<Node> = Vec::with_capacity(1024);
        let mut best: FxMap<u64, u32> = FxMap::default();
        let key = |v: usize, t: usize| -> u64 { (v as u64) * (cap as u64 + 1) + t.min(cap) as u64 };
        let c0 = if hard { 0 } else { self.table.vertex_count(start, 0, self.agent) as u32 };
        nodes.push(Node {
            v: start as u32,
            t: 0,
            c: c0,
            p: 0,
            terminal: false,
            parent: NONE,
            g: 0,
            f: self.h[start].max(floor),
        });
        best.insert(key(start, 0), 0);

        // Lexicographic modes use one heap; focal mode uses OPEN (by f) and FOCAL (by collisions).
        let mut heap: BinaryHeap<Reverse<(u32, Cost, u32, Cost, Cost, u32)>> = BinaryHeap::new();
        let mut open: BTreeSet<(Cost, u32)> = BTreeSet::new();
        let w = match self.avoid {
            Avoid::Focal(w) => Some(w.max(1.0)),
            _ => None,
        };
        let h = self.h;
        // Ties: fewer visits of avoided vertices, closer to the goal, deeper.
        let focal_key = |n: &Node, id: u32| Reverse((n.c, n.f, n.p, h[n.v as usize], Cost::MAX - n.g, id));
        let lex_key = |n: &Node, id: u32| {
            if hard {
                Reverse((0, n.f, n.p, h[n.v as usize], Cost::MAX - n.g, id))
            } else {
                Reverse((n.c, n.f, n.p, h[n.v as usize], Cost::MAX - n.g, id))
            }
        };
        let bound_of = |fmin: Cost, w: f64| -> Cost { (fmin as f64 * w).floor() as Cost };
        let mut bound: Cost = 0;
        match w {
            Some(w) => {
                open.insert((nodes[0].f, 0));
                bound = bound_of(nodes[0].f, w);
                heap.push(focal_key(&nodes[0], 0));
            }
            None => heap.push(lex_key(&nodes[0], 0)),
        }
        let mut in_open: Vec<bool> = vec![true];
        let mut expansions = 0usize;
        let agent = self.agent;

        while let Some(Reverse((_, _, _, _, _, id))) = heap.pop() {
            let n = nodes[id as usize];
            if !in_open[id as usize] {
                continue;
            }
            in_open[id as usize] = false;
            let mut fmin = n.f;
            if w.is_some() {
                open.remove(&(n.f, id));
                fmin = open.first().map_or(n.f, |&(f, _)| f.min(n.f));
            }
            expansions += 1;
            if expansions % 1024 == 0 && self.deadline.expired() {
                return Err(SearchFailure::Timeout);
            }
            let (v, t) = (n.v as usize, n.t as usize);
            if n.terminal {
                return Ok(self.finish(&nodes, id, fmin, n.c as usize, goal));
            }
            if v == goal && t >= earliest {
                let future = if self.table.goal_blocking() { self.table.future_count(goal, t + 1, agent) } else { 0 };
                if future == 0 {
                    return Ok(self.finish(&nodes, id, fmin, n.c as usize, goal));
                }
                if !hard {
                    // Finishing here costs `future` more collisions: queue that as its own node.
                    let term = Node { terminal: true, c: n.c + future as u32, parent: id, f: n.g, ..n };
                    let tid = nodes.len() as u32;
                    nodes.push(term);
                    in_open.push(true);
                    match w {
                        Some(_) => {
                            open.insert((term.f, tid));
                            if term.f <= bound {
                                heap.push(focal_key(&term, tid));
                            }
                        }
                        None => heap.push(lex_key(&term, tid)),
                    }
                }
            }
            // Successors: wait (only while the world still changes) and moves.
            let nt = t + 1;
            let wait = if t < cap { Some((v, self.graph.wait_cost())) } else { None };
            for (u, step) in wait.into_iter().chain(self.graph.neighbors(v)) {
                let hu = self.h[u];
                if hu == super::graph::UNREACHABLE {
                    continue;
                }
                if let Some(cs) = self.constraints {
                    if cs.forbids_vertex(u, nt) || (u != v && cs.forbids_edge(v, u, t)) {
                        continue;
                    }
                }
                let mut dc = self.table.vertex_count(u, nt, agent);
                if u != v {
                    dc += self.table.swap_count(v, u, t, agent);
                }
                if hard && dc > 0 {
                    continue;
                }
                let child = Node {
                    v: u as u32,
                    t: nt as u32,
                    c: if hard { 0 } else { n.c + dc as u32 },
                    p: n.p + self.tie_avoid.is_some_and(|m| u != v && u != goal && m[u]) as u32,
                    terminal: false,
                    parent: id,
                    g: n.g + step,
                    f: (n.g + step + hu).max(floor),
                };
                let k = key(u, nt);
                if let Some(&old) = best.get(&k) {
                    let o = &nodes[old as usize];
                    let better = match self.avoid {
                        Avoid::SoftFirst => (child.c, child.g, child.p) < (o.c, o.g, o.p),
                        _ => (child.g, child.c, child.p) < (o.g, o.c, o.p),
                    };
                    if !better {
                        continue;
                    }
                    in_open[old as usize] = false;
                    if w.is_some() {
                        open.remove(&(o.f, old));
                    }
                }
                let cid = nodes.len() as u32;
                nodes.push(child);
                in_open.push(true);
                best.insert(k, cid);
                match w {
                    Some(_) => {
                        open.insert((child.f, cid));
                        if child.f <= bound {
                            heap.push(focal_key(&child, cid));
                        }
                    }
                    None => heap.push(lex_key(&child, cid)),
                }
            }
            // Focal: when f_min rises, admit the OPEN nodes that now fall under the bound.
            if let Some(w) = w {
                if let Some(&(f, _)) = open.first() {
                    let nb = bound_of(f, w);
                    if nb > bound {
                        for &(fo, oid) in open.range((bound + 1, 0)..) {
                            if fo > nb {
                                break;
                            }
                            heap.push(focal_key(&nodes[oid as usize], oid));
                        }
                        bound = nb;
                    }
                }
                if heap.is_empty() && !open.is_empty() {
                    // Every node under the bound is gone; continue from the cheapest one.
                    let &(f, _) = open.first().unwrap();
                    let nb = bound_of(f, w).max(f);
                    for &(fo, oid) in open.range((bound.min(f), 0)..) {
                        if fo > nb {
                            break;
                        }
                        heap.push(focal_key(&nodes[oid as usize], oid));
                    }
                    bound = nb;
                }
            }
        }
        Err(SearchFailure::NoPath)
    }

    fn finish(&self, nodes: &[Node], id: u32, fmin: Cost, collisions: usize, goal: usize) -> FoundPath {
        let mut path = Vec::with_capacity(nodes[id as usize].t as usize + 1);
        let mut cur = id;
        let mut last_t = u32::MAX;
        while cur != NONE {
            let n = &nodes[cur as usize];
            if n.t != last_t {
                path.push(n.v as usize);
                last_t = n.t;
            }
            cur = n.parent;
        }
        path.reverse();
        trim_goal_waits(&mut path, goal);
        let cost = path_cost(self.graph, &path);
        FoundPath { path, cost, lower_bound: fmin.min(cost), collisions }
    }
}

/// Drops waits at the goal at the end of a path (the agent's cost ends at its last arrival).
pub fn trim_goal_waits(path: &mut Vec<usize>, goal: usize) {
    while path.len() >= 2 && path[path.len() - 1] == goal && path[path.len() - 2] == goal {
        path.pop();
    }
}

/// Cost of a (trimmed) path: its moves and waits.
pub fn path_cost(graph: &Graph, path: &[usize]) -> Cost {
    path.windows(2)
        .map(|w| if w[0] == w[1] { graph.wait_cost() } else { graph.edge_cost(w[0], w[1]).unwrap_or(Cost::MAX / 4) })
        .sum()
}
