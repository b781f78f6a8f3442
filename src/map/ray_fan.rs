//! A fan of reference rays from one cell, merged into a prefix tree.
//!
//! The reference sensor and the belief-mask shadows walk 720 rays of the same length from an
//! agent's cell ([`RayWalk`]). Near the cell those rays run through the same cells: a walk
//! depends only on the offsets from its start, so the fan is built once per range as a tree
//! of cell offsets (a child is the next cell of at least one ray) and a pass visits each
//! tree node once instead of each ray's cells. Whether a ray goes on past a cell depends only
//! on the cells before it, so rays that share a prefix stop at the same place, and a pass
//! over the tree touches exactly the cells the ray-by-ray walks touch.

use super::{round_half_even, RayWalk};
use std::collections::HashMap;
use std::sync::{Mutex, OnceLock};

/// Longest range (cells) for which a fan is built (about 720 · range nodes at most); longer
/// rays are walked one by one.
pub const MAX_FAN_RANGE: i64 = 1024;

/// The tree of one range's rays, in preorder.
#[derive(Debug)]
pub struct RayFan {
    /// Per ray: the end cell's offset at the origin (0, 0).
    ends: Vec<(i64, i64)>,
    /// Rays whose end offset may differ at another origin (a coordinate within 1e-6 of a
    /// rounding tie): a pass checks them first and falls back to the walks if one differs.
    fragile: Vec<usize>,
    /// Per node: offset from the start cell, depth (root 0), the index after its subtree,
    /// and whether some ray goes on past it (a cell where every ray ends is never written).
    pub(crate) dx: Vec<i32>,
    pub(crate) dy: Vec<i32>,
    pub(crate) depth: Vec<u32>,
    pub(crate) skip: Vec<u32>,
    pub(crate) through: Vec<bool>,
}

impl RayFan {
    /// The fan of the rays along `dirs` (cos, sin) of `range` cells: ray `i` ends at
    /// `round_half_even(x0 + cos·range)`, as the reference computes it.
    pub fn build(dirs: &[(f64, f64)], range: i64) -> Self {
        let r = range as f64;
        let ends: Vec<(i64, i64)> =
            dirs.iter().map(|&(c, s)| (round_half_even(c * r) as i64, round_half_even(s * r) as i64)).collect();
        let near_tie = |v: f64| ((v - v.floor()) - 0.5).abs() < 1e-6;
        let fragile =
            dirs.iter().enumerate().filter(|(_, &(c, s))| near_tie(c * r) || near_tie(s * r)).map(|(i, _)| i).collect();
        // Children per node (offsets relative to the start), in the order rays first add them.
        let mut offset: Vec<(i32, i32)> = vec![(0, 0)];
        let mut children: Vec<Vec<u32>> = vec![Vec::new()];
        let mut through = vec![false];
        let mut index: HashMap<(u32, i32, i32), u32> = HashMap::new();
        let side = (2 * range + 1) as usize;
        for &(ex, ey) in &ends {
            let mut node = 0u32;
            let mut walk = RayWalk::new(range, range, range + ex, range + ey, side, side);
            walk.next(); // the start cell: the root
            for (x, y, _) in walk {
                through[node as usize] = true;
                let key = (node, (x - range) as i32, (y - range) as i32);
                node = *index.entry(key).or_insert_with(|| {
                    offset.push((key.1, key.2));
                    children.push(Vec::new());
                    through.push(false);
                    let id = (offset.len() - 1) as u32;
                    children[node as usize].push(id);
                    id
                });
            }
        }
        // Preorder with subtree ends.
        let n = offset.len();
        let mut fan = RayFan {
            ends,
            fragile,
            dx: Vec::with_capacity(n),
            dy: Vec::with_capacity(n),
            depth: Vec::with_capacity(n),
            skip: vec![0; n],
            through: Vec::with_capacity(n),
        };
        // (node, depth, preorder index once entered)
        let mut stack: Vec<(u32, u32, Option<usize>)> = vec![(0, 0, None)];
        while let Some((node, depth, entered)) = stack.pop() {
            if let Some(at) = entered {
                fan.skip[at] = fan.dx.len() as u32;
                continue;
            }
            let at = fan.dx.len();
            let (x, y) = offset[node as usize];
            fan.dx.push(x);
            fan.dy.push(y);
            fan.depth.push(depth);
            fan.through.push(through[node as usize]);
            stack.push((node, depth, Some(at)));
            for &c in children[node as usize].iter().rev() {
                stack.push((c, depth + 1, None));
            }
        }
        fan
    }

