//! The ORION lattice graphs (orion-reference.md §4–§6): the combined graph (prior + belief),
//! the current graph (optimistic and known-free edges), the ground-truth graph, frontiers and
//! utilities, and the reference's searches.

mod approach;
mod combined;
mod current;
mod edges;
mod frontiers;
mod gt;
mod lattice;
mod quadtree;
mod search;
pub(crate) use search::NodeSet;

pub use approach::{grid_path, optimistic_passable, optimistically_reachable};
pub use combined::{disc_free, CombinedGraph, CombinedNode};
pub use current::{CurrentGraph, CurrentNode, NodeStatus};
pub use edges::{EdgePass, EdgeSet};
pub use frontiers::{global_frontiers, window_frontiers, FrontierSet};
pub use gt::GtGraph;
pub use lattice::{
    edge_clear, key_of_coords, lattice_keys, los_clear, node_cell, node_coords, segment_clear, Blocks, NodeKey, Window,
    K_SIZE, NODE_RESOLUTION,
};
pub use quadtree::QuadOrder;
pub(crate) use search::MinItem;
pub use search::{
    dijkstra, dijkstra_ties, dijkstra_until, py_tuple_hash, python_set_slots, round2, ucs_path, DijkstraResult,
    GraphSpace, Resumable, SearchSpace, TieBreak, UNREACHED,
};
