use super::edges::{edge_pass, EdgePass, EdgeSet};
use super::frontiers::FrontierSet;
use super::lattice::{
    edge_clear, lattice_keys, los_clear, node_cell, node_coords, Blocks, NodeKey, Window, NODE_RESOLUTION,
};
use super::quadtree::QuadOrder;
use crate::map::{codes, Grid};
use crate::mapping::{BeliefMaps, SENSOR_RANGE_M};
use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};

/// Utility range (metres, strict <).
pub const UTILITY_RANGE: f64 = 0.8 * SENSOR_RANGE_M;
/// Utilities at or below this count are zeroed.
pub const MIN_UTILITY: usize = 2;

/// A node of the combined graph (the reference's `LocalNode`).
#[derive(Clone, Debug)]
pub struct CombinedNode {
    pub key: NodeKey,
    /// Neighbour set (contains the node itself) with the reference's 5×5 flags.
    pub edges: EdgeSet,
    /// Created from observations (CERTAIN) rather than from the prior.
    pub certain: bool,
    /// 1 for nodes (re)created from observations and for target nodes.
    pub confidence: u8,
    pub prior_utility: usize,
    pub cur_utility: usize,
    prior_frontiers: FrontierSet,
    cur_frontiers: FrontierSet,
    /// The agents that visited the node.
    pub visited: Visited,
}

/// A set of agent indices of any size: agents below 64 in a bit mask, the rest in a sorted
/// list (empty, so no allocation, for teams of up to 64).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Visited {
    low: u64,
    high: Vec<u32>,
}

impl Visited {
    pub fn insert(&mut self, agent: usize) {
        if agent < 64 {
            self.low |= 1 << agent;
        } else if let Err(i) = self.high.binary_search(&(agent as u32)) {
            self.high.insert(i, agent as u32);
        }
    }

    pub fn contains(&self, agent: usize) -> bool {
        if agent < 64 {
            (self.low >> agent) & 1 == 1
        } else {
            self.high.binary_search(&(agent as u32)).is_ok()
        }
    }
}

impl CombinedNode {
    fn new(key: NodeKey, certain: bool) -> Self {
        CombinedNode {
            key,
            edges: EdgeSet::new(key),
            certain,
            confidence: certain as u8,
            prior_utility: 0,
            cur_utility: 0,
            prior_frontiers: FrontierSet::default(),
            cur_frontiers: FrontierSet::default(),
            visited: Visited::default(),
        }
    }
}

/// The combined ("prior dict") graph: nodes on FREE/FP cells of the combined map.
#[derive(Clone, Debug, Default)]
pub struct CombinedGraph {
    nodes: HashMap<NodeKey, CombinedNode>,
    order: QuadOrder,
    /// Half-width (m) a body needs along an edge; 0 is the reference's single line (graph mode).
    clearance: f64,
    /// Where a node stands when it is not on its lattice point (physics mode: fitted nodes).
    pos: HashMap<NodeKey, (f64, f64)>,
    /// Nodes pinned to a given point (targets).
    pinned: HashSet<NodeKey>,
}

/// How far a fitted node may move from its lattice point on each axis (m): inside its own
/// 4 m cell, so keys stay unique and the spacing stays about 4 m.
pub const FIT_REACH: f64 = 0.5 * NODE_RESOLUTION - 0.25;
/// Extra clearance levels (m, above the body's) a fitted node prefers, best first.
const FIT_LEVELS: [f64; 3] = [1.0, 0.5, 0.25];

/// A frontier cell with its cell and world coordinates, worked out once per window update
/// instead of once per (node, frontier) pair.
#[derive(Clone, Copy)]
struct Frontier {
    index: u32,
    cell: (i64, i64),
    at: (f64, f64),
}

/// The frontiers of `set`, in the set's iteration order (so that they are tested, and
/// inserted into the nodes' sets, in the same order as when iterating the set itself).
fn frontier_list(maps: &BeliefMaps, set: &FrontierSet) -> Vec<Frontier> {
    let w = maps.width();
    set.iter()
        .map(|&f| {
            let cell = ((f as usize % w) as i64, (f as usize / w) as i64);
            Frontier { index: f, cell, at: maps.coords_of(cell.0, cell.1) }
        })
        .collect()
}

/// Counts the frontiers of `candidates` within range of `node` that are visible both ways.
fn observable<'a>(
    maps: &BeliefMaps,
    grid: &Grid,
    at: (f64, f64),
    candidates: impl Iterator<Item = &'a Frontier>,
    blocks: Blocks,
    out: &mut FrontierSet,
) {
    let (nx, ny) = at;
    let ncell = maps.cell_of(at.0, at.1);
    for f in candidates {
        let (fx, fy) = f.at;
        let (dx, dy) = (fx - nx, fy - ny);
        if (dx * dx + dy * dy).sqrt() >= UTILITY_RANGE {
            continue;
        }
        if los_clear(grid, ncell, f.cell, blocks) && los_clear(grid, f.cell, ncell, blocks) {
            out.insert(f.index);
        }
    }
}