    /// A pass from `(x0, y0)` over a `width` × `height` grid: every node whose cell is on the
    /// grid, in preorder, as `visit(node, cell index)`; `visit` returns whether the rays go on
    /// past the cell (false: its subtree is skipped). A cell off the grid ends its rays, as it
    /// ends a [`RayWalk`].
    #[inline(always)]
    pub fn pass(&self, (x0, y0): (i64, i64), width: usize, height: usize, mut visit: impl FnMut(usize, usize) -> bool) {
        let (w, h) = (width as i64, height as i64);
        let mut i = 0;
        while i < self.len() {
            let (x, y) = (x0 + self.dx[i] as i64, y0 + self.dy[i] as i64);
            let on = x >= 0 && y >= 0 && x < w && y < h;
            i = if on && visit(i, y as usize * width + x as usize) { i + 1 } else { self.skip[i] as usize };
        }
    }

    /// Number of tree nodes (cells a pass visits at most).
    pub fn len(&self) -> usize {
        self.dx.len()
    }

    pub fn is_empty(&self) -> bool {
        self.dx.is_empty()
    }

    /// Whether a pass from `(x0, y0)` walks the same rays as at the origin: every ray's end
    /// offset is the same there (only rays near a rounding tie can differ).
    pub fn valid_at(&self, dirs: &[(f64, f64)], range: i64, x0: i64, y0: i64) -> bool {
        if x0.abs() > 1 << 20 || y0.abs() > 1 << 20 {
            return false;
        }
        let r = range as f64;
        self.fragile.iter().all(|&i| {
            let (c, s) = dirs[i];
            let x1 = round_half_even(x0 as f64 + c * r) as i64;
            let y1 = round_half_even(y0 as f64 + s * r) as i64;
            (x1 - x0, y1 - y0) == self.ends[i]
        })
    }
}

/// The fan of `range` cells along `dirs`, built on first use and kept (one per range; `key`
/// names the direction set). `None` beyond [`MAX_FAN_RANGE`].
pub fn ray_fan(key: &'static str, dirs: &[(f64, f64)], range: i64) -> Option<&'static RayFan> {
    if !(0..=MAX_FAN_RANGE).contains(&range) {
        return None;
    }
    static FANS: OnceLock<Mutex<HashMap<(&'static str, i64), &'static RayFan>>> = OnceLock::new();
    let mut fans = FANS.get_or_init(Default::default).lock().unwrap_or_else(|e| e.into_inner());
    Some(*fans.entry((key, range)).or_insert_with(|| Box::leak(Box::new(RayFan::build(dirs, range)))))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dirs() -> Vec<(f64, f64)> {
        (0..720).map(|i| (i as f64 * 0.5f64.to_radians()).sin_cos()).map(|(s, c)| (c, s)).collect()
    }

    #[test]
    fn the_tree_holds_every_rays_walk_as_a_root_path() {
        let d = dirs();
        let fan = RayFan::build(&d, 50);
        // Shared prefixes: far fewer nodes than ray cells.
        let cells: i64 = fan.ends.iter().map(|&(x, y)| x.abs() + y.abs() + 1).sum();
        assert!((fan.len() as i64) < cells / 2, "{} nodes for {cells} ray cells", fan.len());
        // Every ray's cells, in order, are a chain of nodes each within its parent's subtree.
        for &(ex, ey) in &fan.ends {
            let cells: Vec<(i32, i32)> = RayWalk::new(50, 50, 50 + ex, 50 + ey, 101, 101)
                .map(|(x, y, _)| ((x - 50) as i32, (y - 50) as i32))
                .collect();
            let (mut at, mut end) = (0usize, fan.len());
            assert_eq!((fan.dx[0], fan.dy[0]), (0, 0));
            for (k, &c) in cells.iter().enumerate().skip(1) {
                let found = (at + 1..end)
                    .find(|&j| fan.depth[j] == k as u32 && (fan.dx[j], fan.dy[j]) == c)
                    .unwrap_or_else(|| panic!("ray to ({ex}, {ey}) cell {k} {c:?} missing"));
                assert!(fan.through[at], "a node a ray goes on from is marked through");
                at = found;
                end = fan.skip[found] as usize;
            }
        }
    }
}
