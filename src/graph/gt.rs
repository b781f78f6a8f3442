use super::combined::CombinedGraph;
use super::lattice::NodeKey;
use super::search::{dijkstra, ucs_path};
use crate::mapping::TeamMaps;

/// The ground-truth graph (FREE lattice points of the truth, 5×5 edges). Used only by the
/// reference's privileged scripted moves, by metrics and to place starts and targets — never
/// by the observation builder.
#[derive(Clone, Debug)]
pub struct GtGraph {
    graph: CombinedGraph,
}

impl GtGraph {
    /// Built from the privileged truth ([`TeamMaps::privileged_truth`]).
    pub fn new(maps: &TeamMaps) -> Self {
        GtGraph { graph: CombinedGraph::from_grid(maps, maps.privileged_truth()) }
    }

    pub fn contains(&self, k: NodeKey) -> bool {
        self.graph.contains(k)
    }

    pub fn len(&self) -> usize {
        self.graph.len()
    }

    pub fn is_empty(&self) -> bool {
        self.graph.is_empty()
    }

    /// Keys in node order.
    pub fn ordered(&self) -> Vec<NodeKey> {
        self.graph.ordered()
    }

    /// The 5×5 neighbour set of `k` (contains `k`).
    pub fn neighbors(&self, k: NodeKey) -> Option<&[NodeKey]> {
        self.graph.neighbors(k)
    }

    /// The reference's scripted path: its "A*" on the truth, with the Dijkstra tree as
    /// fallback (which gives [] when the goal is unreachable).
    pub fn path(&self, from: NodeKey, to: NodeKey) -> Vec<NodeKey> {
        match ucs_path(from, to, |k| self.graph.neighbors(k)) {
            Some((p, _)) => p,
            None => {
                let order = self.graph.ordered();
                dijkstra(&order, from, |k| self.graph.neighbors(k)).path_to(to)
            }
        }
    }

    /// Ground-truth distances (metres) from `from` to every node (unreached: `UNREACHED`).
    /// Edges are symmetric, so these are also the distances *to* `from`.
    pub fn distances_from(&self, from: NodeKey) -> super::search::DijkstraResult {
        let order = self.graph.ordered();
        dijkstra(&order, from, |k| self.graph.neighbors(k))
    }

    /// Shortest ground-truth distance (metres, edges rounded to 0.01), or None.
    pub fn distance(&self, from: NodeKey, to: NodeKey) -> Option<f64> {
        ucs_path(from, to, |k| self.graph.neighbors(k)).map(|(_, d)| d)
    }
}