impl CombinedGraph {
    pub fn len(&self) -> usize {
        self.nodes.len()
    }
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }
    pub fn get(&self, k: NodeKey) -> Option<&CombinedNode> {
        self.nodes.get(&k)
    }
    pub fn contains(&self, k: NodeKey) -> bool {
        self.nodes.contains_key(&k)
    }
    /// Half-width (m) its nodes and edges leave free (0 in graph mode).
    pub fn clearance(&self) -> f64 {
        self.clearance
    }
    /// Where node `k` stands (m): its lattice point, or where it was fitted (physics mode).
    #[inline]
    pub fn pos(&self, k: NodeKey) -> (f64, f64) {
        match self.pos.get(&k) {
            Some(&p) => p,
            None => node_coords(k),
        }
    }
    /// How many nodes stand off their lattice point.
    pub fn fitted_count(&self) -> usize {
        self.pos.len()
    }
    /// Stands the node of the lattice cell holding `p` exactly at `p` (physics mode: a
    /// robot's target), when a body fits there on the combined map, no other point has been
    /// pinned to that cell, and the node keeps at least one edge there; its edges are checked
    /// anew. Otherwise the graph is left as it was. Returns the node's key.
    pub fn pin(&mut self, maps: &BeliefMaps, p: (f64, f64)) -> Option<NodeKey> {
        if self.clearance <= 0.0 || !(p.0.is_finite() && p.1.is_finite()) {
            return None;
        }
        let k = ((p.0 / NODE_RESOLUTION).round() as i32, (p.1 / NODE_RESOLUTION).round() as i32);
        if self.pinned.contains(&k) || !self.point_free(maps, &maps.combined, p, self.clearance) {
            return None;
        }
        if !on_lattice_of(maps, &Window::full(maps), k, self.clearance) {
            return None;
        }
        let existed = self.contains(k);
        let before = self.pos.get(&k).copied();
        if !existed {
            self.insert(CombinedNode::new(k, false));
        }
        self.pos.insert(k, p);
        self.relink(maps, k);
        if self.nodes[&k].edges.neighbors.iter().any(|&b| b != k) {
            self.pinned.insert(k);
            return Some(k);
        }
        if existed {
            match before {
                Some(b) => self.pos.insert(k, b),
                None => self.pos.remove(&k),
            };
            self.relink(maps, k);
        } else {
            self.remove(k);
        }
        None
    }

    /// Undirected edges (each pair once).
    pub fn edge_count(&self) -> usize {
        self.nodes.iter().map(|(k, n)| n.edges.neighbors.iter().filter(|&&b| b > *k).count()).sum()
    }
    pub fn neighbors(&self, k: NodeKey) -> Option<&[NodeKey]> {
        self.nodes.get(&k).map(|n| n.edges.neighbors.as_slice())
    }
    /// Keys in the reference's node order.
    pub fn ordered(&self) -> Vec<NodeKey> {
        self.order.ordered()
    }

    fn insert(&mut self, node: CombinedNode) {
        self.order.insert(node.key);
        self.nodes.insert(node.key, node);
    }

    /// Inserts a node standing at `at` (its lattice point or a fitted position).
    fn insert_at(&mut self, node: CombinedNode, at: (f64, f64)) {
        if at != node_coords(node.key) {
            self.pos.insert(node.key, at);
        } else {
            self.pos.remove(&node.key);
        }
        self.insert(node);
    }

    /// Removes a node and unlinks it from its neighbours' sets.
    pub fn remove(&mut self, k: NodeKey) {
        if let Some(node) = self.nodes.remove(&k) {
            for nb in node.edges.neighbors {
                if nb != k {
                    if let Some(n) = self.nodes.get_mut(&nb) {
                        n.edges.unlink(k);
                    }
                }
            }
            self.order.remove(k);
            self.pos.remove(&k);
            self.pinned.remove(&k);
        }
    }

    /// Initial graph from the prior: a node on every FREE lattice point, add-only edges with
    /// `check_node_collision` on the prior (§4.3, reset).
    pub fn from_prior(maps: &BeliefMaps) -> Self {
        Self::from_grid(maps, &maps.prior)
    }

    /// The prior graph for bodies of half-width `clearance` (m): every edge check also walks
    /// the two lines offset by ±clearance (physics mode; see `edge_clear`).
    pub fn from_prior_with_clearance(maps: &BeliefMaps, clearance: f64) -> Self {
        let mut g = CombinedGraph { clearance, ..Default::default() };
        g.build(maps, &maps.prior);
        g
    }

    /// A graph with a node on every FREE/FP lattice point of `grid` and add-only edges checked
    /// with `check_node_collision` on it (also used for the ground-truth graph).
    pub fn from_grid(maps: &BeliefMaps, grid: &Grid) -> Self {
        let mut g = CombinedGraph::default();
        g.build(maps, grid);
        g
    }

    /// The lattice keys a node may take in window `w`: the reference's [`lattice_keys`] in graph
    /// mode; in physics mode also the keys just past the window's edge whose node cell still
    /// lies inside it (their lattice point may be out of reach of the clearance, but a fitted
    /// point inside their cell is not), in the same x-major, y-ascending order.
    fn candidate_keys(&self, maps: &BeliefMaps, w: &Window) -> Vec<NodeKey> {
        if self.clearance <= 0.0 {
            return lattice_keys(maps, w);
        }
        let cs = maps.cell_size;
        let (x0, y0) = (w.origin_x, w.origin_y);
        let (x1, y1) = (x0 + (w.width() as f64 - 1.0) * cs, y0 + (w.height() as f64 - 1.0) * cs);
        let (kx0, kx1) = ((x0 / NODE_RESOLUTION).floor() as i32 - 1, (x1 / NODE_RESOLUTION).ceil() as i32 + 1);
        let (ky0, ky1) = ((y0 / NODE_RESOLUTION).floor() as i32 - 1, (y1 / NODE_RESOLUTION).ceil() as i32 + 1);
        let mut out = Vec::new();
        for kx in kx0..=kx1 {
            for ky in ky0..=ky1 {
                if w.contains(node_cell(maps, (kx, ky))) {
                    out.push((kx, ky));
                }
            }
        }
        out
    }

    /// Whether a node can stand at `p` on `grid`: its cell is inside the map and FREE or FP
    /// and, with a clearance, every cell whose centre lies within `radius` of `p` is inside the
    /// map and neither OCCUPIED nor FN (a body standing there touches nothing).
    fn point_free(&self, maps: &BeliefMaps, grid: &Grid, p: (f64, f64), radius: f64) -> bool {
        disc_free(maps, grid, p, radius)
    }

    /// Where node `k` can stand on `grid`, or `None`. Its lattice point when that is free
    /// (graph mode: the only choice). In physics mode (a clearance), when the lattice point is
    /// blocked the node moves within its cell (up to [`FIT_REACH`] per axis, on the map's
    /// cell centres) to the point of greatest clearance, counted in levels of
    /// [`FIT_LEVELS`] above the body's; ties go to the point nearest the lattice point, then
    /// to the lower (x, y). So aisles that miss the lattice still get nodes on their centre
    /// lines, and layouts drawn around the lattice keep exactly their nodes.
    fn place(&self, maps: &BeliefMaps, grid: &Grid, k: NodeKey) -> Option<(f64, f64)> {
        let home = node_coords(k);
        if self.clearance <= 0.0 {
            return self.point_free(maps, grid, home, 0.0).then_some(home);
        }
        let cs = maps.cell_size;
        // Half a cell more than the body's clearance: an edge's offset lines are walked on
        // cells, so a node whose clearance is met only to the hair would have no edges.
        let need = self.clearance + 0.5 * cs;
        if self.point_free(maps, grid, home, need) {
            return Some(home);
        }
        let mut cands: Vec<(f64, (f64, f64))> = fit_candidates(maps, home)
            .filter(|&p| self.point_free(maps, grid, p, need))
            .map(|(x, y)| ((x - home.0).hypot(y - home.1), (x, y)))
            .collect();
        if cands.is_empty() {
            return None;
        }
        cands.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1 .0.total_cmp(&b.1 .0)).then(a.1 .1.total_cmp(&b.1 .1)));
        for extra in FIT_LEVELS {
            if let Some(&(_, p)) = cands.iter().find(|(_, p)| self.point_free(maps, grid, *p, need + extra)) {
                return Some(p);
            }
        }
        Some(cands[0].1)
    }

    /// `place(maps, grid, k).is_some()`, without choosing the point: true at the first free
    /// candidate.
    fn placeable(&self, maps: &BeliefMaps, grid: &Grid, k: NodeKey) -> bool {
        let home = node_coords(k);
        if self.clearance <= 0.0 {
            return self.point_free(maps, grid, home, 0.0);
        }
        let cs = maps.cell_size;
        let need = self.clearance + 0.5 * cs;
        if self.point_free(maps, grid, home, need) {
            return true;
        }
        fit_candidates(maps, home).any(|p| self.point_free(maps, grid, p, need))
    }

    /// Whether the straight edge between nodes `a` and `b` (where they stand) is clear on
    /// `grid` for this graph's clearance.
    fn edge_clear_at(
        pos: &HashMap<NodeKey, (f64, f64)>,
        maps: &BeliefMaps,
        grid: &Grid,
        a: NodeKey,
        b: NodeKey,
        blocks: Blocks,
        clearance: f64,
    ) -> bool {
        if pos.is_empty() {
            return edge_clear(maps, grid, a, b, blocks, clearance);
        }
        let at = |k: NodeKey| pos.get(&k).copied().unwrap_or_else(|| node_coords(k));
        super::lattice::segment_clear(maps, grid, at(a), at(b), blocks, clearance)
    }

    fn build(&mut self, maps: &BeliefMaps, grid: &Grid) {
        let w = Window::full(maps);
        let placed: Vec<(NodeKey, (f64, f64))> = self
            .candidate_keys(maps, &w)
            .into_iter()
            .filter_map(|k| self.place(maps, grid, k).map(|p| (k, p)))
            .collect();
        let keys: Vec<NodeKey> = placed.iter().map(|p| p.0).collect();
        let g = self;
        for &(k, p) in &placed {
            g.insert_at(CombinedNode::new(k, false), p);
        }
        for &k in &keys {
            g.link_add_only(maps, grid, k, Blocks::OccupiedFalseNegative);
        }
    }

    /// Add-only edge pass of `k` with `check_node_collision` on `grid` (reset).
    fn link_add_only(&mut self, maps: &BeliefMaps, grid: &Grid, k: NodeKey, blocks: Blocks) {
        let c = self.clearance;
        let pos = &self.pos;
        let clear = |a: NodeKey, b: NodeKey| Self::edge_clear_at(pos, maps, grid, a, b, blocks, c);
        edge_pass(&mut self.nodes, |n| &mut n.edges, k, EdgePass::AddOnly, |_| true, clear);
    }

    /// Add/remove edge pass of `k` on the global combined map (§4.3 step 4).
    fn relink(&mut self, maps: &BeliefMaps, k: NodeKey) {
        let c = self.clearance;
        let pos = &self.pos;
        let clear = |a: NodeKey, b: NodeKey| {
            Self::edge_clear_at(pos, maps, &maps.combined, a, b, Blocks::OccupiedFalseNegative, c)
        };
        edge_pass(&mut self.nodes, |n| &mut n.edges, k, EdgePass::AddRemove, |_| true, clear);
    }

    /// Marks the approximate-target nodes as verified.
    pub fn set_targets_confident(&mut self, targets: &[NodeKey]) {
        for t in targets {
            if let Some(n) = self.nodes.get_mut(t) {
                n.confidence = 1;
            }
        }
    }

    /// One agent's update (`update_posteriori_graph`, §4.3): create missing nodes in the
    /// window as CERTAIN with utilities, refresh utilities of CERTAIN nodes within 40 m, and
    /// re-check edges of window nodes within 24 m on the global combined map.
    pub fn update_window(
        &mut self,
        maps: &BeliefMaps,
        loc: (f64, f64),
        window: &Window,
        frontiers: &(FrontierSet, FrontierSet),
        global: &(FrontierSet, FrontierSet),
    ) {
        // An existing node keeps where it stands: for it only whether it could stand in its
        // cell at all matters (`placeable`, which stops at the first free point); new nodes
        // get their fitted point.
        let placed: Vec<(NodeKey, (f64, f64))> = self
            .candidate_keys(maps, window)
            .into_iter()
            .filter_map(|k| {
                if self.nodes.contains_key(&k) {
                    self.placeable(maps, &maps.combined, k).then(|| (k, node_coords(k)))
                } else {
                    self.place(maps, &maps.combined, k).map(|p| (k, p))
                }
            })
            .collect();
        let keys: Vec<NodeKey> = placed.iter().map(|p| p.0).collect();
        let dist = |k: NodeKey| {
            let (x, y) = node_coords(k);
            ((x - loc.0).powi(2) + (y - loc.1).powi(2)).sqrt()
        };
        let prior_list = frontier_list(maps, &frontiers.0);
        let cur_list = frontier_list(maps, &frontiers.1);
        for &(k, at) in &placed {
            match self.nodes.get_mut(&k) {
                None => {
                    let mut node = CombinedNode::new(k, true);
                    observable(
                        maps,
                        &maps.combined,
                        at,
                        prior_list.iter(),
                        Blocks::Uncertain,
                        &mut node.prior_frontiers,
                    );
                    observable(
                        maps,
                        &maps.current,
                        at,
                        cur_list.iter(),
                        Blocks::OccupiedUnknown,
                        &mut node.cur_frontiers,
                    );
                    node.prior_utility = settle(&mut node.prior_frontiers);
                    node.cur_utility = settle(&mut node.cur_frontiers);
                    self.insert_at(node, at);
                }
                Some(node) => {
                    if !node.certain || dist(k) > 2.0 * SENSOR_RANGE_M {
                        continue;
                    }
                    let at = self.pos.get(&k).copied().unwrap_or_else(|| node_coords(k));
                    node.prior_frontiers.retain(|f| global.0.contains(f));
                    let new: Vec<&Frontier> =
                        prior_list.iter().filter(|f| !node.prior_frontiers.contains(&f.index)).collect();
                    observable(maps, &maps.combined, at, new.into_iter(), Blocks::Uncertain, &mut node.prior_frontiers);
                    node.prior_utility = settle(&mut node.prior_frontiers);
                    node.cur_frontiers.retain(|f| global.1.contains(f));
                    let new: Vec<&Frontier> =
                        cur_list.iter().filter(|f| !node.cur_frontiers.contains(&f.index)).collect();
                    observable(
                        maps,
                        &maps.current,
                        at,
                        new.into_iter(),
                        Blocks::OccupiedUnknown,
                        &mut node.cur_frontiers,
                    );
                    node.cur_utility = settle(&mut node.cur_frontiers);
                }
            }
        }
        for &k in &keys {
            if dist(k) < SENSOR_RANGE_M + NODE_RESOLUTION {
                self.relink(maps, k);
            }
        }
    }

    /// Incremental structural refresh (physics mode, planners that read only nodes and edges):
    /// re-examines the lattice points whose node or any of whose 24 edges (with this graph's
    /// clearance) can touch one of the `changed` cells (cells whose `maps.combined` value
    /// changed), on `maps.combined`. Where a changed cell lies within what a point's placement
    /// reads, a point whose node no longer has room is fitted anew or loses its node, and a
    /// free point without a node gets one (CERTAIN, no utilities); every remaining examined
    /// node has its edges re-checked both ways. Frontier
    /// utilities are not maintained; observations need [`Self::update_window`] instead.
    pub fn refresh_around(&mut self, maps: &BeliefMaps, changed: &[u32]) {
        if changed.is_empty() {
            return;
        }
        let full = Window::full(maps);
        let cs = maps.cell_size;
        // A fitted node stands up to FIT_REACH off its lattice point on each axis, and so may
        // each end of its edges.
        let fit = if self.clearance > 0.0 { 2.0 * FIT_REACH * std::f64::consts::SQRT_2 } else { 0.0 };
        let reach = 2.0 * NODE_RESOLUTION * std::f64::consts::SQRT_2 + self.clearance + 2.0 * cs + fit;
        // Where a node can stand depends only on the cells its placement reads: within
        // `need + FIT_LEVELS[0]` of a candidate point up to FIT_REACH off the lattice point on
        // each axis (two cells of slack for the rounding of cell centres). Farther changes can
        // move none: such a point keeps its node (which stands where its clearance is met) or
        // stays without one, so only its edges are re-checked.
        let place_reach = if self.clearance > 0.0 {
            FIT_REACH * std::f64::consts::SQRT_2 + self.clearance + 0.5 * cs + FIT_LEVELS[0]
        } else {
            0.0
        } + 2.0 * cs;
        let w = maps.width();
        let at_cell = |f: u32| maps.coords_of((f as usize % w) as i64, (f as usize / w) as i64);
        // The lattice points around the change, in a dense table over their bounding box,
        // x-major (so a scan lists them sorted). Marks: SEEN (on-lattice test done), OFF (not
        // on the lattice), EDGE (within `reach` of a changed cell: edges re-checked), PLACE
        // (within `place_reach`: placement re-examined), FRESH (placed anew this refresh).
        const SEEN: u8 = 1;
        const OFF: u8 = 2;
        const EDGE: u8 = 4;
        const PLACE: u8 = 8;
        const FRESH: u8 = 16;
        let (mut x_lo, mut y_lo, mut x_hi, mut y_hi) =
            (f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
        for &f in changed {
            let (x, y) = at_cell(f);
            (x_lo, y_lo, x_hi, y_hi) = (x_lo.min(x), y_lo.min(y), x_hi.max(x), y_hi.max(y));
        }
        let kx_lo = ((x_lo - reach) / NODE_RESOLUTION).floor() as i32;
        let ky_lo = ((y_lo - reach) / NODE_RESOLUTION).floor() as i32;
        let nx = (((x_hi + reach) / NODE_RESOLUTION).ceil() as i32 - kx_lo + 1) as usize;
        let ny = (((y_hi + reach) / NODE_RESOLUTION).ceil() as i32 - ky_lo + 1) as usize;
        let mut mark = vec![0u8; nx * ny];
        let slot = |k: NodeKey| {
            let (i, j) = (k.0 as i64 - kx_lo as i64, k.1 as i64 - ky_lo as i64);
            (i >= 0 && j >= 0 && (i as usize) < nx && (j as usize) < ny).then(|| i as usize * ny + j as usize)
        };
        for &f in changed {
            let (x, y) = at_cell(f);
            let kx0 = ((x - reach) / NODE_RESOLUTION).floor() as i32;
            let kx1 = ((x + reach) / NODE_RESOLUTION).ceil() as i32;
            let ky0 = ((y - reach) / NODE_RESOLUTION).floor() as i32;
            let ky1 = ((y + reach) / NODE_RESOLUTION).ceil() as i32;
            for kx in kx0..=kx1 {
                for ky in ky0..=ky1 {
                    let (nx_, ny_) = node_coords((kx, ky));
                    let d2 = (nx_ - x).powi(2) + (ny_ - y).powi(2);
                    if d2 > reach * reach {
                        continue;
                    }
                    let m = &mut mark[(kx - kx_lo) as usize * ny + (ky - ky_lo) as usize];
                    if *m & SEEN == 0 {
                        *m |= SEEN | if on_lattice_of(maps, &full, (kx, ky), self.clearance) { 0 } else { OFF };
                    }
                    if *m & OFF == 0 {
                        *m |= EDGE | if d2 <= place_reach * place_reach { PLACE } else { 0 };
                    }
                }
            }
        }
        // (table slot, key) of every point whose edges are re-checked, sorted by key.
        let keys: Vec<(usize, NodeKey)> = (0..nx * ny)
            .filter(|&i| mark[i] & EDGE != 0)
            .map(|i| (i, (kx_lo + (i / ny) as i32, ky_lo + (i % ny) as i32)))
            .collect();
        for &(m, k) in &keys {
            if mark[m] & PLACE == 0 {
                continue;
            }
            let exists = self.contains(k);
            // A node that still has room where it stands stays there.
            if exists && self.point_free(maps, &maps.combined, self.pos(k), self.clearance) {
                continue;
            }
            match (exists, self.place(maps, &maps.combined, k)) {
                (true, None) => self.remove(k),
                (true, Some(p)) => {
                    // Moved: its edges are checked anew.
                    if p != node_coords(k) {
                        self.pos.insert(k, p);
                    } else {
                        self.pos.remove(&k);
                    }
                    mark[m] |= FRESH;
                }
                (false, Some(p)) => {
                    self.insert_at(CombinedNode::new(k, true), p);
                    mark[m] |= FRESH;
                }
                (false, None) => {}
            }
        }
        let is_fresh = |k: NodeKey| slot(k).is_some_and(|m| mark[m] & FRESH != 0);
        let changes = ChangedBlocks::new(maps, changed);
        let pad = self.clearance + maps.cell_size;
        for &(_, k) in &keys {
            if !self.contains(k) {
                continue;
            }
            if is_fresh(k) {
                self.relink(maps, k);
                continue;
            }
            // An edge whose corridor holds no changed cell tests as it did last time: keep it.
            let linked: Vec<NodeKey> = self.nodes[&k].edges.neighbors.clone();
            let c = self.clearance;
            let pos = &self.pos;
            let at = |k: NodeKey| pos.get(&k).copied().unwrap_or_else(|| node_coords(k));
            let clear = |a: NodeKey, b: NodeKey| {
                if is_fresh(a) || is_fresh(b) || changes.near_segment(maps, at(a), at(b), pad) {
                    Self::edge_clear_at(pos, maps, &maps.combined, a, b, Blocks::OccupiedFalseNegative, c)
                } else {
                    linked.contains(if a == k { &b } else { &a })
                }
            };
            edge_pass(&mut self.nodes, |n| &mut n.edges, k, EdgePass::AddRemove, |_| true, clear);
        }
    }

    /// Marks the node at `k` visited by `agent`, clearing its frontiers until the next refresh.
    pub fn set_visited(&mut self, k: NodeKey, agent: usize) {
        if let Some(n) = self.nodes.get_mut(&k) {
            n.visited.insert(agent);
            n.prior_frontiers.clear();
            n.cur_frontiers.clear();
            n.prior_utility = 0;
            n.cur_utility = 0;
        }
    }

    /// Deletes every node whose cell is in `changed` (global cell indices).
    pub fn delete_changed(&mut self, maps: &BeliefMaps, changed: &HashSet<u32>) {
        let w = maps.width();
        for k in self.ordered() {
            let (c, r) = node_cell(maps, k);
            if changed.contains(&((r as usize * w + c as usize) as u32)) {
                self.remove(k);
            }
        }
    }
}

