//! Builds one agent's observation (orion-reference.md §6–§7) from the shared team state.
//! Reads only the belief (current and combined maps and graphs), never the ground truth.

use super::observation::{Observation, FEATURE_DIM};
use crate::graph::{
    los_clear, node_cell, node_coords, round2, ucs_path, Blocks, CombinedGraph, CurrentGraph, DijkstraResult, NodeKey,
    TieBreak, UNREACHED,
};
use crate::mapping::BeliefMaps;
use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};

/// Scale of relative coordinates (metres).
const COORD_SCALE: f64 = 96.0;
/// Utility normalisation: SENSOR_RANGE · 3.14 // FRONTIER_CELL_SIZE.
const UTILITY_SCALE: f64 = 78.0;
/// Beacon sparsification: radius and minimum candidate count.
const BEACON_RADIUS: f64 = 20.0;
const MIN_CENTERS_BEFORE_SPARSIFY: usize = 25;

/// What the observation builder reads: the team's belief and the agent's bookkeeping. `maps`
/// is a [`BeliefMaps`], so the builder cannot reach the ground truth:
///
/// ```compile_fail
/// use orion_sim::observe::ObsInput;
/// fn peek(input: &ObsInput) -> usize {
///     input.maps.privileged_truth().data.len()
/// }
/// ```
///
/// (the same function reading `input.maps.current` compiles).
pub struct ObsInput<'a> {
    pub maps: &'a BeliefMaps,
    pub combined: &'a CombinedGraph,
    pub current: &'a CurrentGraph,
    /// Node of every agent.
    pub positions: &'a [NodeKey],
    /// Approximate target node of every agent.
    pub targets: &'a [NodeKey],
    /// Target verification flags of every agent's target.
    pub finding: &'a [bool],
    /// This agent's collaboration list (own id first).
    pub collaboration: &'a [usize],
    pub agent: usize,
    pub prev_option: u8,
    /// Tie-breaking of the guidepost searches (default: the reference's Python set order).
    pub ties: TieBreak,
}

/// The observation plus the guidepost end points (kept for the critic and for diagnostics).
#[derive(Clone, Debug)]
pub struct BuiltObservation {
    pub obs: Observation,
    /// Node order of the observation.
    pub keys: Vec<NodeKey>,
    /// Navigation and cooperation guidepost paths (excluding the agent's node).
    pub navi_path: Vec<NodeKey>,
    pub explore_path: Vec<NodeKey>,
    /// Per node: FREE in the current graph.
    pub node_free: Vec<bool>,
}

struct Searches<'a> {
    current: &'a CurrentGraph,
    ties: TieBreak,
}

impl<'a> Searches<'a> {
    /// `current_astar`: known-free edges, both ends FREE.
    fn current_astar(&self, from: NodeKey, to: NodeKey) -> Option<Vec<NodeKey>> {
        if !self.current.is_free(from) || !self.current.is_free(to) {
            return None;
        }
        ucs_path(from, to, |k| self.current.neighbors(k)).map(|(p, _)| p)
    }

    /// `Dijkstra_for_guidepost`: optimistic edges over all current nodes, from `start`, until a
    /// beacon is settled: that beacon and its distance ([`CurrentGraph::guidepost`], whose run
    /// from `start` every agent's observation of the same graph shares).
    fn guidepost(&self, start: NodeKey, beacons: &HashSet<NodeKey>) -> Option<(NodeKey, f64)> {
        self.current.get(start)?;
        self.current.guidepost(start, beacons, self.ties)
    }

    /// `get_nearest_non_utility_target`.
    fn nearest_beacon_path(
        &self,
        loc: NodeKey,
        target: NodeKey,
        beacons: &HashSet<NodeKey>,
        tree: &DijkstraResult,
    ) -> Vec<NodeKey> {
        match self.guidepost(target, beacons) {
            Some((b, _)) => self.current_astar(loc, b).unwrap_or_else(|| tree.path_to(b)),
            None => Vec::new(),
        }
    }

    fn target_path(&self, loc: NodeKey, target: NodeKey, tree: &DijkstraResult) -> Vec<NodeKey> {
        self.current_astar(loc, target).unwrap_or_else(|| tree.path_to(target))
    }
}

