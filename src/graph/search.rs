//! The reference's graph searches, with proper heaps. `ucs_path` reproduces its "A*" exactly
//! (uniform cost, heap keyed by (g at discovery, x, y), no re-push on improvement, closed
//! nodes never re-expanded); `dijkstra` relaxes with costs rounded to 0.01 m as the reference
//! does. Ties between equal distances follow [`TieBreak`]: the reference's Python set order
//! (emulated) or the caller's node order.

use super::lattice::{node_coords, NodeKey};
use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// The reference's "no path" distance.
pub const UNREACHED: f64 = 1e8;

/// numpy `round(v, 2)`.
#[inline]
pub fn round2(v: f64) -> f64 {
    (v * 100.0).round_ties_even() / 100.0
}

#[inline]
fn edge_len(a: NodeKey, b: NodeKey) -> f64 {
    let (ax, ay) = node_coords(a);
    let (bx, by) = node_coords(b);
    let (dx, dy) = (bx - ax, by - ay);
    (dx * dx + dy * dy).sqrt()
}

/// A min-heap entry (distance, node); ties by node key. Shared by the planners' searches.
#[derive(PartialEq)]
pub(crate) struct MinItem(pub f64, pub NodeKey);
impl Eq for MinItem {}
impl PartialOrd for MinItem {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for MinItem {
    fn cmp(&self, o: &Self) -> Ordering {
        // Reversed: BinaryHeap is a max-heap.
        o.0.total_cmp(&self.0).then_with(|| o.1.cmp(&self.1))
    }
}

/// Path from `start` to `goal` (excluding start, including goal) and its length rounded to
/// 0.01, or None. `neighbours(k)` lists k's neighbour set (it may contain k itself).
pub fn ucs_path<'a, F>(start: NodeKey, goal: NodeKey, mut neighbours: F) -> Option<(Vec<NodeKey>, f64)>
where
    F: FnMut(NodeKey) -> Option<&'a [NodeKey]>,
{
    if start == goal {
        return Some((Vec::new(), 0.0));
    }
    let mut g: HashMap<NodeKey, f64> = HashMap::default();
    let mut parent: HashMap<NodeKey, NodeKey> = HashMap::default();
    let mut open: HashSet<NodeKey> = HashSet::default();
    let mut closed: HashSet<NodeKey> = HashSet::default();
    let mut heap = BinaryHeap::new();
    g.insert(start, 0.0);
    open.insert(start);
    heap.push(MinItem(0.0, start));
    while let Some(MinItem(_, n)) = heap.pop() {
        let gn = g[&n];
        if n == goal {
            let mut path = vec![n];
            let mut cur = n;
            while let Some(&p) = parent.get(&cur) {
                if p == start {
                    break;
                }
                path.push(p);
                cur = p;
            }
            path.reverse();
            return Some((path, round2(gn)));
        }
        if let Some(nbrs) = neighbours(n) {
            for &m in nbrs {
                let cost = edge_len(n, m);
                if !open.contains(&m) && !closed.contains(&m) {
                    open.insert(m);
                    parent.insert(m, n);
                    g.insert(m, gn + cost);
                    heap.push(MinItem(gn + cost, m));
                } else if g[&m] > gn + cost {
                    g.insert(m, gn + cost);
                    parent.insert(m, n);
                }
            }
        }
        open.remove(&n);
        closed.insert(n);
    }
    None
}

/// A node set prepared for searches: the nodes in the caller's order and each node's index.
/// Shared by a [`SearchSpace`] and the results of its searches (and by conflict resolution's
/// nearest-node queries).
#[derive(Debug, Default)]
pub(crate) struct NodeSet {
    pub(crate) nodes: Vec<NodeKey>,
    /// Each node's index: a hash map when the nodes are spread thin over their bounding box,
    /// else (empty map) `dense`.
    index: HashMap<NodeKey, u32>,
    /// The index as a dense table over the nodes' bounding box (`u32::MAX`: no node), for the
    /// searches' inner loop: `(x − x0) · rows + (y − y0)`.
    dense: Vec<u32>,
    origin: NodeKey,
    cols: i32,
    rows: i32,
    /// The nodes' bounding box, `(lo, hi)` inclusive; `None` when empty.
    pub(crate) bounds: Option<(NodeKey, NodeKey)>,
}

impl NodeSet {
    pub(crate) fn new(nodes: &[NodeKey]) -> Self {
        let (mut lo, mut hi) = ((i32::MAX, i32::MAX), (i32::MIN, i32::MIN));
        for &(x, y) in nodes {
            lo = (lo.0.min(x), lo.1.min(y));
            hi = (hi.0.max(x), hi.1.max(y));
        }
        let (cols, rows) =
            if nodes.is_empty() { (0, 0) } else { (hi.0 as i64 - lo.0 as i64 + 1, hi.1 as i64 - lo.1 as i64 + 1) };
        // A sparse set spread over a huge box keeps the hash index alone.
        let dense_ok = cols.saturating_mul(rows) <= 16 * nodes.len() as i64 + 4096;
        let (cols, rows) = if dense_ok { (cols as i32, rows as i32) } else { (0, 0) };
        let (mut dense, mut index) = (Vec::new(), HashMap::default());
        if !dense_ok {
            index = nodes.iter().enumerate().map(|(i, &k)| (k, i as u32)).collect();
        } else {
            dense = vec![u32::MAX; cols as usize * rows as usize];
            for (i, &(x, y)) in nodes.iter().enumerate() {
                dense[(x - lo.0) as usize * rows as usize + (y - lo.1) as usize] = i as u32;
            }
        }
        let bounds = (!nodes.is_empty()).then_some((lo, hi));
        NodeSet { nodes: nodes.to_vec(), index, dense, origin: lo, cols, rows, bounds }
    }