/// Which blocks of `BLOCK`×`BLOCK` cells hold a changed cell, as running counts: `sums[(r + 1)
/// · (cols + 1) + c + 1]` is the number of marked blocks in rows `0..=r` and columns `0..=c`,
/// so any box of blocks is tested with four reads.
struct ChangedBlocks {
    sums: Vec<u32>,
    cols: usize,
    rows: usize,
}

const BLOCK: usize = 8;

impl ChangedBlocks {
    fn new(maps: &BeliefMaps, changed: &[u32]) -> Self {
        let w = maps.width();
        let (cols, rows) = (w.div_ceil(BLOCK), maps.height().div_ceil(BLOCK));
        let mut marked = vec![false; cols * rows];
        for &f in changed {
            let (c, r) = (f as usize % w, f as usize / w);
            marked[(r / BLOCK) * cols + c / BLOCK] = true;
        }
        let mut sums = vec![0u32; (cols + 1) * (rows + 1)];
        for r in 0..rows {
            let mut row = 0;
            for c in 0..cols {
                row += marked[r * cols + c] as u32;
                sums[(r + 1) * (cols + 1) + c + 1] = sums[r * (cols + 1) + c + 1] + row;
            }
        }
        ChangedBlocks { sums, cols, rows }
    }

    /// Whether a block in rows `r0..=r1` and columns `c0..=c1` holds a changed cell.
    fn any_in(&self, (c0, c1): (usize, usize), (r0, r1): (usize, usize)) -> bool {
        let at = |r: usize, c: usize| self.sums[r * (self.cols + 1) + c];
        at(r1 + 1, c1 + 1) + at(r0, c0) > at(r0, c1 + 1) + at(r1 + 1, c0)
    }

