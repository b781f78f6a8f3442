//! Team-level traffic for dense fleets in physics mode: one PIBT step (priority inheritance
//! with backtracking, Okumura et al. 2019) over the robots that stand still, on a lane lattice
//! of the team's belief (2 m spacing, so a 4 m aisle holds a lane each way), each decision
//! round.
//!
//! Robots on the move keep their node and the node they head for; the others (standing on
//! their node: deciding, waiting, or parked on their target) each take the free neighbour (or
//! their own node) nearest to their target, in priority order; one that wants a node where a
//! still robot of lower priority stands hands its priority on, so that robot moves out of the
//! way first, and tries its next choice when it cannot. No two robots are granted one node,
//! none swaps nodes with another, and a robot in the way is pushed aside rather than waited
//! for: the head-on meetings and chains that jam the per-robot rules flow.

use crate::graph::{disc_free, segment_clear, Blocks, NodeKey};
use crate::mapping::BeliefMaps;
use rustc_hash::FxHashMap;

const NONE: usize = usize::MAX;

/// Spacing (m) of the lane lattice ([`FlowGraph::lanes`]).
pub const LANE_SPACING: f64 = 2.0;

/// How far (m) a lane node may stand from its cell's centre along each axis, to fit the
/// building ([`FlowGraph::lanes`]).
pub const LANE_FIT: f64 = 0.9;

/// The step (m) of the points a lane node may be moved to.
pub const LANE_FIT_STEP: f64 = 0.3;

/// The centre of lane cell `k` (m), where its node stands unless it was moved to fit.
pub fn lane_pos(k: NodeKey) -> (f64, f64) {
    (LANE_SPACING * k.0 as f64 + 1.0, LANE_SPACING * k.1 as f64 + 1.0)
}

/// The lane lattice the flow steps run on ([`FlowGraph::lanes`]), with cached distance fields
/// to targets.
pub struct FlowGraph {
    nodes: Vec<NodeKey>,
    index: FxHashMap<NodeKey, usize>,
    pos: Vec<(f64, f64)>,
    adj: Vec<Vec<usize>>,
    fields: FxHashMap<NodeKey, Vec<f64>>,
}

impl FlowGraph {
    /// The lane lattice of the belief: one node per [`LANE_SPACING`] m cell centred at odd
    /// metre coordinates (1 m either side of the 4 m lattice lines the aisles are centred on,
    /// so an aisle 4 m wide holds two lanes), where the belief's combined map keeps `clearance`
    /// free all round: at the cell's centre, or, where the centre does not fit (an aisle off
    /// the lattice), at the fitting point of the cell nearest to it ([`LANE_FIT_STEP`] steps, up to
    /// [`LANE_FIT`] m along each axis); edges to the four neighbours the straight way to which
    /// is clear for `clearance`. Keys are lane indices: cell (i, j) is centred on
    /// (2i + 1, 2j + 1).
    pub fn lanes(maps: &BeliefMaps, clearance: f64) -> Self {
        let grid = &maps.combined;
        let x_max = maps.origin_x + grid.width as f64 * maps.cell_size;
        let y_max = maps.origin_y + grid.height as f64 * maps.cell_size;
        let lo = |v: f64| ((v - 1.0) / LANE_SPACING).ceil() as i32;
        let hi = |v: f64| ((v - 1.0) / LANE_SPACING).floor() as i32;
        let clear =
            |a: (f64, f64), b: (f64, f64)| segment_clear(maps, grid, a, b, Blocks::OccupiedFalseNegative, clearance);
        let fits = |p: (f64, f64)| {
            let c = clearance;
            disc_free(maps, grid, p, c)
                && clear((p.0 - c, p.1), (p.0 + c, p.1))
                && clear((p.0, p.1 - c), (p.0, p.1 + c))
        };
        // Offsets within a cell, nearest to its centre first (ties in a fixed order).
        let steps = (LANE_FIT / LANE_FIT_STEP).round() as i32;
        let mut offsets: Vec<(i32, i32)> =
            (-steps..=steps).flat_map(|a| (-steps..=steps).map(move |b| (a, b))).collect();
        offsets.sort_by_key(|&(a, b)| (a * a + b * b, a, b));
        let mut nodes = Vec::new();
        let mut pos = Vec::new();
        for i in lo(maps.origin_x)..=hi(x_max) {
            for j in lo(maps.origin_y)..=hi(y_max) {
                let c = lane_pos((i, j));
                let fitted = offsets
                    .iter()
                    .map(|&(a, b)| (c.0 + LANE_FIT_STEP * a as f64, c.1 + LANE_FIT_STEP * b as f64))
                    .find(|&p| fits(p));
                if let Some(p) = fitted {
                    nodes.push((i, j));
                    pos.push(p);
                }
            }
        }
        let index: FxHashMap<NodeKey, usize> = nodes.iter().enumerate().map(|(i, &k)| (k, i)).collect();
        let adj = nodes
            .iter()
            .enumerate()
            .map(|(u, &k)| {
                let mut v: Vec<usize> = [(1, 0), (-1, 0), (0, 1), (0, -1)]
                    .iter()
                    .filter_map(|d| index.get(&(k.0 + d.0, k.1 + d.1)).copied())
                    .filter(|&j| clear(pos[u], pos[j]))
                    .collect();
                v.sort_unstable();
                v
            })
            .collect();
        FlowGraph { nodes, index, pos, adj, fields: Default::default() }
    }