    /// `k`'s index in the node order, if it is in the set.
    #[inline(always)]
    pub(crate) fn get(&self, k: NodeKey) -> Option<u32> {
        if self.dense.is_empty() {
            return self.index.get(&k).copied();
        }
        let (dx, dy) = (k.0.wrapping_sub(self.origin.0), k.1.wrapping_sub(self.origin.1));
        if dx < 0 || dy < 0 || dx >= self.cols || dy >= self.rows {
            return None;
        }
        let i = self.dense[dx as usize * self.rows as usize + dy as usize];
        (i != u32::MAX).then_some(i)
    }
}

/// `round2(edge_len(a, b))` for lattice offsets up to 2 in each axis, from a table (node
/// coordinates are exact multiples of the lattice step, so the length depends on the offset
/// alone); farther pairs are computed.
#[inline]
fn rounded_edge_len(a: NodeKey, b: NodeKey) -> f64 {
    use std::sync::OnceLock;
    static TABLE: OnceLock<[f64; 25]> = OnceLock::new();
    let (dx, dy) = (b.0.wrapping_sub(a.0), b.1.wrapping_sub(a.1));
    if (-2..=2).contains(&dx) && (-2..=2).contains(&dy) {
        let t = TABLE.get_or_init(|| {
            let mut t = [0.0; 25];
            for i in 0..5 {
                for j in 0..5 {
                    t[i * 5 + j] = round2(edge_len((0, 0), (i as i32 - 2, j as i32 - 2)));
                }
            }
            t
        });
        t[(dx + 2) as usize * 5 + (dy + 2) as usize]
    } else {
        round2(edge_len(a, b))
    }
}

/// Distances and predecessors of a Dijkstra run, over the node set of its [`SearchSpace`].
#[derive(Clone, Debug, Default)]
pub struct DijkstraResult {
    set: std::sync::Arc<NodeSet>,
    dist: Vec<f64>,
    /// Predecessor index, `u32::MAX` for none.
    prev: Vec<u32>,
    /// The interest point popped first (`dijkstra_until`), if any.
    pub found: Option<NodeKey>,
}

impl DijkstraResult {
    /// The distance to `k` ([`UNREACHED`] when unreached or not in the node set).
    pub fn dist_to(&self, k: NodeKey) -> f64 {
        self.set.get(k).and_then(|i| self.dist.get(i as usize).copied()).unwrap_or(UNREACHED)
    }