    /// Whether a changed cell may lie within `pad` (m) of the segment a–b (its bounding box).
    fn near_segment(&self, maps: &BeliefMaps, a: (f64, f64), b: (f64, f64), pad: f64) -> bool {
        let (c0, r0) = maps.cell_of(a.0.min(b.0) - pad, a.1.min(b.1) - pad);
        let (c1, r1) = maps.cell_of(a.0.max(b.0) + pad, a.1.max(b.1) + pad);
        let clamp = |v: i64, n: usize| (v.max(0) as usize / BLOCK).min(n - 1);
        let (bc0, bc1) = (clamp(c0 - 1, self.cols), clamp(c1 + 1, self.cols));
        let (br0, br1) = (clamp(r0 - 1, self.rows), clamp(r1 + 1, self.rows));
        self.any_in((bc0, bc1), (br0, br1))
    }
}

/// Applies the MIN_UTILITY rule and returns the utility.
fn settle(set: &mut FrontierSet) -> usize {
    if set.len() <= MIN_UTILITY {
        set.clear();
        0
    } else {
        set.len()
    }
}

/// Whether `k` is one of [`lattice_keys`] of the window `w`: its lattice point lies within the
/// window's cell-centre extent and its cell inside the window.
fn on_lattice_of(maps: &BeliefMaps, w: &Window, k: NodeKey, clearance: f64) -> bool {
    if clearance > 0.0 {
        return w.contains(node_cell(maps, k));
    }
    let (x, y) = node_coords(k);
    let cs = maps.cell_size;
    let (x1, y1) = (w.origin_x + (w.width() as f64 - 1.0) * cs, w.origin_y + (w.height() as f64 - 1.0) * cs);
    x >= w.origin_x && x <= x1 + 0.1 && y >= w.origin_y && y <= y1 + 0.1 && w.contains(node_cell(maps, k))
}

