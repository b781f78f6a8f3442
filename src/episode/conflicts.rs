use crate::graph::{key_of_coords, node_coords, CombinedGraph, NodeKey, NodeSet, NODE_RESOLUTION};
use rustc_hash::{FxHashMap, FxHashSet};

/// Nodes nearest to a taken request that are tried instead (the reference's 25).
const CANDIDATES: usize = 25;

/// A location as a hash key with `==`'s meaning: 0 and −0 are one key, NaN (equal to nothing)
/// has none.
fn key(p: Request) -> Option<[u64; 2]> {
    let norm = |v: f64| if v == 0.0 { 0u64 } else { v.to_bits() };
    (!p.0.is_nan() && !p.1.is_nan()).then(|| [norm(p.0), norm(p.1)])
}

/// Plan-level conflict rules. `reference()` reproduces the reference (vertex conflicts only;
/// finished agents do not block their node); `default()` also forbids swaps and lets finished
/// agents block their node. This is the one place where the default departs from the
/// reference for conflicts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ConflictRules {
    pub avoid_swaps: bool,
    pub parked_agents_block: bool,
}

impl Default for ConflictRules {
    fn default() -> Self {
        ConflictRules { avoid_swaps: true, parked_agents_block: true }
    }
}

impl ConflictRules {
    pub fn reference() -> Self {
        ConflictRules { avoid_swaps: false, parked_agents_block: false }
    }
}

/// A requested location: a node, or (reference rule for finished agents) a raw point.
pub type Request = (f64, f64);

/// Resolves requests in order of `dist` (stable), as the reference's `solve_path_conflict`:
/// an agent whose request is taken gets the first of the 25 nodes nearest to its request that
/// is free and in its combined neighbour set (which contains its own node). Returns the
/// resolved requests and how many agents had to be moved.
pub fn resolve(
    graph: &CombinedGraph,
    order: &[NodeKey],
    positions: &[NodeKey],
    requests: &[Request],
    dist: &[f64],
    rules: ConflictRules,
) -> (Vec<Request>, usize) {
    let n = requests.len();
    let mut seq: Vec<usize> = (0..n).collect();
    seq.sort_by(|&a, &b| dist[a].total_cmp(&dist[b]));
    let mut out = requests.to_vec();
    let mut changed = 0;
    // The solved agents' (final) requests, and the solved agents by the node they stand on:
    // "taken" is then two lookups instead of a pass over every solved agent.
    let near = Nearest::new(order);
    let mut claimed: FxHashSet<[u64; 2]> = FxHashSet::default();
    let mut standing: FxHashMap<[u64; 2], Vec<usize>> = FxHashMap::default();
    for &id in &seq {
        let here = node_coords(positions[id]);
        let bad = |p: Request, out: &[Request]| {
            key(p).is_some_and(|k| {
                claimed.contains(&k)
                    || (rules.avoid_swaps && standing.get(&k).is_some_and(|v| v.iter().any(|&s| out[s] == here)))
            })
        };
        if bad(out[id], &out) {
            changed += 1;
            let cands = near.nearest(out[id]);
            let nbrs = graph.neighbors(positions[id]).unwrap_or(&[]);
            let pick = cands.iter().map(|c| c.2).find(|k| nbrs.contains(k) && !bad(node_coords(*k), &out));
            // No candidate: the reference would spin forever; the agent waits on its node.
            out[id] = pick.map(node_coords).unwrap_or(here);
        }
        if let Some(k) = key(out[id]) {
            claimed.insert(k);
        }
        if let Some(k) = key(here) {
            standing.entry(k).or_default().push(id);
        }
    }
    (out, changed)
}

/// The nodes nearest to a point, for [`resolve`]: the graph's nodes in order (ties go to the
/// earlier) with their index and bounding box.
struct Nearest {
    set: NodeSet,
}

impl Nearest {
    fn new(order: &[NodeKey]) -> Self {
        Nearest { set: NodeSet::new(order) }
    }