    /// The tree path to `end` without its first node, as the reference returns it ([] when
    /// `end` is not in the graph or unreached).
    pub fn path_to(&self, end: NodeKey) -> Vec<NodeKey> {
        let Some(e) = self.set.get(end) else { return Vec::new() };
        if self.prev.is_empty() {
            return Vec::new();
        }
        let mut path = vec![end];
        let mut cur = e;
        while self.prev[cur as usize] != u32::MAX {
            cur = self.prev[cur as usize];
            path.push(self.set.nodes[cur as usize]);
        }
        path.reverse();
        path.remove(0);
        path
    }
}

/// The state of a Dijkstra run that can stop and resume ([`SearchSpace::resumable`]).
#[derive(Clone, Debug)]
pub struct Resumable {
    dist: Vec<f64>,
    /// Predecessor index, `u32::MAX` for none.
    prev: Vec<u32>,
    /// Settle sequence number, `u32::MAX` while unsettled.
    settled_at: Vec<u32>,
    /// (distance bits, tie rank, index) packed into one key ([`heap_key`]), least first.
    /// Distances are non-negative, and the bits of non-negative doubles order as the doubles do
    /// (`total_cmp`).
    heap: BinaryHeap<std::cmp::Reverse<u128>>,
    settled: u32,
    /// Whether the start is in the space (else every query finds nothing).
    started: bool,
}

/// Nodes (in the order that breaks ties, see [`TieBreak`]) prepared once for any number of
/// Dijkstra runs over them: the node index and the tie ranks are built here, not per search.
#[derive(Clone, Debug)]
pub struct SearchSpace {
    set: std::sync::Arc<NodeSet>,
    rank: Vec<u32>,
}

impl SearchSpace {
    pub fn new(nodes: &[NodeKey], ties: TieBreak) -> Self {
        let n = nodes.len();
        let rank: Vec<u32> = match ties {
            TieBreak::NodeOrder => (0..n as u32).collect(),
            TieBreak::ReverseNodeOrder => (0..n as u32).rev().collect(),
            TieBreak::PythonSet => python_set_slots(nodes).into_iter().map(|s| s as u32).collect(),
        };
        SearchSpace { set: std::sync::Arc::new(NodeSet::new(nodes)), rank }
    }

    /// The nodes, in the order the space was built with.
    pub fn nodes(&self) -> &[NodeKey] {
        &self.set.nodes
    }

    /// A Dijkstra run from `start` that goes only as far as it is asked ([`Self::first_of`]).
    pub fn resumable(&self, start: NodeKey) -> Resumable {
        let n = self.set.nodes.len();
        let mut run = Resumable {
            dist: vec![UNREACHED; n],
            prev: vec![u32::MAX; n],
            settled_at: vec![u32::MAX; n],
            heap: BinaryHeap::new(),
            settled: 0,
            started: false,
        };
        if let Some(s) = self.set.get(start) {
            run.started = true;
            run.dist[s as usize] = 0.0;
            run.heap.push(std::cmp::Reverse(heap_key(0.0, self.rank[s as usize], s)));
        }
        run
    }

    /// The node of `interest` that [`Self::dijkstra_until`] from `run`'s start finds, and its
    /// distance: the earliest settled so far, else the run goes on until one settles; when none
    /// is reachable, the one first in tie order (at [`UNREACHED`]). `neighbours` must describe
    /// the graph the run began on. Equal to a fresh stopped search for every query, in any
    /// order of queries, at the cost of one search that goes as far as the farthest query.
    pub fn first_of<'a, F>(
        &self,
        run: &mut Resumable,
        interest: &HashSet<NodeKey>,
        mut neighbours: F,
    ) -> Option<(NodeKey, f64)>
    where
        F: FnMut(NodeKey) -> Option<&'a [NodeKey]>,
    {
        if !run.started {
            return None;
        }
        let (set, nodes, rank) = (&*self.set, &self.set.nodes, &self.rank);
        let earliest = interest
            .iter()
            .filter_map(|&k| set.get(k))
            .filter(|&i| run.settled_at[i as usize] != u32::MAX)
            .min_by_key(|&i| run.settled_at[i as usize]);
        if let Some(i) = earliest {
            return Some((nodes[i as usize], run.dist[i as usize]));
        }
        while let Some((i, d)) = self.settle_next(run) {
            let u = nodes[i as usize];
            // Relaxed before returning, so that the run resumes exactly where a search that
            // did not stop here would be.
            self.relax(run, i, d, &mut neighbours);
            if interest.contains(&u) {
                return Some((u, d));
            }
        }
        interest
            .iter()
            .filter_map(|&k| set.get(k))
            .min_by_key(|&i| rank[i as usize])
            .map(|i| (nodes[i as usize], UNREACHED))
    }