/// Whether a body of `radius` can stand at `p` on `grid`: its cell is inside the map and FREE
/// or FP, and every cell whose centre lies within `radius` is inside the map and neither
/// OCCUPIED nor FN.
/// Candidate points of node fitting: cell centres of the belief grid within `FIT_REACH` of
/// `home`, row by row.
fn fit_candidates(maps: &BeliefMaps, home: (f64, f64)) -> impl Iterator<Item = (f64, f64)> + '_ {
    let (hc, hr) = maps.cell_of(home.0, home.1);
    let n = (FIT_REACH / maps.cell_size).floor() as i64;
    (-n..=n)
        .flat_map(move |dr| (-n..=n).map(move |dc| maps.coords_of(hc + dc, hr + dr)))
        .filter(move |&(x, y)| (x - home.0).abs() <= FIT_REACH && (y - home.1).abs() <= FIT_REACH)
}

pub fn disc_free(maps: &BeliefMaps, grid: &Grid, p: (f64, f64), radius: f64) -> bool {
    let (c, r) = maps.cell_of(p.0, p.1);
    if !grid.in_bounds(c, r) {
        return false;
    }
    let v = grid.get(c as usize, r as usize);
    if v != codes::FREE && v != codes::FALSE_POSITIVE {
        return false;
    }
    if radius <= 0.0 {
        return true;
    }
    let (x, y) = p;
    let n = (radius / maps.cell_size).ceil() as i64 + 1;
    for dc in -n..=n {
        for dr in -n..=n {
            let (cc, rr) = (c + dc, r + dr);
            let (cx, cy) = maps.coords_of(cc, rr);
            if (cx - x).powi(2) + (cy - y).powi(2) > radius * radius {
                continue;
            }
            if !grid.in_bounds(cc, rr) {
                return false;
            }
            let v = grid.get(cc as usize, rr as usize);
            if v == codes::OCCUPIED || v == codes::FALSE_NEGATIVE {
                return false;
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::Grid;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn changed_blocks_answer_every_box_as_a_scan_of_its_blocks_would() {
        let maps = BeliefMaps::new(Grid::filled(93, 61, codes::FREE), 0.0, 0.0, 0.4);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let (w, h) = (maps.width(), maps.height());
        for marks in [0usize, 1, 5, 40] {
            let changed: Vec<u32> = (0..marks).map(|_| rng.random_range(0..(w * h) as u32)).collect();
            let blocks = ChangedBlocks::new(&maps, &changed);
            let marked = |bc: usize, br: usize| {
                changed.iter().any(|&f| (f as usize % w) / BLOCK == bc && (f as usize / w) / BLOCK == br)
            };
            for _ in 0..500 {
                let (c0, r0) = (rng.random_range(0..blocks.cols), rng.random_range(0..blocks.rows));
                let (c1, r1) = (rng.random_range(c0..blocks.cols), rng.random_range(r0..blocks.rows));
                let scan = (r0..=r1).any(|br| (c0..=c1).any(|bc| marked(bc, br)));
                assert_eq!(blocks.any_in((c0, c1), (r0, r1)), scan, "{marks} marks, box {c0}..={c1} x {r0}..={r1}");
            }
        }
    }

    /// The reference for `refresh_around`: every lattice point re-examined and every node's
    /// edges re-checked, whatever changed.
    fn refresh_everything(g: &mut CombinedGraph, maps: &BeliefMaps) {
        let keys = g.candidate_keys(maps, &Window::full(maps));
        for &k in &keys {
            let exists = g.contains(k);
            if exists && g.point_free(maps, &maps.combined, g.pos(k), g.clearance) {
                continue;
            }
            match (exists, g.place(maps, &maps.combined, k)) {
                (true, None) => g.remove(k),
                (true, Some(p)) => {
                    if p != node_coords(k) {
                        g.pos.insert(k, p);
                    } else {
                        g.pos.remove(&k);
                    }
                }
                (false, Some(p)) => g.insert_at(CombinedNode::new(k, true), p),
                (false, None) => {}
            }
        }
        for &k in &keys {
            if g.contains(k) {
                g.relink(maps, k);
            }
        }
    }

    fn edges(g: &CombinedGraph) -> Vec<(NodeKey, Vec<NodeKey>)> {
        let mut v: Vec<(NodeKey, Vec<NodeKey>)> = g
            .nodes
            .iter()
            .map(|(&k, n)| {
                let mut e = n.edges.neighbors.clone();
                e.sort_unstable();
                (k, e)
            })
            .collect();
        v.sort_unstable();
        v
    }

    /// Every node with where it stands, sorted.
    fn placed(g: &CombinedGraph) -> Vec<(NodeKey, (u64, u64))> {
        let mut v: Vec<(NodeKey, (u64, u64))> =
            g.nodes.keys().map(|&k| (k, (g.pos(k).0.to_bits(), g.pos(k).1.to_bits()))).collect();
        v.sort_unstable();
        v
    }

    #[test]
    fn incremental_refresh_equals_a_full_recheck() {
        // 48 m × 40 m of 0.4 m cells with random boxes in the prior; patches observed, large
        // and small, dense and sparse, so that nodes appear, vanish and are fitted anew by
        // changes near them and up to a few metres off.
        let (w, h) = (120usize, 100usize);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut prior = Grid::filled(w, h, codes::FREE);
        for _ in 0..60 {
            let (c, r) = (rng.random_range(0..w - 8), rng.random_range(0..h - 8));
            let (dw, dh) = (rng.random_range(1..8), rng.random_range(1..8));
            for rr in r..r + dh {
                for cc in c..c + dw {
                    prior.set(cc, rr, codes::OCCUPIED);
                }
            }
        }
        let mut maps = BeliefMaps::new(prior, 0.2, 0.2, 0.4);
        let mut inc = CombinedGraph::from_prior_with_clearance(&maps, 0.7);
        let mut full = inc.clone();
        let (mut moved, mut came_or_went, mut unchanged) = (0, 0, 0);
        for round in 0..300 {
            // Observe a random patch: cells become FREE or OCCUPIED (new boxes, removed ones).
            let size = if round % 2 == 0 { 12 } else { 4 };
            let (c0, r0) = (rng.random_range(0..w - size), rng.random_range(0..h - size));
            let occ = rng.random_range(0.0..1.0) < 0.5;
            for r in r0..r0 + rng.random_range(1..size) {
                for c in c0..c0 + rng.random_range(1..size) {
                    let v = if occ && rng.random_range(0.0..1.0) < 0.8 { codes::OCCUPIED } else { codes::FREE };
                    maps.observe_cell(r * w + c, v);
                }
            }
            // As physics mode refreshes: around the cells whose combined value changed.
            let observed = maps.take_changed();
            let changed = maps.absorb_cells(&observed);
            assert!(changed.len() <= observed.len());
            unchanged += observed.len() - changed.len();
            let before = placed(&full);
            inc.refresh_around(&maps, &changed);
            refresh_everything(&mut full, &maps);
            let after = placed(&full);
            came_or_went += after.iter().filter(|(k, _)| !before.iter().any(|(b, _)| b == k)).count();
            came_or_went += before.iter().filter(|(k, _)| !after.iter().any(|(b, _)| b == k)).count();
            moved += after.iter().filter(|(k, p)| before.iter().any(|(b, q)| b == k && q != p)).count();
            assert_eq!(placed(&inc), placed(&full), "round {round}: nodes or their positions differ");
            assert_eq!(edges(&inc), edges(&full), "round {round}");
        }
        assert!(inc.len() > 20);
        assert!(unchanged > 100, "cells observed as the combined map had them are left out: {unchanged}");
        assert!(
            moved > 10 && came_or_went > 10,
            "the rounds exercise fitting: {moved} moved, {came_or_went} came or went"
        );
    }
}

#[cfg(test)]
mod visited_tests {
    use super::Visited;

    #[test]
    fn any_team_size_is_held() {
        let mut v = Visited::default();
        for a in [0usize, 63, 64, 65, 999, 100_000, 64] {
            v.insert(a);
        }
        for a in [0usize, 63, 64, 65, 999, 100_000] {
            assert!(v.contains(a), "{a}");
        }
        for a in [1usize, 62, 66, 998, 99_999] {
            assert!(!v.contains(a), "{a}");
        }
    }
}
