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
    fields: FxHashMap<NodeKey, Field>,
    /// `adj` as index arrays for the distance searches (node `u`'s neighbours are
    /// `to[first[u]..first[u + 1]]`), laid out at the first search.
    csr: Option<(Vec<u32>, Vec<u32>)>,
    /// The distance searches' scratch space.
    scratch: Scratch,
    /// What the lattice was fitted to ([`FlowGraph::relaned`]).
    built: Built,
}

/// The combined map and clearance a lane lattice was fitted to.
struct Built {
    clearance: f64,
    cell_size: f64,
    origin: (f64, f64),
    width: usize,
    combined: Vec<u8>,
}

/// The distances (m) to one target over the lane lattice, known for the nodes that a search
/// from the target has settled ([`FlowGraph::reach`]): each search is an A* towards the nodes
/// asked about that are not known yet, and every node it settles keeps its distance. Every
/// edge joins two neighbouring lane cells and is one lane spacing long, so a bound from the
/// cells' Manhattan distance in spacings is a consistent lower bound, and a node's hop count is exact when A*
/// settles it: a node asked about gets the distance of a breadth-first search run to the end
/// (∞ where the target is not reached).
struct Field {
    /// Each node's distance in lane spacings (`u32::MAX`: not settled by a search yet).
    hops: Vec<u32>,
    /// A search ran out of nodes: every node the target reaches is settled, the rest are
    /// unreached.
    complete: bool,
}

impl Field {
    /// Node `i`'s distance (m): its hops times [`LANE_SPACING`], the sum a search adding one
    /// spacing per edge gives (whole numbers of spacings are exact); ∞ where unreached. Only
    /// for nodes [`FlowGraph::reach`] was asked about (or settled on the way).
    fn dist(&self, i: usize) -> f64 {
        match self.hops[i] {
            u32::MAX => {
                debug_assert!(self.complete, "distance of a node no search was asked about");
                f64::INFINITY
            }
            h => h as f64 * LANE_SPACING,
        }
    }
}

