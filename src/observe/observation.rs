use serde::{Deserialize, Serialize};

/// Number of node features in both feature matrices.
pub const FEATURE_DIM: usize = 9;

/// One agent's observation, exactly the network input of the reference (unpadded).
///
/// Index conventions: every index refers to `nodes`. Masks are stored as adjacency lists of
/// the zeros (0 = attention allowed), as the fixtures do.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Observation {
    /// World coordinates of the combined-graph nodes, in node order.
    pub nodes: Vec<[f64; 2]>,
    /// Combined-graph features, n×9.
    pub node_inputs: Vec<[f32; FEATURE_DIM]>,
    /// Current ("navi") graph features, n×9.
    pub navi_node_inputs: Vec<[f32; FEATURE_DIM]>,
    /// For each node i, ascending j with edge_mask[i][j] == 0 (contains i).
    pub edge_adj: Vec<Vec<u32>>,
    /// For each node i, ascending j with navi_edge_mask[i][j] == 0.
    pub navi_adj: Vec<Vec<u32>>,
    /// Index of the agent's node.
    pub current_index: usize,
    /// Ascending indices j with edge_mask[current_index][j] == 0 (includes current_index).
    pub current_edge: Vec<usize>,
    /// One entry per current_edge slot: 1 at the slot of current_index, else 0.
    pub edge_padding_mask: Vec<u8>,
    /// The option (0/1) fed to the network.
    pub prev_option: u8,
}

impl Observation {
    pub fn n_nodes(&self) -> usize {
        self.nodes.len()
    }
}
