//! Merging the isolated, identical nodes of the current ("navi") graph before its encoder.
//!
//! Why this is exact: a node whose navi mask row is all 1 (an UNKNOWN node) attends uniformly
//! to every node, so its attention output is the same for all such nodes; every other part
//! of an encoder layer (LayerNorm, FF, residual) works row by row. Two isolated nodes with
//! bit-identical input features therefore stay identical through all six layers, and can be
//! computed once. Keys are the only place the multiplicity matters: the uniform mean and any
//! later all-keys softmax (the fusion layer's memory) weigh each merged row by its count.
//! On the fixture maps ~600 of ~650 nodes are UNKNOWN and share one feature row, so the
//! current-graph encoder runs on ~60 rows instead of ~650.

use std::collections::HashMap;

use super::sparse::Csr;
use crate::observe::FEATURE_DIM;

/// A graph whose isolated identical nodes are merged into one row each.
#[derive(Clone, Debug, PartialEq)]
pub struct CompressedGraph {
    /// For each compressed row, the node it was taken from (first occurrence).
    pub reps: Vec<usize>,
    /// For each node, its compressed row.
    pub class_of: Vec<u32>,
    /// How many nodes each compressed row stands for.
    pub counts: Vec<f32>,
    /// Adjacency between compressed rows; neighbour lists keep their multiplicity and
    /// `key_weights` holds `counts` for the uniform fallback.
    pub adj: Csr,
}

impl CompressedGraph {
    /// `lists` must already be validated (every index < features.len()).
    pub fn build(features: &[[f32; FEATURE_DIM]], lists: &[Vec<u32>]) -> CompressedGraph {
        let n = features.len();
        let mut reps = Vec::new();
        let mut class_of = vec![0u32; n];
        let mut counts: Vec<f32> = Vec::new();
        let mut groups: HashMap<[u32; FEATURE_DIM], u32> = HashMap::new();
        for i in 0..n {
            let class = if lists[i].is_empty() {
                let key = features[i].map(f32::to_bits);
                *groups.entry(key).or_insert_with(|| {
                    reps.push(i);
                    counts.push(0.0);
                    (reps.len() - 1) as u32
                })
            } else {
                reps.push(i);
                counts.push(0.0);
                (reps.len() - 1) as u32
            };
            class_of[i] = class;
            counts[class as usize] += 1.0;
        }
        let mut offsets = Vec::with_capacity(reps.len() + 1);
        let mut indices = Vec::new();
        offsets.push(0u32);
        for &i in &reps {
            indices.extend(lists[i].iter().map(|&j| class_of[j as usize]));
            offsets.push(indices.len() as u32);
        }
        let adj = Csr { offsets, indices, cols: reps.len(), key_weights: Some(counts.clone()) };
        CompressedGraph { reps, class_of, counts, adj }
    }

    /// Number of compressed rows.
    pub fn rows(&self) -> usize {
        self.reps.len()
    }
}