/// Greedy beacon covering (`get_beacons`): with ≥ 25 candidates, a candidate not yet covered
/// becomes a beacon and covers every candidate within 20 m it sees on the current map.
fn beacons(maps: &BeliefMaps, candidates: &[NodeKey]) -> HashSet<NodeKey> {
    if candidates.len() < MIN_CENTERS_BEFORE_SPARSIFY {
        return candidates.iter().copied().collect();
    }
    let mut covered = vec![false; candidates.len()];
    let mut out = HashSet::default();
    for (i, &c) in candidates.iter().enumerate() {
        if covered[i] {
            continue;
        }
        out.insert(c);
        let (cx, cy) = node_coords(c);
        let cc = node_cell(maps, c);
        for (j, &o) in candidates.iter().enumerate() {
            let (ox, oy) = node_coords(o);
            if ((ox - cx).powi(2) + (oy - cy).powi(2)).sqrt() <= BEACON_RADIUS
                && los_clear(&maps.current, cc, node_cell(maps, o), Blocks::OccupiedUnknown)
            {
                covered[j] = true;
            }
        }
    }
    out
}

/// Builds the observation of `input.agent`.
pub fn build_observation(input: &ObsInput) -> BuiltObservation {
    let ObsInput { maps, combined, current, positions, targets, finding, collaboration, agent, prev_option, ties } =
        *input;
    let keys = combined.ordered();
    let n = keys.len();
    let index: HashMap<NodeKey, usize> = keys.iter().enumerate().map(|(i, &k)| (k, i)).collect();
    let loc = positions[agent];
    let (lx, ly) = node_coords(loc);
    let potential_targets: Vec<NodeKey> = collaboration.iter().map(|&j| targets[j]).collect();

    let mut node_inputs = vec![[0f32; FEATURE_DIM]; n];
    let mut navi_inputs = vec![[0f32; FEATURE_DIM]; n];
    let mut edge_adj: Vec<Vec<u32>> = Vec::with_capacity(n);
    let mut navi_adj: Vec<HashSet<u32>> = vec![HashSet::default(); n];
    let mut node_free = vec![false; n];
    let mut cur_util = vec![0usize; n];
    for (i, &k) in keys.iter().enumerate() {
        let node = combined.get(k).expect("ordered key exists");
        let (x, y) = node_coords(k);
        cur_util[i] = node.cur_utility;
        let visited = if node.visited.contains(agent) { 1.0f32 } else { 0.0 };
        let mut adj: Vec<u32> = node.edges.neighbors.iter().filter_map(|nb| index.get(nb).map(|&j| j as u32)).collect();
        adj.sort_unstable();
        edge_adj.push(adj);
        let free = current.is_free(k);
        node_free[i] = free;
        if free {
            if let Some(nbrs) = current.neighbors(k) {
                for nb in nbrs {
                    if current.is_free(*nb) {
                        if let Some(&j) = index.get(nb) {
                            navi_adj[i].insert(j as u32);
                        }
                    }
                }
            }
        }
        let (ux, uy) = if free || potential_targets.contains(&k) { (x, y) } else { (lx, ly) };
        let f = &mut node_inputs[i];
        f[0] = ((x - lx) / COORD_SCALE) as f32;
        f[1] = ((y - ly) / COORD_SCALE) as f32;
        f[2] = (node.prior_utility as f64 / UTILITY_SCALE) as f32;
        f[3] = visited;
        f[6] = node.confidence as f32;
        let g = &mut navi_inputs[i];
        g[0] = ((ux - lx) / COORD_SCALE) as f32;
        g[1] = ((uy - ly) / COORD_SCALE) as f32;
        g[2] = (node.cur_utility as f64 / UTILITY_SCALE) as f32;
        g[3] = visited;
        g[6] = node.confidence as f32;
    }
    let cur = index[&loc];

    // Occupancy (collaboration list only).
    for &j in collaboration {
        if let Some(&i) = index.get(&positions[j]) {
            let v = if i == cur { -1.0 } else { 1.0 };
            node_inputs[i][4] = v;
            navi_inputs[i][4] = v;
        }
    }
    // Target signal and the navi mask's target links.
    let util_nodes: Vec<usize> = (0..n).filter(|&i| cur_util[i] > 0).collect();
    let link = |a: usize, b: usize, adj: &mut Vec<HashSet<u32>>| {
        adj[a].insert(b as u32);
        adj[b].insert(a as u32);
    };
    for (slot, &t) in potential_targets.iter().enumerate() {
        let Some(&ti) = index.get(&t) else { continue };
        if t == targets[agent] {
            node_inputs[ti][5] = -1.0;
            navi_inputs[ti][5] = -1.0;
            link(ti, cur, &mut navi_adj);
            for &u in &util_nodes {
                link(u, ti, &mut navi_adj);
            }
        } else if !finding[collaboration[slot]] {
            node_inputs[ti][5] = 1.0;
            navi_inputs[ti][5] = 1.0;
            for &u in &util_nodes {
                link(u, ti, &mut navi_adj);
            }
        }
    }

    // Guideposts.
    let searches = Searches { current, ties };
    let tree = current.free_search_space(ties).dijkstra_until(loc, &HashSet::default(), |k| current.neighbors(k));
    let reachable: Vec<NodeKey> =
        util_nodes.iter().map(|&i| keys[i]).filter(|&k| k != loc && tree.dist_to(k) < UNREACHED).collect();
    let beacon_set = beacons(maps, &reachable);
    let own_target = targets[agent];
    let navi_path = if !util_nodes.is_empty() {
        if finding[agent] {
            searches
                .current_astar(loc, own_target)
                .unwrap_or_else(|| searches.nearest_beacon_path(loc, own_target, &beacon_set, &tree))
        } else {
            searches.nearest_beacon_path(loc, own_target, &beacon_set, &tree)
        }
    } else {
        searches.target_path(loc, own_target, &tree)
    };
    let others: Vec<usize> =
        (0..targets.len()).filter(|&j| j != agent && collaboration.contains(&j) && !finding[j]).collect();
    let explore_path = if !util_nodes.is_empty() && !others.is_empty() {
        if others.len() >= 2 {
            let pair: Vec<NodeKey> = if others.len() > 2 {
                let mut ts: Vec<(f64, NodeKey)> = others
                    .iter()
                    .map(|&j| {
                        let (tx, ty) = node_coords(targets[j]);
                        (((tx - lx).powi(2) + (ty - ly).powi(2)).sqrt(), targets[j])
                    })
                    .collect();
                ts.sort_by(|a, b| a.0.total_cmp(&b.0));
                ts.iter().take(2).map(|t| t.1).collect()
            } else {
                others.iter().map(|&j| targets[j]).collect()
            };
            let r1 = searches.guidepost(pair[0], &beacon_set);
            let r2 = searches.guidepost(pair[1], &beacon_set);
            let chosen = match (r1, r2) {
                (Some((b1, d1)), Some((b2, d2))) => {
                    if round2(d1) <= round2(d2) {
                        Some(b1)
                    } else {
                        Some(b2)
                    }
                }
                (Some((b, _)), None) | (None, Some((b, _))) => Some(b),
                (None, None) => None,
            };
            chosen.and_then(|b| searches.current_astar(loc, b)).unwrap_or_default()
        } else {
            searches.nearest_beacon_path(loc, targets[others[0]], &beacon_set, &tree)
        }
    } else {
        // No utility nodes, or no unverified teammate target: the same as the navigation
        // guidepost (the reference runs the same searches again).
        navi_path.clone()
    };
    for (col, path) in [(7usize, &navi_path), (8usize, &explore_path)] {
        for k in path.iter() {
            if *k == loc {
                continue;
            }
            if let Some(&i) = index.get(k) {
                node_inputs[i][col] = 1.0;
                navi_inputs[i][col] = 1.0;
            }
        }
    }

    let current_edge: Vec<usize> = edge_adj[cur].iter().map(|&j| j as usize).collect();
    let edge_padding_mask = current_edge.iter().map(|&j| (j == cur) as u8).collect();
    let navi_adj = navi_adj
        .into_iter()
        .map(|s| {
            let mut v: Vec<u32> = s.into_iter().collect();
            v.sort_unstable();
            v
        })
        .collect();
    BuiltObservation {
        obs: Observation {
            nodes: keys.iter().map(|&k| [node_coords(k).0, node_coords(k).1]).collect(),
            node_inputs,
            navi_node_inputs: navi_inputs,
            edge_adj,
            navi_adj,
            current_index: cur,
            current_edge,
            edge_padding_mask,
            prev_option,
        },
        keys,
        navi_path,
        explore_path,
        node_free,
    }
}