    /// Dijkstra from `start` until it settles a node of `interest` (returned in `found`); see
    /// [`dijkstra_until`].
    pub fn dijkstra_until<'a, F>(
        &self,
        start: NodeKey,
        interest: &HashSet<NodeKey>,
        mut neighbours: F,
    ) -> DijkstraResult
    where
        F: FnMut(NodeKey) -> Option<&'a [NodeKey]>,
    {
        let nodes = &self.set.nodes;
        self.run_until(
            start,
            interest,
            |i| interest.contains(&nodes[i as usize]),
            |run, i, d| self.relax(run, i, d, &mut neighbours),
        )
    }

    /// The search of [`Self::dijkstra_until`]: `hit(i)` says whether node `i` is of `interest`,
    /// and `relax` relaxes a settled node's edges.
    fn run_until(
        &self,
        start: NodeKey,
        interest: &HashSet<NodeKey>,
        hit: impl Fn(u32) -> bool,
        mut relax: impl FnMut(&mut Resumable, u32, f64),
    ) -> DijkstraResult {
        let mut run = self.resumable(start);
        let mut found = None;
        if run.started {
            while let Some((i, d)) = self.settle_next(&mut run) {
                if hit(i) {
                    found = Some(self.set.nodes[i as usize]);
                    break;
                }
                relax(&mut run, i, d);
            }
            if found.is_none() && !interest.is_empty() {
                found = (0..self.set.nodes.len())
                    .filter(|&i| run.settled_at[i] == u32::MAX && interest.contains(&self.set.nodes[i]))
                    .min_by_key(|&i| self.rank[i])
                    .map(|i| self.set.nodes[i]);
            }
        }
        DijkstraResult { set: self.set.clone(), dist: run.dist, prev: run.prev, found }
    }

    /// Pops the run's next node to settle (skipping stale heap entries) and settles it: its
    /// index and distance, or `None` when the run is exhausted.
    fn settle_next(&self, run: &mut Resumable) -> Option<(u32, f64)> {
        while let Some(std::cmp::Reverse(key)) = run.heap.pop() {
            let (d, i) = (f64::from_bits((key >> 64) as u64), key as u32);
            let iu = i as usize;
            if run.settled_at[iu] != u32::MAX || d > run.dist[iu] {
                continue;
            }
            run.settled_at[iu] = run.settled;
            run.settled += 1;
            return Some((i, d));
        }
        None
    }

    /// Relaxes the edges of settled node `i` (at distance `d`), costs rounded to 0.01 m.
    fn relax<'a, F>(&self, run: &mut Resumable, i: u32, d: f64, neighbours: &mut F)
    where
        F: FnMut(NodeKey) -> Option<&'a [NodeKey]>,
    {
        let u = self.set.nodes[i as usize];
        let Some(nbrs) = neighbours(u) else { return };
        for &v in nbrs {
            if let Some(j) = self.set.get(v) {
                self.relax_edge(run, i, d, j, || rounded_edge_len(u, v));
            }
        }
    }

    /// Relaxes the edge from settled node `i` (at distance `d`) to node `j`, whose length
    /// `len` gives (asked only when `j` is not settled yet).
    #[inline(always)]
    fn relax_edge(&self, run: &mut Resumable, i: u32, d: f64, j: u32, len: impl FnOnce() -> f64) {
        let ju = j as usize;
        if run.settled_at[ju] != u32::MAX {
            return;
        }
        let alt = d + len();
        if alt < run.dist[ju] {
            run.dist[ju] = alt;
            run.prev[ju] = i;
            debug_assert!(alt >= 0.0);
            run.heap.push(std::cmp::Reverse(heap_key(alt, self.rank[ju], j)));
        }
    }
}