    /// The lane node nearest to `p` among the cells around it (None when none of them holds
    /// one).
    pub fn nearest(&self, p: (f64, f64)) -> Option<NodeKey> {
        let base = (((p.0 - 1.0) / LANE_SPACING).round() as i32, ((p.1 - 1.0) / LANE_SPACING).round() as i32);
        let mut best: Option<(f64, NodeKey)> = None;
        for di in -1..=1 {
            for dj in -1..=1 {
                let k = (base.0 + di, base.1 + dj);
                if let Some(&u) = self.index.get(&k) {
                    let q = self.pos[u];
                    let d = (q.0 - p.0).hypot(q.1 - p.1);
                    if best.is_none_or(|b| (d, k) < b) {
                        best = Some((d, k));
                    }
                }
            }
        }
        best.map(|b| b.1)
    }

    /// The lane node nearest to `p` that is not in `taken` (ties by key): within two lane
    /// spacings among those `reaches` holds for (a straight way from `p`), else anywhere.
    pub fn nearest_free(
        &self,
        p: (f64, f64),
        taken: &rustc_hash::FxHashSet<NodeKey>,
        reaches: impl Fn((f64, f64)) -> bool,
    ) -> Option<NodeKey> {
        let d = |k: NodeKey| {
            let q = self.pos[self.index[&k]];
            (q.0 - p.0).hypot(q.1 - p.1)
        };
        let base = (((p.0 - 1.0) / LANE_SPACING).round() as i32, ((p.1 - 1.0) / LANE_SPACING).round() as i32);
        let near = (-2..=2)
            .flat_map(|di| (-2..=2).map(move |dj| (base.0 + di, base.1 + dj)))
            .filter(|k| self.index.contains_key(k) && !taken.contains(k) && reaches(self.pos[self.index[k]]))
            .min_by(|&a, &b| d(a).total_cmp(&d(b)).then(a.cmp(&b)));
        near.or_else(|| {
            self.nodes
                .iter()
                .copied()
                .filter(|k| !taken.contains(k))
                .min_by(|&a, &b| d(a).total_cmp(&d(b)).then(a.cmp(&b)))
        })
    }

    /// The nodes within `r` (m) of `p`.
    pub fn nodes_within(&self, p: (f64, f64), r: f64) -> Vec<NodeKey> {
        // A node stands at most LANE_FIT from its cell's centre.
        let lo = |v: f64| ((v - r - LANE_FIT - 1.0) / LANE_SPACING).ceil() as i32;
        let hi = |v: f64| ((v + r + LANE_FIT - 1.0) / LANE_SPACING).floor() as i32;
        let mut out = Vec::new();
        for i in lo(p.0)..=hi(p.0) {
            for j in lo(p.1)..=hi(p.1) {
                if let Some(&u) = self.index.get(&(i, j)) {
                    let q = self.pos[u];
                    if (q.0 - p.0).hypot(q.1 - p.1) <= r {
                        out.push((i, j));
                    }
                }
            }
        }
        out
    }

    /// Where node `k` stands (m).
    pub fn pos(&self, k: NodeKey) -> Option<(f64, f64)> {
        self.index.get(&k).map(|&i| self.pos[i])
    }

    /// The nodes joined to `k` by an edge.
    pub fn neighbours(&self, k: NodeKey) -> Vec<NodeKey> {
        self.index.get(&k).map(|&i| self.adj[i].iter().map(|&j| self.nodes[j]).collect()).unwrap_or_default()
    }

    /// Every node, in key order.
    pub fn nodes(&self) -> &[NodeKey] {
        &self.nodes
    }

    /// Path length (m) from `node` to `target` on this graph (∞ where unreached).
    pub fn distance(&mut self, target: NodeKey, node: NodeKey) -> f64 {
        match self.index.get(&node).copied() {
            Some(i) => self.field(target)[i],
            None => f64::INFINITY,
        }
    }

    /// Path length (m) from every node to `target` on this graph (∞ where unreached).
    fn field(&mut self, target: NodeKey) -> &[f64] {
        if !self.fields.contains_key(&target) {
            let n = self.nodes.len();
            let mut dist = vec![f64::INFINITY; n];
            // Every edge is one lane spacing long: a breadth-first search gives the shortest
            // paths (in whole spacings, so the sums are exact).
            if let Some(&t) = self.index.get(&target) {
                dist[t] = 0.0;
                let mut queue = std::collections::VecDeque::from([t]);
                while let Some(u) = queue.pop_front() {
                    for &v in &self.adj[u] {
                        if dist[v] == f64::INFINITY {
                            dist[v] = dist[u] + LANE_SPACING;
                            queue.push_back(v);
                        }
                    }
                }
            }
            self.fields.insert(target, dist);
        }
        &self.fields[&target]
    }
}

