//! Safe-interval path planning (Phillips & Likhachev, ICRA 2011) against hard reservations.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use super::hash::FxMap;
use super::space_time_astar::{path_cost, trim_goal_waits, FoundPath, SearchFailure};
use super::{Cost, Deadline, Graph, PathTable};

/// SIPP: the search state is (vertex, safe interval) instead of (vertex, time), so long waits
/// cost one node instead of one per step. A state keeps its earliest arrival time, which is
/// optimal for time; on unit graphs time equals cost, so SIPP is cost-optimal there. On metric
/// graphs it orders by cost but keeps earliest arrivals, which can miss a cheaper, later path
/// (use space-time A* when metric optimality matters).
///
/// Swap conflicts are checked on each move; vertex conflicts are excluded by the intervals.
pub struct Sipp<'a> {
    pub graph: &'a Graph,
    pub h: &'a [Cost],
    pub table: &'a PathTable,
    pub agent: usize,
    pub deadline: &'a Deadline,
}

const INF: usize = usize::MAX;

#[derive(Clone, Copy)]
struct Node {
    v: u32,
    iv: u32,
    t: usize,
    g: Cost,
    parent: u32,
}

impl<'a> Sipp<'a> {
    /// Safe intervals of `v` (inclusive bounds; `INF` = open-ended), cached per search.
    fn intervals<'c>(&self, cache: &'c mut FxMap<usize, Vec<(usize, usize)>>, v: usize) -> &'c [(usize, usize)] {
        cache.entry(v).or_insert_with(|| {
            let (times, tail) = self.table.occupied_times(v, self.agent);
            let mut out = Vec::new();
            let mut lo = 0usize;
            let limit = tail.unwrap_or(INF);
            for t in times {
                if t >= limit {
                    break;
                }
                if t > lo {
                    out.push((lo, t - 1));
                } else if t < lo {
                    continue;
                }
                lo = t + 1;
            }
            if limit == INF {
                out.push((lo, INF));
            } else if limit > lo {
                out.push((lo, limit - 1));
            }
            out
        })
    }

    /// Finds a path from `start` (time 0) to `goal` that never touches the table's paths.
    pub fn search(&self, start: usize, goal: usize) -> Result<FoundPath, SearchFailure> {
        use super::graph::UNREACHABLE;
        if self.h[start] == UNREACHABLE {
            return Err(SearchFailure::NoPath);
        }
        let mut cache = FxMap::default();
        let first = self.intervals(&mut cache, start).first().copied();
        let iv0 = match first {
            Some((0, _)) => 0u32,
            _ => return Err(SearchFailure::NoPath),
        };
        let goal_blocking = self.table.goal_blocking();
        // Unit graphs: the agent cannot rest at its goal before the last visit of another agent
        // there, so no path costs less than that time + 1 (a consistent tightening of f).
        let floor: Cost = match (goal_blocking && self.graph.is_unit(), self.table.last_visit(goal, self.agent)) {
            (true, Some(t)) => t as Cost + 1,
            _ => 0,
        };
        let mut nodes = vec![Node { v: start as u32, iv: iv0, t: 0, g: 0, parent: u32::MAX }];
        let mut best: FxMap<(u32, u32), usize> = FxMap::default();
        best.insert((start as u32, iv0), 0);
        let mut heap = BinaryHeap::from([Reverse((self.h[start].max(floor), 0usize, 0u32))]);
        let mut expansions = 0usize;
        while let Some(Reverse((_, t_key, id))) = heap.pop() {
            let n = nodes[id as usize];
            if n.t != t_key || best.get(&(n.v, n.iv)).copied() != Some(n.t) {
                continue;
            }
            expansions += 1;
            if expansions % 1024 == 0 && self.deadline.expired() {
                return Err(SearchFailure::Timeout);
            }
            let u = n.v as usize;
            let (_, hi_u) = self.intervals(&mut cache, u)[n.iv as usize];
            if u == goal && (!goal_blocking || hi_u == INF) {
                return Ok(self.reconstruct(&nodes, id, goal));
            }
            let neighbors: Vec<(usize, Cost)> = self.graph.neighbors(u).collect();
            for (v, step) in neighbors {
                if self.h[v] == UNREACHABLE {
                    continue;
                }
                let ivs = self.intervals(&mut cache, v).to_vec();
                for (k, &(lo, hi)) in ivs.iter().enumerate() {
                    let mut ta = (n.t + 1).max(lo);
                    let latest = hi.min(hi_u.saturating_add(1));
                    if ta > latest {
                        if lo > hi_u.saturating_add(1) {
                            break;
                        }
                        continue;
                    }
                    // Depart at ta - 1; slide later while the move would swap with someone.
                    while ta <= latest && self.table.swap_count(u, v, ta - 1, self.agent) > 0 {
                        ta += 1;
                    }
                    if ta > latest {
                        continue;
                    }
                    let g = n.g + self.graph.wait_cost() * (ta - 1 - n.t) as Cost + step;
                    let key = (v as u32, k as u32);
                    if best.get(&key).is_some_and(|&t| t <= ta) {
                        continue;
                    }
                    best.insert(key, ta);
                    let cid = nodes.len() as u32;
                    nodes.push(Node { v: v as u32, iv: k as u32, t: ta, g, parent: id });
                    heap.push(Reverse(((g + self.h[v]).max(floor), ta, cid)));
                }
            }
        }
        Err(SearchFailure::NoPath)
    }

    fn reconstruct(&self, nodes: &[Node], id: u32, goal: usize) -> FoundPath {
        let mut chain = Vec::new();
        let mut cur = id;
        while cur != u32::MAX {
            chain.push(nodes[cur as usize]);
            cur = nodes[cur as usize].parent;
        }
        chain.reverse();
        let mut path = vec![chain[0].v as usize];
        for w in chain.windows(2) {
            let (a, b) = (w[0], w[1]);
            while path.len() < b.t {
                path.push(a.v as usize);
            }
            path.push(b.v as usize);
        }
        trim_goal_waits(&mut path, goal);
        let cost = path_cost(self.graph, &path);
        FoundPath { path, cost, lower_bound: cost, collisions: 0 }
    }
}
