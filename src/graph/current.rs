use super::edges::{edge_pass, EdgePass, EdgeSet};
use super::lattice::{lattice_keys, los_clear, node_cell, node_coords, Blocks, NodeKey, Window, NODE_RESOLUTION};
use super::quadtree::QuadOrder;
use super::search::{Resumable, SearchSpace, TieBreak};
use crate::map::codes;
use crate::mapping::{BeliefMaps, SENSOR_RANGE_M};
use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};
use std::sync::Arc;

/// Status of a current-graph node: FREE ⇔ its cell is observed free.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NodeStatus {
    Unknown,
    Free,
}

/// A node of the current graph (the reference's `Current_node`).
#[derive(Clone, Debug)]
pub struct CurrentNode {
    pub key: NodeKey,
    pub status: NodeStatus,
    /// Optimistic edges (lines free of OCCUPIED only).
    pub free_edges: EdgeSet,
    /// Known-free edges (lines free of OCCUPIED and UNKNOWN, both ends FREE).
    pub known_edges: EdgeSet,
}

impl CurrentNode {
    fn new(key: NodeKey, status: NodeStatus) -> Self {
        CurrentNode { key, status, free_edges: EdgeSet::new(key), known_edges: EdgeSet::new(key) }
    }
}

/// The current graph: lattice points reachable through free-or-unknown space, minus the outer
/// ring fixed at reset.
#[derive(Clone, Debug, Default)]
pub struct CurrentGraph {
    nodes: HashMap<NodeKey, CurrentNode>,
    order: QuadOrder,
    /// (x_min, x_max, y_min, y_max) lattice indices of the ring removed at reset (none when
    /// the graph keeps it).
    ring: Option<(i32, i32, i32, i32)>,
    /// Searches over the graph as it stands, shared by every agent's observation until the
    /// graph next changes: every `&mut self` method that changes nodes or edges empties it.
    searches: SearchCache,
}

/// The guidepost searches' node spaces and resumable runs over optimistic edges, by start node.
#[derive(Debug, Default)]
struct SearchCache(std::sync::Mutex<CachedSearches>);

#[derive(Debug, Default)]
struct CachedSearches {
    ties: Option<TieBreak>,
    all: Option<Arc<SearchSpace>>,
    free: Option<Arc<SearchSpace>>,
    runs: HashMap<NodeKey, Resumable>,
}

impl Clone for SearchCache {
    /// A clone starts empty (it is filled again on demand).
    fn clone(&self) -> Self {
        SearchCache::default()
    }
}

impl SearchCache {
    fn clear(&mut self) {
        *self.0.get_mut().unwrap_or_else(|e| e.into_inner()) = CachedSearches::default();
    }

    fn with<R>(&self, ties: TieBreak, f: impl FnOnce(&mut CachedSearches) -> R) -> R {
        let mut c = self.0.lock().unwrap_or_else(|e| e.into_inner());
        if c.ties != Some(ties) {
            *c = CachedSearches { ties: Some(ties), ..CachedSearches::default() };
        }
        f(&mut c)
    }
}