/// A heap entry of a Dijkstra run: distance `d` (non-negative), tie rank and node index as one
/// integer that orders as the triple (distance bits, rank, index) does, compared in one step
/// instead of field by field.
#[inline(always)]
fn heap_key(d: f64, rank: u32, i: u32) -> u128 {
    ((d.to_bits() as u128) << 64) | ((rank as u128) << 32) | i as u128
}

/// A [`SearchSpace`] over one graph that lays each node's edges out by node index the first
/// time a search settles the node, for many searches over that graph: later searches read
/// contiguous index arrays instead of looking the node up in the graph's map (the greedy
/// planner's searches over a large combined graph), and a single search costs what it did.
/// Its searches equal [`SearchSpace::dijkstra_until`] with its `neighbours`, bit for bit: the
/// same edges in the same order, with the same rounded lengths.
pub struct GraphSpace<F> {
    space: SearchSpace,
    neighbours: F,
    /// Node `i`'s edges, once laid out, are `to[s..s + n]` with `(s, n) = edges[i]` (the
    /// neighbours in the node set, in the order the graph lists them), their rounded lengths
    /// in `len`; `s` is `u32::MAX` until then.
    edges: Vec<(u32, u32)>,
    to: Vec<u32>,
    len: Vec<f64>,
}

impl<'a, F> GraphSpace<F>
where
    F: FnMut(NodeKey) -> Option<&'a [NodeKey]>,
{
    pub fn new(nodes: &[NodeKey], ties: TieBreak, neighbours: F) -> Self {
        let space = SearchSpace::new(nodes, ties);
        let edges = vec![(u32::MAX, 0); nodes.len()];
        GraphSpace { space, neighbours, edges, to: Vec::new(), len: Vec::new() }
    }

    /// The nodes, in the order the space was built with.
    pub fn nodes(&self) -> &[NodeKey] {
        self.space.nodes()
    }

    /// [`SearchSpace::dijkstra_until`] over the space's graph.
    pub fn dijkstra_until(&mut self, start: NodeKey, interest: &HashSet<NodeKey>) -> DijkstraResult {
        let GraphSpace { space, neighbours, edges, to, len } = self;
        let space: &SearchSpace = space;
        let set = &*space.set;
        let relax = |run: &mut Resumable, i: u32, d: f64| {
            let iu = i as usize;
            if edges[iu].0 == u32::MAX {
                let u = set.nodes[iu];
                let s = to.len();
                for &v in neighbours(u).unwrap_or(&[]) {
                    if let Some(j) = set.get(v) {
                        to.push(j);
                        len.push(rounded_edge_len(u, v));
                    }
                }
                let n = to.len() - s;
                edges[iu] = (u32::try_from(s).expect("fewer than 2^32 edges"), n as u32);
            }
            let (s, n) = (edges[iu].0 as usize, edges[iu].1 as usize);
            for (&j, &w) in to[s..s + n].iter().zip(&len[s..s + n]) {
                space.relax_edge(run, i, d, j, || w);
            }
        };
        // One node of interest (the planners' targets) is one comparison per settled node.
        if interest.len() == 1 {
            let t = interest.iter().find_map(|&k| set.get(k)).unwrap_or(u32::MAX);
            return space.run_until(start, interest, |i| i == t, relax);
        }
        let mut wanted = vec![false; set.nodes.len()];
        for &k in interest {
            if let Some(i) = set.get(k) {
                wanted[i as usize] = true;
            }
        }
        space.run_until(start, interest, |i| wanted[i as usize], relax)
    }
}

/// How Dijkstra breaks ties between equal distances. The reference selects the minimum by a
/// linear scan over a Python set built by adding the nodes in node order, so among equal
/// distances the node that comes first in the set's iteration order wins; that order is the
/// slot order of CPython's hash table, a deterministic function of the tuple hashes of the
/// coordinates and of the insertion order. `PythonSet` emulates it ([`python_set_slots`]);
/// `NodeOrder` and `ReverseNodeOrder` are simpler deterministic orders (the planners use
/// `NodeOrder`; `ReverseNodeOrder` is kept to show that a decision hinges on a tie).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TieBreak {
    #[default]
    PythonSet,
    NodeOrder,
    ReverseNodeOrder,
}

