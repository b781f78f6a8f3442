use super::lattice::NodeKey;
use rustc_hash::FxHashMap as HashMap;

/// A node's neighbour set (always containing the node itself) with the reference's 5×5 flag
/// matrix: 1 = edge known, −1 = not. The flags matter for add-only passes, which skip offsets
/// already flagged, and are *not* reset when a neighbour is deleted (as in the reference).
#[derive(Clone, Debug)]
pub struct EdgeSet {
    pub neighbors: Vec<NodeKey>,
    matrix: [i8; 25],
}

impl EdgeSet {
    pub fn new(k: NodeKey) -> Self {
        let mut matrix = [-1i8; 25];
        matrix[12] = 1;
        EdgeSet { neighbors: vec![k], matrix }
    }

    fn add(&mut self, idx: usize, nb: NodeKey) {
        self.matrix[idx] = 1;
        if !self.neighbors.contains(&nb) {
            self.neighbors.push(nb);
        }
    }

    fn remove(&mut self, idx: usize, nb: NodeKey) {
        if let Some(i) = self.neighbors.iter().position(|&x| x == nb) {
            self.matrix[idx] = -1;
            self.neighbors.swap_remove(i);
        }
    }

    /// Drops `nb` from the set without touching the flags (node deletion).
    pub fn unlink(&mut self, nb: NodeKey) {
        if let Some(i) = self.neighbors.iter().position(|&x| x == nb) {
            self.neighbors.swap_remove(i);
        }
    }
}

/// The two kinds of edge pass of the reference.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EdgePass {
    /// Only offsets still flagged −1 are tried; a clear line adds the edge both ways.
    AddOnly,
    /// Every offset: a clear forward line adds the edge both ways; blocked both ways removes it
    /// both ways; blocked one way only leaves it unchanged.
    AddRemove,
}

/// One pass over the 24 lattice offsets of `k` (i over x, j over y, as the reference).
/// `edges` selects the edge set of a node, `eligible` filters neighbours, `clear(a, b)` is the
/// line-of-sight test from a to b.
pub fn edge_pass<N>(
    nodes: &mut HashMap<NodeKey, N>,
    edges: impl Fn(&mut N) -> &mut EdgeSet,
    k: NodeKey,
    pass: EdgePass,
    eligible: impl Fn(&N) -> bool,
    clear: impl Fn(NodeKey, NodeKey) -> bool,
) {
    // `k`'s flags as the pass starts: offset `idx` changes only `k`'s flag `idx` (and the
    // neighbour's), so each offset reads what it would read from the node itself.
    let flags = edges(nodes.get_mut(&k).unwrap()).matrix;
    for i in 0..5i32 {
        for j in 0..5i32 {
            if i == 2 && j == 2 {
                continue;
            }
            let idx = (i * 5 + j) as usize;
            let ridx = ((4 - i) * 5 + (4 - j)) as usize;
            if pass == EdgePass::AddOnly && flags[idx] != -1 {
                continue;
            }
            let nb = (k.0 + i - 2, k.1 + j - 2);
            match nodes.get(&nb) {
                Some(n) if eligible(n) => {}
                _ => continue,
            }
            if clear(k, nb) {
                edges(nodes.get_mut(&k).unwrap()).add(idx, nb);
                edges(nodes.get_mut(&nb).unwrap()).add(ridx, k);
            } else if pass == EdgePass::AddRemove && !clear(nb, k) {
                edges(nodes.get_mut(&k).unwrap()).remove(idx, nb);
                edges(nodes.get_mut(&nb).unwrap()).remove(ridx, k);
            }
        }
    }
}
