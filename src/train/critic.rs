//! The critic's state (orion-reference.md §11.4): **privileged**, built on the ground-truth
//! graph. Only the option-critic stage reads it; no planner or observation does.
//!
//! Nodes are the ground-truth graph's, in node order (the reference lists the free belief
//! nodes first; a permutation-equivariant network does not care, and no padding is used).
//! Features, in the reference's column order (target before occupancy, the reference's swap):
//! (dx, dy)/96; combined-graph utility/78 (−1 off the belief graph); visited by this agent;
//! target (−1 own, +1 every teammate's, verified or not); occupancy (−1 own node, +1 every
//! teammate's); valid (a node of the initial prior graph); on the ground-truth path to the
//! navigation guidepost's end; on the one to the cooperation guidepost's end. Edges: the
//! ground-truth 5×5 neighbour sets, plus own target ↔ current node and ↔ utility nodes, and
//! every unverified teammate target ↔ utility nodes.
//!
//! Q slot k scores the actor's slot k: `slots[k]` is the critic index of the node the actor
//! lists at `current_edge[k]` (the reference relies on both lists sorting alike; mapping them
//! makes it exact). Unused slots repeat the current node; their probability is 0.

use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};

use super::net::SLOTS;
use crate::episode::GraphEpisode;
use crate::graph::{key_of_coords, node_coords, CombinedGraph, NodeKey};
use crate::nn::QNetInput;
use crate::observe::{BuiltObservation, FEATURE_DIM};

/// One agent's critic state at one step, with every agent's move of that step.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CriticState {
    pub node_inputs: Vec<[f32; FEATURE_DIM]>,
    /// Ascending neighbour indices of every node (the node itself included).
    pub adj: Vec<Vec<u32>>,
    pub current_index: usize,
    /// Critic index per actor slot (always `SLOTS` long).
    pub slots: Vec<usize>,
    /// Every agent's node at this step and after its move.
    pub agent_indices: Vec<usize>,
    pub next_indices: Vec<usize>,
}

impl CriticState {
    /// The inference critic's input with `option` as the held option.
    pub fn qnet_input(&self, option: u8) -> QNetInput {
        QNetInput {
            node_inputs: self.node_inputs.clone(),
            adj: self.adj.clone(),
            current_index: self.current_index,
            current_edge: self.slots.clone(),
            prev_option: option,
            agent_indices: self.agent_indices.clone(),
            next_indices: self.next_indices.clone(),
        }
    }
}

/// The per-episode constant part: ground-truth node order, index and edges, and the initial
/// prior graph's nodes.
pub struct CriticGraph {
    order: Vec<NodeKey>,
    index: HashMap<NodeKey, usize>,
    adj: Vec<Vec<u32>>,
    prior_nodes: HashSet<NodeKey>,
}

fn link(adj: &mut [Vec<u32>], a: usize, b: usize) {
    for (x, y) in [(a, b), (b, a)] {
        if let Err(p) = adj[x].binary_search(&(y as u32)) {
            adj[x].insert(p, y as u32);
        }
    }
}

impl CriticGraph {
    pub fn new(ep: &GraphEpisode) -> CriticGraph {
        let gt = ep.privileged_gt();
        let order = gt.ordered();
        let index: HashMap<NodeKey, usize> = order.iter().enumerate().map(|(i, &k)| (k, i)).collect();
        let adj = order
            .iter()
            .enumerate()
            .map(|(i, &k)| {
                let mut l: Vec<u32> = gt
                    .neighbors(k)
                    .unwrap_or(&[])
                    .iter()
                    .filter_map(|o| index.get(o).map(|&j| j as u32))
                    .chain(std::iter::once(i as u32))
                    .collect();
                l.sort_unstable();
                l.dedup();
                l
            })
            .collect();
        let prior_nodes = CombinedGraph::from_prior(&ep.belief.maps).ordered().into_iter().collect();
        CriticGraph { order, index, adj, prior_nodes }
    }

    pub fn len(&self) -> usize {
        self.order.len()
    }

    pub fn is_empty(&self) -> bool {
        self.order.is_empty()
    }

    /// Critic index of a node (its ground-truth node).
    pub fn index_of(&self, k: NodeKey) -> Option<usize> {
        self.index.get(&k).copied()
    }

    /// Agent `a`'s critic state from the current episode state and its observation (for the
    /// slots and guideposts). The agent tokens are left empty (see [`CriticGraph::tokens`]).
    pub fn state(&self, ep: &GraphEpisode, a: usize, built: &BuiltObservation) -> CriticState {
        let gt = ep.privileged_gt();
        let n = self.order.len();
        let here = ep.positions[a];
        let cur = self.index_of(here).unwrap_or(0);
        let (px, py) = node_coords(here);
        let combined = &ep.belief.combined;
        let mut on_navi = vec![false; n];
        let mut on_coop = vec![false; n];
        for (path, mark) in [(&built.navi_path, &mut on_navi), (&built.explore_path, &mut on_coop)] {
            if let Some(&end) = path.last() {
                for k in gt.path(here, end) {
                    if let Some(i) = self.index_of(k) {
                        mark[i] = true;
                    }
                }
            }
        }
        let mut feats = Vec::with_capacity(n);
        for (i, &k) in self.order.iter().enumerate() {
            let (x, y) = node_coords(k);
            let cn = combined.get(k);
            let target = if ep.belief.targets[a] == k {
                -1.0
            } else if ep.belief.targets.iter().enumerate().any(|(j, &t)| j != a && t == k) {
                1.0
            } else {
                0.0
            };
            let occupancy = if i == cur {
                -1.0
            } else if ep.positions.iter().enumerate().any(|(j, &p)| j != a && p == k) {
                1.0
            } else {
                0.0
            };
            feats.push([
                ((x - px) / 96.0) as f32,
                ((y - py) / 96.0) as f32,
                cn.map(|c| c.cur_utility as f32 / 78.0).unwrap_or(-1.0),
                cn.map(|c| f32::from(u8::from(c.visited.contains(a)))).unwrap_or(0.0),
                target,
                occupancy,
                f32::from(u8::from(self.prior_nodes.contains(&k))),
                f32::from(u8::from(on_navi[i])),
                f32::from(u8::from(on_coop[i])),
            ]);
        }
        let mut adj = self.adj.clone();
        let utility: Vec<usize> = combined
            .ordered()
            .into_iter()
            .filter(|&k| combined.get(k).is_some_and(|c| c.cur_utility > 0))
            .filter_map(|k| self.index_of(k))
            .collect();
        for (j, &t) in ep.belief.targets.iter().enumerate() {
            let Some(ti) = self.index_of(t) else { continue };
            if j == a {
                link(&mut adj, ti, cur);
            } else if ep.belief.finding[j] {
                continue;
            }
            for &u in &utility {
                link(&mut adj, ti, u);
            }
        }
        let obs = &built.obs;
        let mut slots: Vec<usize> = obs
            .current_edge
            .iter()
            .map(|&j| {
                let p = obs.nodes[j];
                key_of_coords(p[0], p[1]).and_then(|k| self.index_of(k)).unwrap_or(cur)
            })
            .collect();
        slots.resize(SLOTS, cur);
        CriticState {
            node_inputs: feats,
            adj,
            current_index: cur,
            slots,
            agent_indices: Vec::new(),
            next_indices: Vec::new(),
        }
    }

    /// Critic indices of every agent's node.
    pub fn tokens(&self, positions: &[NodeKey]) -> Vec<usize> {
        positions.iter().map(|&k| self.index_of(k).unwrap_or(0)).collect()
    }
}