/// CPython's `hash(float(v))` for an integral value (node coordinates in metres are multiples
/// of 4, far below the 2^61 − 1 modulus); −1 is reserved and becomes −2.
#[inline]
fn py_hash_integral(v: i64) -> u64 {
    (if v == -1 { -2 } else { v }) as u64
}

/// CPython's (3.8+, 64-bit) `hash((x, y))` of a node's coordinate tuple (xxHash-based tuple hash).
pub fn py_tuple_hash(k: NodeKey) -> u64 {
    const P1: u64 = 11400714785074694791;
    const P2: u64 = 14029467366897019727;
    const P5: u64 = 2870177450012600261;
    let (x, y) = node_coords(k);
    let mut acc = P5;
    for lane in [py_hash_integral(x as i64), py_hash_integral(y as i64)] {
        acc = acc.wrapping_add(lane.wrapping_mul(P2));
        acc = acc.rotate_left(31);
        acc = acc.wrapping_mul(P1);
    }
    acc = acc.wrapping_add(2 ^ (P5 ^ 3527539));
    if acc == u64::MAX {
        1546275796
    } else {
        acc
    }
}

/// Slot of each key in the hash table of a CPython set built by `add`ing `keys` in order (no
/// removals; keys distinct): 8 slots to start with, probing 10 consecutive slots (when they fit)
/// before a perturbed jump `i = 5i + 1 + perturb`, `perturb >>= 5`, and a resize to the
/// smallest power of two above 4 × used once 5 × fill ≥ 3 × mask. Iterating the set visits
/// the keys in ascending slot order; removing keys leaves the others in place.
pub fn python_set_slots(keys: &[NodeKey]) -> Vec<usize> {
    const LINEAR_PROBES: usize = 9;
    const PERTURB_SHIFT: u32 = 5;
    let hashes: Vec<u64> = keys.iter().map(|&k| py_tuple_hash(k)).collect();
    fn place(table: &mut [Option<u32>], h: u64, e: u32) {
        let mask = table.len() - 1;
        let mut perturb = h;
        let mut i = (h as usize) & mask;
        loop {
            let probes = if i + LINEAR_PROBES <= mask { LINEAR_PROBES } else { 0 };
            for j in i..=i + probes {
                if table[j].is_none() {
                    table[j] = Some(e);
                    return;
                }
            }
            perturb >>= PERTURB_SHIFT;
            i = (i.wrapping_mul(5).wrapping_add(1).wrapping_add(perturb as usize)) & mask;
        }
    }
    let mut table: Vec<Option<u32>> = vec![None; 8];
    for (e, &h) in hashes.iter().enumerate() {
        place(&mut table, h, e as u32);
        let used = e + 1;
        let mask = table.len() - 1;
        if used * 5 >= mask * 3 {
            let minused = if used > 50000 { used * 2 } else { used * 4 };
            let mut size = 8;
            while size <= minused {
                size <<= 1;
            }
            let old = std::mem::replace(&mut table, vec![None; size]);
            for o in old.into_iter().flatten() {
                place(&mut table, hashes[o as usize], o);
            }
        }
    }
    let mut slots = vec![0; keys.len()];
    for (s, e) in table.iter().enumerate() {
        if let Some(e) = e {
            slots[*e as usize] = s;
        }
    }
    slots
}

/// Dijkstra over `nodes` (in the caller's order, used for tie-breaks) from `start`.
pub fn dijkstra<'a, F>(nodes: &[NodeKey], start: NodeKey, neighbours: F) -> DijkstraResult
where
    F: FnMut(NodeKey) -> Option<&'a [NodeKey]>,
{
    dijkstra_until(nodes, start, &HashSet::default(), TieBreak::NodeOrder, neighbours)
}

