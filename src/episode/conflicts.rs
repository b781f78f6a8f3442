use crate::graph::{key_of_coords, node_coords, CombinedGraph, NodeKey};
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
            let want = out[id];
            let mut cands: Vec<(f64, usize, NodeKey)> = order
                .iter()
                .enumerate()
                .map(|(i, &k)| {
                    let (x, y) = node_coords(k);
                    ((x - want.0).powi(2) + (y - want.1).powi(2), i, k)
                })
                .collect();
            // The 25 nearest (ties by order), nearest first: the first 25 of the sorted list.
            let by = |a: &(f64, usize, NodeKey), b: &(f64, usize, NodeKey)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
            if cands.len() > CANDIDATES {
                cands.select_nth_unstable_by(CANDIDATES, by);
                cands.truncate(CANDIDATES);
            }
            cands.sort_by(by);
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