/// One robot as the flow step sees it.
#[derive(Clone, Debug)]
pub struct FlowAgent {
    /// The node it stands on.
    pub node: NodeKey,
    /// The node it heads for (its own when it stands still).
    pub heading: NodeKey,
    /// Whether it stands still on its node and may be given a new one.
    pub still: bool,
    /// The node of its target.
    pub target: NodeKey,
    /// Higher goes first; ties by robot order.
    pub priority: f64,
    /// Nodes it keeps others off while it moves (around its target, on the way there from
    /// its target's node and back).
    pub holds: Vec<NodeKey>,
}

/// One PIBT step: the node every still robot heads for next (its own to stay); robots on the
/// move keep `heading`. Robots whose node is not on the graph stay where they are.
pub fn flow_step(graph: &mut FlowGraph, agents: &[FlowAgent]) -> Vec<NodeKey> {
    let n = graph.nodes.len();
    let k = agents.len();
    let at: Vec<usize> = agents.iter().map(|a| graph.index.get(&a.node).copied().unwrap_or(NONE)).collect();
    // Nodes granted for the step (by agent), and who stands on each node.
    let mut granted = vec![NONE; n];
    let mut occupant = vec![NONE; n];
    let mut next = vec![NONE; k];
    for (i, a) in agents.iter().enumerate() {
        if at[i] == NONE {
            continue;
        }
        occupant[at[i]] = i;
        if !a.still {
            // On the move: its node and the node it heads for stay taken.
            granted[at[i]] = i;
            if let Some(&h) = graph.index.get(&a.heading) {
                granted[h] = i;
                next[i] = h;
            } else {
                next[i] = at[i];
            }
        }
    }
    // Held nodes no robot on the move has taken.
    for (i, a) in agents.iter().enumerate() {
        if a.still || at[i] == NONE {
            continue;
        }
        for k in &a.holds {
            if let Some(&h) = graph.index.get(k) {
                if granted[h] == NONE {
                    granted[h] = i;
                }
            }
        }
    }
    // The still robots' distance fields, computed once per target and kept.
    for a in agents.iter().filter(|a| a.still) {
        graph.field(a.target);
    }
    let graph: &FlowGraph = graph;
    let targets: Vec<NodeKey> = agents.iter().map(|a| a.target).collect();
    let mut order: Vec<usize> = (0..k).filter(|&i| agents[i].still && at[i] != NONE).collect();
    order.sort_by(|&a, &b| agents[b].priority.total_cmp(&agents[a].priority).then(a.cmp(&b)));
    let mut st =
        Step { graph, at: &at, granted: &mut granted, occupant: &occupant, next: &mut next, targets: &targets };
    for &i in &order {
        if st.next[i] == NONE {
            st.decide(i, NONE);
        }
    }
    (0..k)
        .map(|i| match next[i] {
            NONE => agents[i].node,
            v => graph.nodes[v],
        })
        .collect()
}

struct Step<'a> {
    graph: &'a FlowGraph,
    at: &'a [usize],
    granted: &'a mut [usize],
    occupant: &'a [usize],
    next: &'a mut [usize],
    targets: &'a [NodeKey],
}

impl Step<'_> {
    /// PIBT's `decide` for agent `i`, asked by `parent` (whose node `i` must not take).
    fn decide(&mut self, i: usize, parent: usize) -> bool {
        let here = self.at[i];
        let field = &self.graph.fields[&self.targets[i]];
        let mut cands: Vec<usize> = self.graph.adj[here].clone();
        cands.push(here);
        // Nearest to the target first; the own node before a neighbour as far; then node order.
        cands.sort_by(|&a, &b| field[a].total_cmp(&field[b]).then((b == here).cmp(&(a == here))).then(a.cmp(&b)));
        for v in cands {
            if self.granted[v] != NONE {
                continue;
            }
            if parent != NONE && v == self.at[parent] {
                continue;
            }
            let o = self.occupant[v];
            // No swap with a robot already granted our node.
            if o != NONE && o != i && self.next[o] == here {
                continue;
            }
            self.granted[v] = i;
            self.next[i] = v;
            if o != NONE && o != i && self.next[o] == NONE && !self.decide(o, i) {
                // The robot there could not move out of the way: it keeps its node; try the
                // next choice.
                self.granted[v] = o;
                self.next[i] = NONE;
                continue;
            }
            return true;
        }
        // Nowhere to go: stay. (When a robot that wanted this node asked, it hands the node
        // back on our failure.)
        self.next[i] = here;
        if self.granted[here] == NONE {
            self.granted[here] = i;
        }
        false
    }
}
