//! Collision-first safe-interval search: the single-agent planner of LNS2 on unit graphs
//! (in the spirit of SIPPS, Li et al. 2022).

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use super::hash::FxMap;
use super::space_time_astar::{path_cost, trim_goal_waits, FoundPath, SearchFailure};
use super::{Cost, Deadline, Graph, PathTable};

/// Finds the path with the fewest collisions with the table's paths, cheapest among those
/// (the same objective as [`super::Avoid::SoftFirst`]), but over *time slots* instead of
/// single timesteps: each vertex's timeline is cut into collision-free intervals and the single
/// timesteps at which other agents stand there. Within a free interval the earliest arrival
/// with the fewest collisions dominates (it can wait for free), so a long free stretch is one
/// state instead of one per step; this keeps searches that cannot avoid a collision from
/// enumerating the whole collision-free space-time.
///
/// Unit-cost graphs only (cost = time is what makes the earliest arrival dominate). Vertex
/// occupancy from another agent's *tail* (sitting at its goal) is treated as single steps up
/// to the table horizon; there only the earliest and the latest arrival are generated, a
/// deliberate approximation that keeps the branching small.
pub struct Sipps<'a> {
    pub graph: &'a Graph,
    pub h: &'a [Cost],
    pub table: &'a PathTable,
    pub agent: usize,
    /// Forbid collisions instead of counting them.
    pub hard: bool,
    pub deadline: &'a Deadline,
}

const INF: usize = usize::MAX / 4;
const NONE: u32 = u32::MAX;
const SINGLE: u64 = 1 << 40;

/// The occupied timeline of one vertex.
struct Timeline {
    /// Sorted, distinct times < `tail` at which another agent is here.
    occupied: Vec<usize>,
    /// From this time on another agent sits here forever (`INF`: never).
    tail: usize,
}

/// A slot of a vertex timeline, ending at `hi`: free, or occupied at its single step.
#[derive(Clone, Copy, Debug)]
struct Slot {
    key: u64,
    hi: usize,
    free: bool,
}

#[derive(Clone, Copy)]
struct Node {
    v: u32,
    t: u32,
    c: u32,
    terminal: bool,
    parent: u32,
    hi: usize,
}