/// Lattice keys of `window` that lie in the 8-connected FREE-or-UNKNOWN component of the
/// current map (within the window) that contains `loc`. The component is found over runs of
/// passable cells rather than cells: each window row's runs, joined with union-find to the
/// runs of the row above that touch them (8-connected: column ranges at most one apart).
fn connected_keys(maps: &BeliefMaps, window: &Window, loc: (f64, f64)) -> Vec<NodeKey> {
    let (ww, wh) = (window.width() as usize, window.height() as usize);
    let cur = &maps.current;
    let passable = |v: u8| v == codes::FREE || v == codes::UNKNOWN;
    // Runs [start, end) of window columns, row by row: row r's are runs[row_start[r]..row_start[r + 1]].
    let mut runs: Vec<(u32, u32)> = Vec::new();
    let mut row_start: Vec<usize> = Vec::with_capacity(wh + 1);
    for r in 0..wh {
        row_start.push(runs.len());
        let from = (window.r0 as usize + r) * cur.width + window.c0 as usize;
        let row = &cur.data[from..from + ww];
        let mut c = 0;
        while c < ww {
            while c < ww && !passable(row[c]) {
                c += 1;
            }
            let s = c;
            while c < ww && passable(row[c]) {
                c += 1;
            }
            if c > s {
                runs.push((s as u32, c as u32));
            }
        }
    }
    row_start.push(runs.len());
    let mut parent: Vec<u32> = (0..runs.len() as u32).collect();
    fn find(parent: &mut [u32], mut x: u32) -> u32 {
        while parent[x as usize] != x {
            parent[x as usize] = parent[parent[x as usize] as usize];
            x = parent[x as usize];
        }
        x
    }
    for r in 1..wh {
        let (mut i, mut j) = (row_start[r - 1], row_start[r]);
        while i < row_start[r] && j < row_start[r + 1] {
            let ((s1, e1), (s2, e2)) = (runs[i], runs[j]);
            // Cells s..e−1 of two adjacent rows touch (diagonals included) iff the ranges
            // widened by one overlap.
            if s1.max(s2) <= e1.min(e2) {
                let (a, b) = (find(&mut parent, i as u32), find(&mut parent, j as u32));
                if a != b {
                    parent[a.max(b) as usize] = a.min(b);
                }
            }
            if e1 < e2 {
                i += 1;
            } else {
                j += 1;
            }
        }
    }
    // The run holding window cell (col, row), if the cell is passable.
    let run_at = |c: i64, r: i64| -> Option<u32> {
        let (c, r) = ((c - window.c0) as u32, (r - window.r0) as usize);
        let row = &runs[row_start[r]..row_start[r + 1]];
        let k = row.partition_point(|&(s, _)| s <= c);
        (k > 0 && c < row[k - 1].1).then(|| (row_start[r] + k - 1) as u32)
    };
    let start = maps.cell_of(loc.0, loc.1);
    let Some(root) = window.contains(start).then(|| run_at(start.0, start.1)).flatten() else {
        return Vec::new();
    };
    let root = find(&mut parent, root);
    lattice_keys(maps, window)
        .into_iter()
        .filter(|&k| {
            let (c, r) = node_cell(maps, k);
            run_at(c, r).is_some_and(|run| find(&mut parent, run) == root)
        })
        .collect()
}

