//! The reference's graph searches, with proper heaps. `ucs_path` reproduces its "A*" exactly
//! (uniform cost, heap keyed by (g at discovery, x, y), no re-push on improvement, closed
//! nodes never re-expanded); `dijkstra` relaxes with costs rounded to 0.01 m as the reference
//! does. Ties between equal distances are broken by the caller's node order (the reference
//! uses Python set order there, which is not reproducible).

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

#[derive(PartialEq)]
struct MinItem(f64, NodeKey);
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

/// Distances and predecessors of a Dijkstra run.
#[derive(Clone, Debug, Default)]
pub struct DijkstraResult {
    pub dist: HashMap<NodeKey, f64>,
    pub prev: HashMap<NodeKey, NodeKey>,
    /// The interest point popped first (`dijkstra_until`), if any.
    pub found: Option<NodeKey>,
}

impl DijkstraResult {
    pub fn dist_to(&self, k: NodeKey) -> f64 {
        self.dist.get(&k).copied().unwrap_or(UNREACHED)
    }

    /// The tree path to `end` without its first node, as the reference returns it ([] when
    /// `end` is not in the graph or unreached).
    pub fn path_to(&self, end: NodeKey) -> Vec<NodeKey> {
        if !self.dist.contains_key(&end) {
            return Vec::new();
        }
        let mut path = vec![end];
        let mut cur = end;
        while let Some(&p) = self.prev.get(&cur) {
            path.push(p);
            cur = p;
        }
        path.reverse();
        path.remove(0);
        path
    }
}

/// How Dijkstra breaks ties between equal distances. The reference breaks them by Python set
/// iteration order, which depends on hash-table history and is not reproduced; `NodeOrder` is
/// the default, `ReverseNodeOrder` exists to show that a divergence from the reference is a tie.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TieBreak {
    #[default]
    NodeOrder,
    ReverseNodeOrder,
}

/// Dijkstra over `nodes` (in the caller's order, used for tie-breaks) from `start`.
pub fn dijkstra<'a, F>(nodes: &[NodeKey], start: NodeKey, neighbours: F) -> DijkstraResult
where
    F: FnMut(NodeKey) -> Option<&'a [NodeKey]>,
{
    dijkstra_until(nodes, start, &HashSet::default(), TieBreak::NodeOrder, neighbours)
}

/// Dijkstra that stops when it settles a node of `interest` (returned in `found`). When the
/// interest points are unreachable, the first of them in `nodes` order is returned, as the
/// reference returns some unreached one.
pub fn dijkstra_until<'a, F>(
    nodes: &[NodeKey],
    start: NodeKey,
    interest: &HashSet<NodeKey>,
    ties: TieBreak,
    mut neighbours: F,
) -> DijkstraResult
where
    F: FnMut(NodeKey) -> Option<&'a [NodeKey]>,
{
    let rank = |i: usize| if ties == TieBreak::ReverseNodeOrder { nodes.len() - 1 - i } else { i };
    let order: HashMap<NodeKey, usize> = nodes.iter().enumerate().map(|(i, &k)| (k, rank(i))).collect();
    let mut res = DijkstraResult::default();
    for &k in nodes {
        res.dist.insert(k, UNREACHED);
    }
    if !order.contains_key(&start) {
        return res;
    }
    res.dist.insert(start, 0.0);
    let mut settled: HashSet<NodeKey> = HashSet::default();
    // (dist, order index) min-heap.
    let mut heap: BinaryHeap<std::cmp::Reverse<(OrdF64, usize)>> = BinaryHeap::new();
    heap.push(std::cmp::Reverse((OrdF64(0.0), order[&start])));
    while let Some(std::cmp::Reverse((OrdF64(d), i))) = heap.pop() {
        let u = nodes[rank(i)];
        if settled.contains(&u) || d > res.dist[&u] {
            continue;
        }
        settled.insert(u);
        if interest.contains(&u) {
            res.found = Some(u);
            return res;
        }
        if let Some(nbrs) = neighbours(u) {
            for &v in nbrs {
                if settled.contains(&v) || !order.contains_key(&v) {
                    continue;
                }
                let alt = d + round2(edge_len(u, v));
                if alt < res.dist[&v] {
                    res.dist.insert(v, alt);
                    res.prev.insert(v, u);
                    heap.push(std::cmp::Reverse((OrdF64(alt), order[&v])));
                }
            }
        }
    }
    if !interest.is_empty() {
        res.found = nodes.iter().copied().find(|k| interest.contains(k) && !settled.contains(k));
    }
    res
}

#[derive(Clone, Copy, PartialEq, Debug)]
struct OrdF64(f64);
impl Eq for OrdF64 {}
impl PartialOrd for OrdF64 {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for OrdF64 {
    fn cmp(&self, o: &Self) -> Ordering {
        self.0.total_cmp(&o.0)
    }
}