impl<'a> Sipps<'a> {
    fn timeline<'c>(&self, cache: &'c mut FxMap<usize, Timeline>, v: usize) -> &'c Timeline {
        cache.entry(v).or_insert_with(|| {
            let (times, tail) = self.table.occupied_times(v, self.agent);
            let tail = tail.unwrap_or(INF);
            Timeline { occupied: times.into_iter().filter(|&t| t < tail).collect(), tail }
        })
    }

    /// The slot containing time `t` at a vertex with timeline `tl` (times ≥ `cap` merge).
    fn slot(tl: &Timeline, t: usize, cap: usize) -> Slot {
        if t >= tl.tail {
            // Inside another agent's tail (tails start before `cap`): one slot per step, merged from `cap` on.
            if t >= cap {
                return Slot { key: SINGLE | cap as u64, hi: INF, free: false };
            }
            return Slot { key: SINGLE | t as u64, hi: t, free: false };
        }
        let k = tl.occupied.partition_point(|&o| o < t);
        if k < tl.occupied.len() && tl.occupied[k] == t {
            return Slot { key: SINGLE | t as u64, hi: t, free: false };
        }
        let hi = if k < tl.occupied.len() {
            tl.occupied[k] - 1
        } else if tl.tail == INF {
            INF
        } else {
            tl.tail - 1
        };
        Slot { key: k as u64, hi, free: true }
    }

    pub fn search(&self, start: usize, goal: usize) -> Result<FoundPath, SearchFailure> {
        use super::graph::UNREACHABLE;
        debug_assert!(self.graph.is_unit());
        if self.h[start] == UNREACHABLE {
            return Err(SearchFailure::NoPath);
        }
        let agent = self.agent;
        let cap = self.table.horizon() + 1;
        let blocking = self.table.goal_blocking();
        let floor = if blocking { self.table.last_visit(goal, agent).map_or(0, |t| t + 1) } else { 0 };
        let mut cache: FxMap<usize, Timeline> = FxMap::default();
        let mut nodes: Vec<Node> = Vec::with_capacity(256);
        // Pareto front of (collisions, arrival) per (vertex, slot).
        let mut front: FxMap<(u32, u64), Vec<(u32, u32, u32)>> = FxMap::default();
        let mut heap: BinaryHeap<Reverse<(u32, Cost, Cost, Cost, u32)>> = BinaryHeap::new();
        let mut alive: Vec<bool> = Vec::new();
        let f_of = |t: usize, v: usize| (t as Cost + self.h[v]).max(floor as Cost);

        let c0 = self.table.vertex_count(start, 0, agent) as u32;
        if self.hard && c0 > 0 {
            return Err(SearchFailure::NoPath);
        }
        let s0 = Self::slot(self.timeline(&mut cache, start), 0, cap);
        nodes.push(Node { v: start as u32, t: 0, c: c0, terminal: false, parent: NONE, hi: s0.hi });
        alive.push(true);
        front.insert((start as u32, s0.key), vec![(c0, 0, 0)]);
        heap.push(Reverse((c0, f_of(0, start), self.h[start], Cost::MAX, 0)));
        let mut expansions = 0usize;

        while let Some(Reverse((_, _, _, _, id))) = heap.pop() {
            if !alive[id as usize] {
                continue;
            }
            alive[id as usize] = false;
            let n = nodes[id as usize];
            expansions += 1;
            if expansions % 512 == 0 && self.deadline.expired() {
                return Err(SearchFailure::Timeout);
            }
            if n.terminal {
                return Ok(self.finish(&nodes, id, goal));
            }
            let (v, t) = (n.v as usize, n.t as usize);
            if v == goal {
                let future = if blocking { self.table.future_count(goal, t + 1, agent) } else { 0 };
                if future == 0 {
                    return Ok(self.finish(&nodes, id, goal));
                }
                if !self.hard {
                    let tid = nodes.len() as u32;
                    nodes.push(Node { terminal: true, c: n.c + future as u32, parent: id, ..n });
                    alive.push(true);
                    heap.push(Reverse((n.c + future as u32, t as Cost, 0, Cost::MAX - t as Cost, tid)));
                }
            }
            // Latest departure from v: the end of its slot (never past the merge time).
            let last_dep = n.hi.min(cap.max(t));
            let mut succ: Vec<(usize, usize, u32)> = Vec::new(); // (vertex, arrival, collisions added)
                                                                 // Waiting into v's next slot.
            if n.hi < cap {
                let a = n.hi + 1;
                let tl = self.timeline(&mut cache, v);
                let s = Self::slot(tl, a, cap);
                let dc = if s.free { 0 } else { self.table.vertex_count(v, a, agent) as u32 };
                if !(self.hard && dc > 0) {
                    succ.push((v, a, dc));
                }
            }
            let neighbors: Vec<usize> = self.graph.neighbors(v).map(|(u, _)| u).collect();
            for u in neighbors {
                if self.h[u] == UNREACHABLE {
                    continue;
                }
                let limit = last_dep + 1;
                let mut a = t + 1;
                while a <= limit {
                    let tl = self.timeline(&mut cache, u);
                    let s = Self::slot(tl, a, cap);
                    let vc = if s.free { 0 } else { self.table.vertex_count(u, a, agent) as u32 };
                    let end = s.hi.min(limit);
                    if !(self.hard && vc > 0) {
                        // Earliest arrival in the slot; if it swaps with someone, also the
                        // earliest one in the slot that does not.
                        let sw = self.table.swap_count(v, u, a - 1, agent) as u32;
                        if sw == 0 || !self.hard {
                            succ.push((u, a, vc + sw));
                        }
                        if sw > 0 && s.free {
                            let mut b = a + 1;
                            while b <= end && b <= a + 8 {
                                if self.table.swap_count(v, u, b - 1, agent) == 0 {
                                    succ.push((u, b, vc));
                                    break;
                                }
                                b += 1;
                            }
                        }
                    }
                    if s.hi >= INF || end >= limit {
                        break;
                    }
                    // Next slot; inside another agent's tail jump to the latest arrival.
                    a = if !s.free && a >= tl.tail { (s.hi + 1).max(limit.min(cap)) } else { s.hi + 1 };
                    if a > limit || (a == s.hi + 1 && !s.free && a >= tl.tail && a > limit) {
                        break;
                    }
                }
            }
            for (u, a, dc) in succ {
                let tl = self.timeline(&mut cache, u);
                let s = Self::slot(tl, a, cap);
                let c = n.c + dc;
                let key = (u as u32, s.key);
                let entry = front.entry(key).or_default();
                if entry.iter().any(|&(c2, t2, _)| c2 <= c && t2 as usize <= a) {
                    continue;
                }
                let cid = nodes.len() as u32;
                entry.retain(|&(c2, t2, old)| {
                    let dominated = c <= c2 && a <= t2 as usize;
                    if dominated {
                        alive[old as usize] = false;
                    }
                    !dominated
                });
                entry.push((c, a as u32, cid));
                nodes.push(Node { v: u as u32, t: a as u32, c, terminal: false, parent: id, hi: s.hi });
                alive.push(true);
                heap.push(Reverse((c, f_of(a, u), self.h[u], Cost::MAX - a as Cost, cid)));
            }
        }
        Err(SearchFailure::NoPath)
    }

    fn finish(&self, nodes: &[Node], id: u32, goal: usize) -> FoundPath {
        let mut chain = Vec::new();
        let mut cur = id;
        while cur != NONE {
            let n = nodes[cur as usize];
            if !n.terminal {
                chain.push(n);
            }
            cur = n.parent;
        }
        chain.reverse();
        let mut path = vec![chain[0].v as usize];
        for w in chain.windows(2) {
            let (a, b) = (w[0], w[1]);
            while path.len() < b.t as usize {
                path.push(a.v as usize);
            }
            path.push(b.v as usize);
        }
        trim_goal_waits(&mut path, goal);
        let cost = path_cost(self.graph, &path);
        let collisions = nodes[id as usize].c as usize;
        FoundPath { path, cost, lower_bound: cost, collisions }
    }
}
