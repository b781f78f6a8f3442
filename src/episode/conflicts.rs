use crate::graph::{node_coords, CombinedGraph, NodeKey};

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
    for (j, &id) in seq.iter().enumerate() {
        let solved: Vec<usize> = seq[..j].to_vec();
        let here = node_coords(positions[id]);
        let bad = |p: Request| {
            solved.iter().any(|&s| {
                out[s] == p || (rules.avoid_swaps && p == node_coords(positions[s]) && out[s] == here && s != id)
            })
        };
        if !bad(out[id]) {
            continue;
        }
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
        cands.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let nbrs = graph.neighbors(positions[id]).unwrap_or(&[]);
        let pick = cands.iter().take(25).map(|c| c.2).find(|k| nbrs.contains(k) && !bad(node_coords(*k)));
        // No candidate: the reference would spin forever; the agent waits on its node.
        out[id] = pick.map(node_coords).unwrap_or(here);
    }
    (out, changed)
}