    /// The [`CANDIDATES`] nodes nearest to `want` (squared distance, order index, key),
    /// nearest first, ties by order: the first ones of every node sorted so. Found among the
    /// nodes within a radius that doubles until it holds that many (every node outside is
    /// farther than every node inside), so a query costs the nodes around `want`, not the
    /// graph.
    fn nearest(&self, want: Request) -> Vec<(f64, usize, NodeKey)> {
        let d2 = |k: NodeKey| {
            let (x, y) = node_coords(k);
            (x - want.0).powi(2) + (y - want.1).powi(2)
        };
        let by = |a: &(f64, usize, NodeKey), b: &(f64, usize, NodeKey)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
        let best = |mut cands: Vec<(f64, usize, NodeKey)>| {
            if cands.len() > CANDIDATES {
                cands.select_nth_unstable_by(CANDIDATES, by);
                cands.truncate(CANDIDATES);
            }
            cands.sort_by(by);
            cands
        };
        let mut r = 2.0 * NODE_RESOLUTION;
        let Some(((lo_x, lo_y), (hi_x, hi_y))) = self.set.bounds else { return Vec::new() };
        let (lo, hi) = ((lo_x as i64, lo_y as i64), (hi_x as i64, hi_y as i64));
        while want.0.is_finite() && want.1.is_finite() {
            // Lattice keys whose point may lie within r of `want` (one key of slack a side).
            let span = |v: f64| {
                let lo = ((v - r) / NODE_RESOLUTION).floor() as i64;
                let hi = ((v + r) / NODE_RESOLUTION).ceil() as i64;
                (lo.saturating_sub(1), hi.saturating_add(1))
            };
            let ((x0, x1), (y0, y1)) = (span(want.0), span(want.1));
            if x0 <= lo.0 && y0 <= lo.1 && x1 >= hi.0 && y1 >= hi.1 {
                break;
            }
            let (x0, x1, y0, y1) = (x0.max(lo.0), x1.min(hi.0), y0.max(lo.1), y1.min(hi.1));
            let mut cands = Vec::new();
            for x in x0..=x1 {
                for y in y0..=y1 {
                    let k = (x as i32, y as i32);
                    if let Some(i) = self.set.get(k) {
                        let d = d2(k);
                        if d <= r * r {
                            cands.push((d, i as usize, k));
                        }
                    }
                }
            }
            if cands.len() >= CANDIDATES {
                return best(cands);
            }
            r *= 2.0;
        }
        best(self.set.nodes.iter().enumerate().map(|(i, &k)| (d2(k), i, k)).collect())
    }
}

/// The outcome of one decision round's conflict resolution.
pub struct Resolved {
    /// The granted locations (a node's coordinates, or the raw point a finished agent asked for).
    pub at: Vec<Request>,
    /// The node each agent commits to: the granted node, or its own for a raw point.
    pub nodes: Vec<NodeKey>,
    /// How many agents had to be moved off their request.
    pub changed: usize,
}

/// One decision round's request → resolve step, shared by both modes: every agent's request
/// (`requests[i]`, resolved in order of `dist`) against the others' on the combined graph.
pub fn resolve_to_nodes(
    graph: &CombinedGraph,
    positions: &[NodeKey],
    requests: &[Request],
    dist: &[f64],
    rules: ConflictRules,
) -> Resolved {
    let order = graph.ordered();
    let (at, changed) = resolve(graph, &order, positions, requests, dist, rules);
    let nodes = at.iter().zip(positions).map(|(r, &here)| key_of_coords(r.0, r.1).unwrap_or(here)).collect();
    Resolved { at, nodes, changed }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// Every node by (squared distance, order), the first [`CANDIDATES`]: the rule as stated.
    fn by_full_sort(order: &[NodeKey], want: Request) -> Vec<(f64, usize, NodeKey)> {
        let mut all: Vec<(f64, usize, NodeKey)> = order
            .iter()
            .enumerate()
            .map(|(i, &k)| {
                let (x, y) = node_coords(k);
                ((x - want.0).powi(2) + (y - want.1).powi(2), i, k)
            })
            .collect();
        all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        all.truncate(CANDIDATES);
        all
    }

    #[test]
    fn nearest_nodes_are_those_of_a_full_sort() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for round in 0..60 {
            // A lattice with holes, in a shuffled order; sizes around CANDIDATES too.
            let (w, h) = (rng.random_range(1..30), rng.random_range(1..30));
            let keep = rng.random_range(0.2..1.0);
            let mut order: Vec<NodeKey> = (0..w)
                .flat_map(|x| (0..h).map(move |y| (x - 5, y - 3)))
                .filter(|_| rng.random_range(0.0..1.0) < keep)
                .collect();
            for i in (1..order.len()).rev() {
                order.swap(i, rng.random_range(0..=i));
            }
            let near = Nearest::new(&order);
            for q in 0..40 {
                // On lattice points (many ties), between them, and far outside.
                let want = match q % 3 {
                    0 => node_coords((rng.random_range(-8..w + 3), rng.random_range(-8..h + 3))),
                    1 => (rng.random_range(-40.0..140.0), rng.random_range(-40.0..140.0)),
                    _ => (rng.random_range(-1e4..1e4), rng.random_range(-1e4..1e4)),
                };
                assert_eq!(near.nearest(want), by_full_sort(&order, want), "round {round} want {want:?}");
            }
        }
    }
}