/// Scratch space of the distance searches, kept between them: per node a mark (the search's
/// number times two, plus one once settled) and tentative hops, valid where the mark is the
/// current search's, side by side; and the open nodes in buckets by their estimate (hops +
/// bound), least first.
#[derive(Default)]
struct Scratch {
    run: u32,
    slots: Vec<[u32; 2]>,
    buckets: Vec<Vec<u32>>,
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
        Self::fit(maps, clearance, None)
    }

    /// The lattice [`Self::lanes`] gives for `maps` and `clearance` now, from this one: only
    /// the lane cells and edges near cells of the combined map that changed since this one was
    /// fitted are fitted again (the others read none of them), so it equals a fresh
    /// [`Self::lanes`]. Its distance fields start empty.
    pub fn relaned(&self, maps: &BeliefMaps, clearance: f64) -> Self {
        Self::fit(maps, clearance, Some(self))
    }

    /// [`Self::lanes`], reusing what `old` fitted where nothing it read has changed.
    fn fit(maps: &BeliefMaps, clearance: f64, old: Option<&FlowGraph>) -> Self {
        let grid = &maps.combined;
        let x_max = maps.origin_x + grid.width as f64 * maps.cell_size;
        let y_max = maps.origin_y + grid.height as f64 * maps.cell_size;
        let lo = |v: f64| ((v - 1.0) / LANE_SPACING).ceil() as i32;
        let hi = |v: f64| ((v - 1.0) / LANE_SPACING).floor() as i32;
        let (i0, i1, j0, j1) = (lo(maps.origin_x), hi(x_max), lo(maps.origin_y), hi(y_max));
        let clear =
            |a: (f64, f64), b: (f64, f64)| segment_clear(maps, grid, a, b, Blocks::OccupiedFalseNegative, clearance);
        let fits = |p: (f64, f64)| {
            let c = clearance;
            disc_free(maps, grid, p, c)
                && clear((p.0 - c, p.1), (p.0 + c, p.1))
                && clear((p.0, p.1 - c), (p.0, p.1 + c))
        };
        // Lane cells whose fitting or edges may read a changed cell (None: every cell).
        let changed = old.and_then(|o| o.near_changes(maps, clearance, (i0, i1, j0, j1)));
        let reused = |k: NodeKey| match (&changed, old) {
            (Some(near), Some(o)) if !near[((k.0 - i0) as usize) * (j1 - j0 + 1) as usize + (k.1 - j0) as usize] => {
                Some(o)
            }
            _ => None,
        };
        // Offsets within a cell, nearest to its centre first (ties in a fixed order).
        let steps = (LANE_FIT / LANE_FIT_STEP).round() as i32;
        let mut offsets: Vec<(i32, i32)> =
            (-steps..=steps).flat_map(|a| (-steps..=steps).map(move |b| (a, b))).collect();
        offsets.sort_by_key(|&(a, b)| (a * a + b * b, a, b));
        let mut nodes = Vec::new();
        let mut pos = Vec::new();
        for i in i0..=i1 {
            for j in j0..=j1 {
                let fitted = match reused((i, j)) {
                    Some(o) => o.index.get(&(i, j)).map(|&u| o.pos[u]),
                    None => {
                        let c = lane_pos((i, j));
                        offsets
                            .iter()
                            .map(|&(a, b)| (c.0 + LANE_FIT_STEP * a as f64, c.1 + LANE_FIT_STEP * b as f64))
                            .find(|&p| fits(p))
                    }
                };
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
                    .map(|d| (k.0 + d.0, k.1 + d.1))
                    .filter_map(|k2| index.get(&k2).map(|&j| (k2, j)))
                    .filter(|&(k2, j)| match (reused(k), reused(k2)) {
                        // Both ends as they were, and nothing the way between reads changed.
                        (Some(o), Some(_)) => o.adj[o.index[&k]].contains(&o.index[&k2]),
                        _ => clear(pos[u], pos[j]),
                    })
                    .map(|(_, j)| j)
                    .collect();
                v.sort_unstable();
                v
            })
            .collect();
        let built = Built {
            clearance,
            cell_size: maps.cell_size,
            origin: (maps.origin_x, maps.origin_y),
            width: grid.width,
            combined: grid.data.clone(),
        };
        FlowGraph { nodes, index, pos, adj, fields: Default::default(), csr: None, scratch: Default::default(), built }
    }

    /// For every lane cell of the range `(i0, i1, j0, j1)` (row-major by `i`), whether a cell
    /// of the combined map that changed since this lattice was fitted lies within
    /// [`LANE_SPACING`] + 2·[`LANE_FIT`] + `clearance` + 2 cells of its centre along both
    /// axes: beyond that, neither the cell's fitting (points within `LANE_FIT` of the centre,
    /// each reading within `clearance` and a cell and a half of itself) nor its edges (to the
    /// neighbouring cells' nodes, each reading within as much of the way) read it. `None`
    /// when the lattice was fitted to another map or clearance.
    fn near_changes(
        &self,
        maps: &BeliefMaps,
        clearance: f64,
        (i0, i1, j0, j1): (i32, i32, i32, i32),
    ) -> Option<Vec<bool>> {
        let b = &self.built;
        let grid = &maps.combined;
        if b.clearance != clearance
            || b.cell_size != maps.cell_size
            || b.origin != (maps.origin_x, maps.origin_y)
            || b.width != grid.width
            || b.combined.len() != grid.data.len()
        {
            return None;
        }
        let (ni, nj) = ((i1 - i0 + 1).max(0) as usize, (j1 - j0 + 1).max(0) as usize);
        let mut near = vec![false; ni * nj];
        let reach = LANE_SPACING + 2.0 * LANE_FIT + clearance + 2.0 * maps.cell_size;
        for (idx, _) in b.combined.iter().zip(&grid.data).enumerate().filter(|(_, (was, now))| was != now) {
            let (c, r) = (idx % grid.width, idx / grid.width);
            let x = maps.origin_x + c as f64 * maps.cell_size;
            let y = maps.origin_y + r as f64 * maps.cell_size;
            // Lane cell centres 2i + 1 within `reach` of (x, y).
            let span = |v: f64, lo: i32, hi: i32| {
                let a = (((v - reach - 1.0) / LANE_SPACING).ceil() as i32).max(lo);
                let z = (((v + reach - 1.0) / LANE_SPACING).floor() as i32).min(hi);
                a..=z
            };
            for i in span(x, i0, i1) {
                for j in span(y, j0, j1) {
                    near[(i - i0) as usize * nj + (j - j0) as usize] = true;
                }
            }
        }
        Some(near)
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
            Some(i) => {
                self.reach(target, &[i]);
                self.fields[&target].dist(i)
            }
            None => f64::INFINITY,
        }
    }

    /// Settles every node of `at` (indices) in `target`'s field: an A* from the target
    /// (along the edges' directions) towards those not known yet, with a lower bound of the
    /// Manhattan distance in lane cells to them, stopped when all are settled or
    /// nothing more is reachable.
    fn reach(&mut self, target: NodeKey, at: &[usize]) {
        let n = self.nodes.len();
        let (adj, nodes) = (&self.adj, &self.nodes);
        let (first, to) = self.csr.get_or_insert_with(|| {
            let mut first = Vec::with_capacity(n + 1);
            first.push(0u32);
            let mut to = Vec::new();
            for (u, a) in adj.iter().enumerate() {
                for &v in a {
                    // The Manhattan bound holds only for edges between neighbouring cells.
                    debug_assert_eq!((nodes[u].0 - nodes[v].0).abs() + (nodes[u].1 - nodes[v].1).abs(), 1);
                    to.push(v as u32);
                }
                first.push(to.len() as u32);
            }
            (first, to)
        });
        let start = self.index.get(&target).copied();
        let field =
            self.fields.entry(target).or_insert_with(|| Field { hops: vec![u32::MAX; n], complete: start.is_none() });
        if field.complete {
            return;
        }
        let mut goals: Vec<usize> = at.iter().copied().filter(|&i| field.hops[i] == u32::MAX).collect();
        goals.sort_unstable();
        goals.dedup();
        if goals.is_empty() {
            return;
        }
        let Some(t) = start else { return };
        // The bound: the Manhattan distance in cells to the goal nearest to the others (the
        // centre), less its distance to the farthest one, at least 0; no more than the
        // distance to any goal, and consistent. For many goals 0 (a breadth-first order).
        let (centre, radius) = if goals.len() <= 8 {
            let spread = |c: NodeKey| {
                goals.iter().map(|&g| (c.0 - nodes[g].0).abs() + (c.1 - nodes[g].1).abs()).max().unwrap_or(0)
            };
            goals.iter().map(|&g| (nodes[g], spread(nodes[g]))).min_by_key(|&(_, r)| r).expect("goals")
        } else {
            ((0, 0), i32::MAX)
        };
        let bound = |k: NodeKey| -> u32 { ((k.0 - centre.0).abs() + (k.1 - centre.1).abs() - radius).max(0) as u32 };
        let sc = &mut self.scratch;
        if sc.slots.len() != n {
            *sc = Scratch { run: 0, slots: vec![[0; 2]; n], buckets: Vec::new() };
        }
        sc.run += 1;
        if sc.run >= 1 << 31 {
            sc.slots.iter_mut().for_each(|x| x[0] = 0);
            sc.run = 1;
        }
        let (open, settled) = (sc.run << 1, (sc.run << 1) | 1);
        let push = |sc: &mut Scratch, v: usize, h: u32| {
            let f = (h + bound(nodes[v])) as usize;
            if sc.buckets.len() <= f {
                sc.buckets.resize_with(f + 1, Vec::new);
            }
            sc.buckets[f].push(v as u32);
            sc.slots[v] = [open, h];
        };
        push(sc, t, 0);
        let mut missing = goals.len();
        // The bound is consistent, so the estimates popped never decrease: one pass over the
        // buckets.
        let mut f = 0;
        'search: while f < sc.buckets.len() {
            while let Some(u) = sc.buckets[f].pop() {
                let u = u as usize;
                let [mark, h] = sc.slots[u];
                if mark == settled {
                    continue; // queued again with a lower estimate, and settled from there
                }
                debug_assert_eq!(h as usize + bound(nodes[u]) as usize, f, "an open node's latest entry");
                sc.slots[u][0] = settled;
                debug_assert!(field.hops[u] == u32::MAX || field.hops[u] == h);
                field.hops[u] = h;
                if goals.binary_search(&u).is_ok() {
                    missing -= 1;
                    if missing == 0 {
                        break 'search;
                    }
                }
                for &v in &to[first[u] as usize..first[u + 1] as usize] {
                    let v = v as usize;
                    let [mark, hv] = sc.slots[v];
                    if mark != settled && (mark != open || hv > h + 1) {
                        debug_assert!((h + 1 + bound(nodes[v])) as usize >= f, "the bound is consistent");
                        push(sc, v, h + 1);
                    }
                }
            }
            f += 1;
        }
        if missing > 0 {
            // Out of nodes: every node the target reaches is settled.
            field.complete = true;
        }
        sc.buckets.iter_mut().for_each(Vec::clear);
    }

    /// The distances to `target` of every node (∞ where unreached): the search run to the end.
    #[cfg(test)]
    fn full_field(&mut self, target: NodeKey) -> Vec<f64> {
        let all: Vec<usize> = (0..self.nodes.len()).collect();
        self.reach(target, &all);
        (0..self.nodes.len()).map(|i| self.fields[&target].dist(i)).collect()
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
    // The still robots' distances to their targets, from their nodes and the nodes they may
    // take (all a step reads), computed as far as that needs and kept.
    for (i, a) in agents.iter().enumerate() {
        if a.still && at[i] != NONE {
            let mut reads = graph.adj[at[i]].clone();
            reads.push(at[i]);
            graph.reach(a.target, &reads);
        }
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
        cands.sort_by(|&a, &b| {
            field.dist(a).total_cmp(&field.dist(b)).then((b == here).cmp(&(a == here))).then(a.cmp(&b))
        });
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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// Searches for the nodes asked about, one after another on the same fields (each keeping
    /// what it settled), give every node the distance of a breadth-first search run to the end
    /// (random lattices with gaps, one-way edges and parts the target does not reach).
    #[test]
    fn a_field_searched_as_far_as_asked_equals_the_full_search() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let (mut asked, mut unreached) = (0, 0);
        for _ in 0..30 {
            let (w, h) = (rng.random_range(2..16), rng.random_range(2..16));
            let nodes: Vec<NodeKey> = (0..w)
                .flat_map(|i| (0..h).map(move |j| (i, j)))
                .filter(|_| rng.random_range(0.0..1.0) < 0.85)
                .collect();
            let index: FxHashMap<NodeKey, usize> = nodes.iter().enumerate().map(|(i, &k)| (k, i)).collect();
            let adj: Vec<Vec<usize>> = nodes
                .iter()
                .map(|&k| {
                    [(1, 0), (-1, 0), (0, 1), (0, -1)]
                        .iter()
                        .filter_map(|d| index.get(&(k.0 + d.0, k.1 + d.1)).copied())
                        .filter(|_| rng.random_range(0.0..1.0) < 0.8)
                        .collect()
                })
                .collect();
            let pos = nodes.iter().map(|&k| lane_pos(k)).collect();
            let built = Built { clearance: 0.0, cell_size: 0.0, origin: (0.0, 0.0), width: 0, combined: Vec::new() };
            let mut g = FlowGraph {
                nodes: nodes.clone(),
                index,
                pos,
                adj: adj.clone(),
                fields: Default::default(),
                csr: None,
                scratch: Default::default(),
                built,
            };
            for _ in 0..4 {
                let target = (rng.random_range(-1..w), rng.random_range(0..h));
                // The full search, written out.
                let mut want = vec![f64::INFINITY; nodes.len()];
                if let Some(t) = nodes.iter().position(|&k| k == target) {
                    want[t] = 0.0;
                    let mut queue = std::collections::VecDeque::from([t]);
                    while let Some(u) = queue.pop_front() {
                        for &v in &adj[u] {
                            if want[v] == f64::INFINITY {
                                want[v] = want[u] + LANE_SPACING;
                                queue.push_back(v);
                            }
                        }
                    }
                }
                for _ in 0..6 {
                    let k = nodes[rng.random_range(0..nodes.len())];
                    let i = nodes.iter().position(|&n| n == k).unwrap();
                    assert_eq!(g.distance(target, k).to_bits(), want[i].to_bits(), "{target:?} {k:?}");
                    asked += 1;
                    unreached += want[i].is_infinite() as usize;
                }
                assert_eq!(g.full_field(target), want, "{target:?}");
            }
        }
        assert!(asked == 720 && unreached > 20 && unreached < 600, "{asked} asked, {unreached} unreached");
    }

    /// A lattice fitted again after changes to the combined map, from the one fitted before,
    /// equals a fresh fit: the same nodes, at the same points (bit for bit), with the same
    /// edges (random racks, then random patches of every code, small and large, near and far
    /// from each other, and lattices fitted several times in a row).
    #[test]
    fn a_lattice_fitted_again_after_changes_equals_a_fresh_fit() {
        use crate::map::{codes, Grid};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let all = [codes::FREE, codes::OCCUPIED, codes::UNKNOWN, codes::FALSE_POSITIVE, codes::FALSE_NEGATIVE];
        let same = |a: &FlowGraph, b: &FlowGraph| {
            a.nodes == b.nodes
                && a.pos
                    .iter()
                    .zip(&b.pos)
                    .all(|(p, q)| p.0.to_bits() == q.0.to_bits() && p.1.to_bits() == q.1.to_bits())
                && a.adj == b.adj
        };
        let (mut refits, mut moved) = (0, 0);
        for round in 0..30 {
            let (w, h) = (rng.random_range(40..90), rng.random_range(30..70));
            let mut grid = Grid::filled(w, h, codes::FREE);
            for _ in 0..rng.random_range(5..30) {
                let (c, r) = (rng.random_range(0..w), rng.random_range(0..h));
                for cc in c..(c + rng.random_range(1..12)).min(w) {
                    for rr in r..(r + rng.random_range(1..4)).min(h) {
                        grid.data[rr * w + cc] = codes::OCCUPIED;
                    }
                }
            }
            let mut maps = BeliefMaps::new(grid, 0.3 * round as f64, -0.1, 0.4);
            let clearance = [0.3, 0.45][round % 2];
            let mut lanes = FlowGraph::lanes(&maps, clearance);
            for _ in 0..12 {
                for _ in 0..rng.random_range(1..6) {
                    let (c, r) = (rng.random_range(0..w), rng.random_range(0..h));
                    let size = [1, 1, 2, 3, 10][rng.random_range(0..5)];
                    let v = all[rng.random_range(0..all.len())];
                    for cc in c..(c + rng.random_range(1..=size)).min(w) {
                        for rr in r..(r + rng.random_range(1..=size)).min(h) {
                            maps.combined.data[rr * w + cc] = v;
                        }
                    }
                }
                let fresh = FlowGraph::lanes(&maps, clearance);
                let again = lanes.relaned(&maps, clearance);
                assert!(same(&again, &fresh), "round {round}: the refitted lattice differs from a fresh one");
                moved += (!same(&lanes, &fresh)) as usize;
                refits += 1;
                lanes = again;
            }
            // Another clearance is a fresh fit.
            assert!(same(&lanes.relaned(&maps, clearance + 0.1), &FlowGraph::lanes(&maps, clearance + 0.1)));
        }
        assert!(refits == 360 && moved > 200, "{refits} refits, {moved} changed the lattice");
    }
}