impl CurrentGraph {
    pub fn len(&self) -> usize {
        self.nodes.len()
    }
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }
    pub fn get(&self, k: NodeKey) -> Option<&CurrentNode> {
        self.nodes.get(&k)
    }
    pub fn status(&self, k: NodeKey) -> Option<NodeStatus> {
        self.nodes.get(&k).map(|n| n.status)
    }
    pub fn is_free(&self, k: NodeKey) -> bool {
        self.status(k) == Some(NodeStatus::Free)
    }
    pub fn ordered(&self) -> Vec<NodeKey> {
        self.order.ordered()
    }
    /// Known-free neighbour set.
    pub fn neighbors(&self, k: NodeKey) -> Option<&[NodeKey]> {
        self.nodes.get(&k).map(|n| n.known_edges.neighbors.as_slice())
    }
    /// Optimistic neighbour set.
    pub fn neighbors_free(&self, k: NodeKey) -> Option<&[NodeKey]> {
        self.nodes.get(&k).map(|n| n.free_edges.neighbors.as_slice())
    }
    /// FREE nodes in node order.
    pub fn free_nodes(&self) -> Vec<NodeKey> {
        self.ordered().into_iter().filter(|&k| self.is_free(k)).collect()
    }

    /// All nodes in node order, prepared for searches with `ties` (kept until the graph changes).
    pub fn search_space(&self, ties: TieBreak) -> Arc<SearchSpace> {
        self.searches
            .with(ties, |c| c.all.get_or_insert_with(|| Arc::new(SearchSpace::new(&self.ordered(), ties))).clone())
    }

    /// [`Self::free_nodes`] prepared for searches with `ties` (kept until the graph changes).
    pub fn free_search_space(&self, ties: TieBreak) -> Arc<SearchSpace> {
        self.searches
            .with(ties, |c| c.free.get_or_insert_with(|| Arc::new(SearchSpace::new(&self.free_nodes(), ties))).clone())
    }

    /// The guidepost search (`Dijkstra_for_guidepost`): over every node and the optimistic
    /// edges from `start`, ties by `ties`, the first settled node of `interest` and its
    /// distance. One resumable run per start is kept until the graph changes, so the queries
    /// of every agent's observation share it and it goes only as far as the farthest one.
    pub fn guidepost(&self, start: NodeKey, interest: &HashSet<NodeKey>, ties: TieBreak) -> Option<(NodeKey, f64)> {
        let space = self.search_space(ties);
        self.searches.with(ties, |c| {
            let run = c.runs.entry(start).or_insert_with(|| space.resumable(start));
            space.first_of(run, interest, |k| self.neighbors_free(k))
        })
    }

    fn insert(&mut self, node: CurrentNode) {
        self.order.insert(node.key);
        self.nodes.insert(node.key, node);
    }

    fn in_ring(&self, k: NodeKey) -> bool {
        self.ring.is_some_and(|(x0, x1, y0, y1)| k.0 == x0 || k.0 == x1 || k.1 == y0 || k.1 == y1)
    }

    /// Reset (`update_all_current_graph`): called on the all-unknown current map, so every
    /// lattice point of the map except the outer ring becomes an UNKNOWN node with optimistic
    /// add-only edges.
    pub fn initial(maps: &BeliefMaps, loc: (f64, f64)) -> Self {
        Self::reset(maps, loc, true)
    }

    /// The reset of physics mode: the outer ring stays. The reference drops it because its
    /// maps are walled all round; a building's docks and targets may lie on the lattice's
    /// outermost row, and a current graph without their nodes gives no guidepost to them.
    pub fn initial_with_ring(maps: &BeliefMaps, loc: (f64, f64)) -> Self {
        Self::reset(maps, loc, false)
    }

    fn reset(maps: &BeliefMaps, loc: (f64, f64), drop_ring: bool) -> Self {
        let mut g = CurrentGraph::default();
        let keys = connected_keys(maps, &Window::full(maps), loc);
        if keys.is_empty() {
            return g;
        }
        if drop_ring {
            let x0 = keys.iter().map(|k| k.0).min().unwrap();
            let x1 = keys.iter().map(|k| k.0).max().unwrap();
            let y0 = keys.iter().map(|k| k.1).min().unwrap();
            let y1 = keys.iter().map(|k| k.1).max().unwrap();
            g.ring = Some((x0, x1, y0, y1));
        }
        let keys: Vec<NodeKey> = keys.into_iter().filter(|&k| !g.in_ring(k)).collect();
        for &k in &keys {
            if !g.nodes.contains_key(&k) {
                g.insert(CurrentNode::new(k, NodeStatus::Unknown));
            }
        }
        for &k in &keys {
            g.link_free_add_only(maps, k);
        }
        g
    }

    fn link_free_add_only(&mut self, maps: &BeliefMaps, k: NodeKey) {
        let clear =
            |a: NodeKey, b: NodeKey| los_clear(&maps.current, node_cell(maps, a), node_cell(maps, b), Blocks::Occupied);
        edge_pass(&mut self.nodes, |n| &mut n.free_edges, k, EdgePass::AddOnly, |_| true, clear);
    }

    fn relink_free(&mut self, maps: &BeliefMaps, k: NodeKey) {
        let clear =
            |a: NodeKey, b: NodeKey| los_clear(&maps.current, node_cell(maps, a), node_cell(maps, b), Blocks::Occupied);
        edge_pass(&mut self.nodes, |n| &mut n.free_edges, k, EdgePass::AddRemove, |_| true, clear);
    }

    fn link_known_add_only(&mut self, maps: &BeliefMaps, k: NodeKey) {
        let clear = |a: NodeKey, b: NodeKey| {
            los_clear(&maps.current, node_cell(maps, a), node_cell(maps, b), Blocks::OccupiedUnknown)
        };
        let free = |n: &CurrentNode| n.status == NodeStatus::Free;
        edge_pass(&mut self.nodes, |n| &mut n.known_edges, k, EdgePass::AddOnly, free, clear);
    }

    /// One agent's update (`update_current_graph`, §4.4).
    pub fn update_window(&mut self, maps: &BeliefMaps, loc: (f64, f64), window: &Window) {
        self.searches.clear();
        let keys: Vec<NodeKey> = connected_keys(maps, window, loc).into_iter().filter(|&k| !self.in_ring(k)).collect();
        for &k in &keys {
            if !self.nodes.contains_key(&k) {
                self.insert(CurrentNode::new(k, NodeStatus::Free));
            }
        }
        for &k in &keys {
            let (x, y) = node_coords(k);
            if ((x - loc.0).powi(2) + (y - loc.1).powi(2)).sqrt() < SENSOR_RANGE_M + NODE_RESOLUTION {
                self.relink_free(maps, k);
                if self.nodes[&k].status == NodeStatus::Free {
                    self.link_known_add_only(maps, k);
                }
            }
        }
    }

    /// Deletes every node whose cell is in `changed` and unlinks it from both neighbour sets.
    pub fn delete_changed(&mut self, maps: &BeliefMaps, changed: &HashSet<u32>) {
        self.searches.clear();
        let w = maps.width();
        for k in self.ordered() {
            let (c, r) = node_cell(maps, k);
            if !changed.contains(&((r as usize * w + c as usize) as u32)) {
                continue;
            }
            if let Some(node) = self.nodes.remove(&k) {
                for nb in node.known_edges.neighbors {
                    if nb != k {
                        if let Some(n) = self.nodes.get_mut(&nb) {
                            n.known_edges.unlink(k);
                        }
                    }
                }
                for nb in node.free_edges.neighbors {
                    if nb != k {
                        if let Some(n) = self.nodes.get_mut(&nb) {
                            n.free_edges.unlink(k);
                        }
                    }
                }
                self.order.remove(k);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::Grid;

    /// The cell-by-cell flood fill `connected_keys` replaced: the reference it is tested against.
    fn connected_keys_flood(maps: &BeliefMaps, window: &Window, loc: (f64, f64)) -> Vec<NodeKey> {
        // Flood fill on a copy of the window with a one-cell blocked border, so that the inner
        // loop needs no bounds checks.
        let (ww, wh) = (window.width() as usize, window.height() as usize);
        let pw = ww + 2;
        let cur = &maps.current;
        let mut state = vec![0u8; pw * (wh + 2)]; // 0 blocked, 1 passable, 2 in the component
        for r in 0..wh {
            let row = (window.r0 as usize + r) * cur.width + window.c0 as usize;
            for (c, &v) in cur.data[row..row + ww].iter().enumerate() {
                if v == codes::FREE || v == codes::UNKNOWN {
                    state[(r + 1) * pw + c + 1] = 1;
                }
            }
        }
        let start = maps.cell_of(loc.0, loc.1);
        if window.contains(start) {
            let s = (start.1 - window.r0 + 1) as usize * pw + (start.0 - window.c0 + 1) as usize;
            if state[s] == 1 {
                let offsets = [
                    1isize,
                    -1,
                    pw as isize,
                    -(pw as isize),
                    pw as isize + 1,
                    pw as isize - 1,
                    -(pw as isize) + 1,
                    -(pw as isize) - 1,
                ];
                let mut stack = vec![s];
                state[s] = 2;
                while let Some(i) = stack.pop() {
                    for &o in &offsets {
                        let j = (i as isize + o) as usize;
                        if state[j] == 1 {
                            state[j] = 2;
                            stack.push(j);
                        }
                    }
                }
            }
        }
        lattice_keys(maps, window)
            .into_iter()
            .filter(|&k| {
                let (c, r) = node_cell(maps, k);
                state[(r - window.r0 + 1) as usize * pw + (c - window.c0 + 1) as usize] == 2
            })
            .collect()
    }

    /// Graph mode drops the outer lattice ring at reset (the reference's walled maps);
    /// physics mode keeps it, so that targets on the lattice's outermost row (a building's
    /// docks) have nodes in the current graph and a guidepost leads to them.
    #[test]
    fn physics_reset_keeps_the_outer_ring_graph_mode_drops_it() {
        // 40 m × 24 m of 0.4 m cells, open: lattice keys 0..=9 × 0..=5.
        let maps = BeliefMaps::new(Grid::filled(100, 60, codes::FREE), 0.2, 0.2, 0.4);
        let graph = CurrentGraph::initial(&maps, (10.0, 10.0));
        let physics = CurrentGraph::initial_with_ring(&maps, (10.0, 10.0));
        let keys = |g: &CurrentGraph| {
            let mut v = g.ordered();
            v.sort_unstable();
            v
        };
        let (kg, kp) = (keys(&graph), keys(&physics));
        let (x0, x1) = (kp.iter().map(|k| k.0).min().unwrap(), kp.iter().map(|k| k.0).max().unwrap());
        let (y0, y1) = (kp.iter().map(|k| k.1).min().unwrap(), kp.iter().map(|k| k.1).max().unwrap());
        let ring = |k: &NodeKey| k.0 == x0 || k.0 == x1 || k.1 == y0 || k.1 == y1;
        let inner: Vec<NodeKey> = kp.iter().copied().filter(|k| !ring(k)).collect();
        assert_eq!(kg, inner, "graph mode keeps exactly the inner keys");
        let w = (x1 - x0 + 1) as usize;
        let h = (y1 - y0 + 1) as usize;
        assert_eq!(kp.len(), w * h);
        assert_eq!(kp.len() - kg.len(), 2 * w + 2 * h - 4);
        // A ring node links to its inner neighbours, and updates keep the ring.
        let corner = (x0, y1);
        assert!(physics.neighbors_free(corner).is_some_and(|n| n.contains(&(x0 + 1, y1 - 1))));
        let mut upd = physics.clone();
        upd.update_window(&maps, (0.0, 0.0), &Window::full(&maps));
        assert!(upd.get(corner).is_some(), "an update keeps the ring");
    }

    /// Runs joined by union-find give the flood fill's component on random maps, windows and
    /// start points (obstacle blobs, thin walls with diagonal gaps, starts on obstacles and
    /// outside the window).
    #[test]
    fn run_components_equal_the_flood_fill() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut nonempty = 0;
        for case in 0..60 {
            let (w, h) = (rng.random_range(20..160), rng.random_range(20..160));
            let mut grid = Grid::filled(w, h, if case % 2 == 0 { codes::FREE } else { codes::UNKNOWN });
            let density = rng.random_range(0.05..0.6);
            for _ in 0..(density * (w * h) as f64 / 6.0) as usize {
                let (c, r) = (rng.random_range(0..w), rng.random_range(0..h));
                let (len, vertical) = (rng.random_range(1..12), rng.random_range(0..2) == 0);
                for k in 0..len {
                    let (cc, rr) = if vertical { (c, r + k) } else { (c + k, r) };
                    if cc < w && rr < h {
                        grid.set(cc, rr, if rng.random_range(0..4) == 0 { codes::FREE } else { codes::OCCUPIED });
                    }
                }
            }
            let mut cur = BeliefMaps::new(grid.clone(), 0.0, 0.0, 0.4);
            cur.current = grid;
            for _ in 0..8 {
                let loc = (rng.random_range(-5.0..w as f64 * 0.4 + 5.0), rng.random_range(-5.0..h as f64 * 0.4 + 5.0));
                let window = if rng.random_range(0..3) == 0 { Window::full(&cur) } else { Window::around(&cur, loc) };
                let want = connected_keys_flood(&cur, &window, loc);
                nonempty += !want.is_empty() as usize;
                assert_eq!(connected_keys(&cur, &window, loc), want, "case {case} loc {loc:?}");
            }
        }
        assert!(nonempty > 100, "{nonempty} non-empty components");
    }
}