/// Dijkstra over `nodes` from `start` with the given tie-breaking (`nodes` in node order, the
/// order in which the reference builds its set).
pub fn dijkstra_ties<'a, F>(nodes: &[NodeKey], start: NodeKey, ties: TieBreak, neighbours: F) -> DijkstraResult
where
    F: FnMut(NodeKey) -> Option<&'a [NodeKey]>,
{
    dijkstra_until(nodes, start, &HashSet::default(), ties, neighbours)
}

/// Dijkstra that stops when it settles a node of `interest` (returned in `found`). When the
/// interest points are unreachable, the reference goes on popping the unreached nodes (all at
/// 1e8) in tie order, so the first unreached interest point in tie order is returned. For
/// several searches over one node set, build its [`SearchSpace`] once.
pub fn dijkstra_until<'a, F>(
    nodes: &[NodeKey],
    start: NodeKey,
    interest: &HashSet<NodeKey>,
    ties: TieBreak,
    neighbours: F,
) -> DijkstraResult
where
    F: FnMut(NodeKey) -> Option<&'a [NodeKey]>,
{
    SearchSpace::new(nodes, ties).dijkstra_until(start, interest, neighbours)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A node set spread over a huge box (hash index) and a compact one (dense table) give the
    /// same searches; lengths of far edges are computed, near ones come from the table.
    #[test]
    fn dense_and_sparse_node_sets_search_alike() {
        let mut nodes: Vec<NodeKey> = (0..12).flat_map(|x| (0..9).map(move |y| (x, y))).collect();
        let adj: HashMap<NodeKey, Vec<NodeKey>> = nodes
            .iter()
            .map(|&(x, y)| {
                let nb = nodes
                    .iter()
                    .copied()
                    .filter(|&(a, b)| (a - x).abs() <= 2 && (b - y).abs() <= 2 && (x * 7 + y * 3 + a + b) % 5 != 0)
                    .collect();
                ((x, y), nb)
            })
            .collect();
        let nb = |k: NodeKey| adj.get(&k).map(|v| v.as_slice());
        let dense = SearchSpace::new(&nodes, TieBreak::NodeOrder);
        assert!(!dense.set.dense.is_empty());
        let a = dense.dijkstra_until((0, 0), &HashSet::default(), nb);
        nodes.push((i32::MAX, i32::MIN));
        let sparse = SearchSpace::new(&nodes, TieBreak::NodeOrder);
        assert!(sparse.set.dense.is_empty());
        let b = sparse.dijkstra_until((0, 0), &HashSet::default(), nb);
        let mut reached = 0;
        for &k in &nodes[..nodes.len() - 1] {
            assert_eq!(a.dist_to(k).to_bits(), b.dist_to(k).to_bits(), "{k:?}");
            assert_eq!(a.path_to(k), b.path_to(k));
            reached += (a.dist_to(k) < UNREACHED) as usize;
        }
        assert!(reached > 100);
        assert_eq!(b.dist_to((i32::MAX, i32::MIN)), UNREACHED);
        assert_eq!(a.dist_to((i32::MAX, i32::MIN)), UNREACHED, "not in the dense set");
        for (p, q) in [((0, 0), (2, -1)), ((3, 3), (1, 5)), ((0, 0), (7, 1))] {
            assert_eq!(rounded_edge_len(p, q), round2(edge_len(p, q)));
        }
    }

    /// A random `w × h` lattice graph: every node joined to itself, and nodes up to two steps
    /// apart along each axis joined both ways with a random probability (many equal-length
    /// routes, and parts cut off).
    fn random_lattice(rng: &mut impl rand::Rng) -> (i32, i32, Vec<NodeKey>, HashMap<NodeKey, Vec<NodeKey>>) {
        use rand::RngExt;
        let (w, h) = (rng.random_range(3..14), rng.random_range(3..14));
        let nodes: Vec<NodeKey> = (0..w).flat_map(|x| (0..h).map(move |y| (x, y))).collect();
        let keep = rng.random_range(0.2..0.9);
        let mut adj: HashMap<NodeKey, Vec<NodeKey>> = nodes.iter().map(|&k| (k, vec![k])).collect();
        for &a in &nodes {
            for &b in &nodes {
                if a < b && (a.0 - b.0).abs() <= 2 && (a.1 - b.1).abs() <= 2 && rng.random_range(0.0..1.0) < keep {
                    adj.get_mut(&a).unwrap().push(b);
                    adj.get_mut(&b).unwrap().push(a);
                }
            }
        }
        (w, h, nodes, adj)
    }

    /// A resumable run answers every query of a sequence as a fresh search stopped at the
    /// query's set would, for every tie order (random lattice graphs with equal-length routes,
    /// unreachable parts and sets partly outside the node set).
    #[test]
    fn a_resumed_run_answers_as_the_stopped_search() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let (mut checked, mut fallbacks) = (0, 0);
        for _ in 0..40 {
            let (w, h, nodes, adj) = random_lattice(&mut rng);
            let nb = |k: NodeKey| adj.get(&k).map(|v| v.as_slice());
            for ties in [TieBreak::PythonSet, TieBreak::NodeOrder, TieBreak::ReverseNodeOrder] {
                let space = SearchSpace::new(&nodes, ties);
                for _ in 0..3 {
                    let start = nodes[rng.random_range(0..nodes.len())];
                    let mut run = space.resumable(start);
                    for _ in 0..5 {
                        let interest: HashSet<NodeKey> = (0..rng.random_range(1..6))
                            .map(|_| (rng.random_range(-1..w + 1), rng.random_range(0..h)))
                            .collect();
                        let stopped = space.dijkstra_until(start, &interest, nb);
                        let want = stopped.found.map(|k| (k, stopped.dist_to(k)));
                        let got = space.first_of(&mut run, &interest, nb);
                        assert_eq!(
                            got.map(|(k, d)| (k, d.to_bits())),
                            want.map(|(k, d)| (k, d.to_bits())),
                            "{ties:?} {start:?} {interest:?}"
                        );
                        checked += 1;
                        fallbacks += want.is_some_and(|(_, d)| d >= UNREACHED) as usize;
                    }
                }
            }
        }
        assert!(checked > 1500 && fallbacks > 5, "{checked} queries, {fallbacks} unreachable");
    }

    /// Searches over laid-out edges equal the searches over the graph's neighbour lists, bit
    /// for bit (distances, paths, the node found), for every tie order: random lattice graphs
    /// with equal-length routes, self-loops, unreachable parts, neighbours and interest sets
    /// partly outside the node set.
    #[test]
    fn a_graph_space_searches_as_the_neighbour_lists_do() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
        let (mut checked, mut unreached) = (0, 0);
        for _ in 0..40 {
            let (w, h, nodes, mut adj) = random_lattice(&mut rng);
            // An edge to a node outside the set, and a node without a neighbour list.
            adj.get_mut(&(0, 0)).unwrap().push((-1, 0));
            adj.remove(&(w - 1, h - 1));
            let nb = |k: NodeKey| adj.get(&k).map(|v| v.as_slice());
            for ties in [TieBreak::PythonSet, TieBreak::NodeOrder, TieBreak::ReverseNodeOrder] {
                let space = SearchSpace::new(&nodes, ties);
                // Searches in a row: later ones read the edges earlier ones laid out.
                let mut graph = GraphSpace::new(&nodes, ties, nb);
                assert_eq!(graph.nodes(), space.nodes());
                for _ in 0..8 {
                    let start = (rng.random_range(-1..w), rng.random_range(0..h));
                    let interest: HashSet<NodeKey> = (0..rng.random_range(0..4))
                        .map(|_| (rng.random_range(-1..w + 1), rng.random_range(0..h)))
                        .collect();
                    let want = space.dijkstra_until(start, &interest, nb);
                    let got = graph.dijkstra_until(start, &interest);
                    assert_eq!(got.found, want.found, "{ties:?} {start:?} {interest:?}");
                    for &k in &nodes {
                        assert_eq!(got.dist_to(k).to_bits(), want.dist_to(k).to_bits(), "{ties:?} {start:?} {k:?}");
                        assert_eq!(got.path_to(k), want.path_to(k), "{ties:?} {start:?} {k:?}");
                        unreached += (want.dist_to(k) >= UNREACHED) as usize;
                    }
                    checked += 1;
                }
            }
        }
        assert!(checked == 960 && unreached > 500, "{checked} searches, {unreached} unreached nodes");
    }
}
