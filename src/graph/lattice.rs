use crate::map::{codes, py_divmod, py_floordiv, round1, round_half_even, Grid, GridWalk};
use crate::mapping::BeliefMaps;

/// Lattice spacing of the node grid (metres), aligned with world (0, 0).
pub const NODE_RESOLUTION: f64 = 4.0;
/// Maximum neighbourhood size including the node itself (5×5 block).
pub const K_SIZE: usize = 25;
/// Side of the local update window (metres): 4·20 + 4·4.
pub const UPDATING_MAP_SIZE: f64 = 96.0;

/// A lattice node, addressed by its integer lattice index: world = 4 m · key.
pub type NodeKey = (i32, i32);

#[inline]
pub fn node_coords(k: NodeKey) -> (f64, f64) {
    (k.0 as f64 * NODE_RESOLUTION, k.1 as f64 * NODE_RESOLUTION)
}

/// The key of world coordinates if they lie exactly on the lattice.
pub fn key_of_coords(x: f64, y: f64) -> Option<NodeKey> {
    let (kx, ky) = ((x / NODE_RESOLUTION).round(), (y / NODE_RESOLUTION).round());
    (kx * NODE_RESOLUTION == x && ky * NODE_RESOLUTION == y).then_some((kx as i32, ky as i32))
}

#[inline]
pub fn node_cell(maps: &BeliefMaps, k: NodeKey) -> (i64, i64) {
    let (x, y) = node_coords(k);
    maps.cell_of(x, y)
}

/// Which cell codes block a line-of-sight test (the reference's four `check_*` primitives).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Blocks {
    /// `check_collision`: OCCUPIED and UNKNOWN.
    OccupiedUnknown,
    /// `check_unknown_collision`: OCCUPIED only.
    Occupied,
    /// `check_frontiers_collision`: OCCUPIED, FN, FP, UNKNOWN.
    Uncertain,
    /// `check_node_collision`: OCCUPIED and FN.
    OccupiedFalseNegative,
}

impl Blocks {
    #[cfg(test)]
    fn blocks(self, k: u8) -> bool {
        match self {
            Blocks::OccupiedUnknown => k == codes::OCCUPIED || k == codes::UNKNOWN,
            Blocks::Occupied => k == codes::OCCUPIED,
            Blocks::Uncertain => {
                k == codes::OCCUPIED || k == codes::FALSE_NEGATIVE || k == codes::FALSE_POSITIVE || k == codes::UNKNOWN
            }
            Blocks::OccupiedFalseNegative => k == codes::OCCUPIED || k == codes::FALSE_NEGATIVE,
        }
    }
}

/// True when the walk from `a` to `b` meets no blocking cell. The start cell is tested, the
/// end cell never (as in the reference), so the test is not symmetric.
///
/// The walk is [`crate::map::RayWalk`]'s (4-connected, it stops where it leaves the grid) written as one
/// loop per cell test, so that the test is not re-dispatched at every cell.
#[inline]
pub fn los_clear(grid: &Grid, a: (i64, i64), b: (i64, i64), blocks: Blocks) -> bool {
    use codes::{FALSE_NEGATIVE, FALSE_POSITIVE, OCCUPIED, UNKNOWN};
    match blocks {
        Blocks::OccupiedUnknown => walk_clear(grid, a, b, |k| k == OCCUPIED || k == UNKNOWN),
        Blocks::Occupied => walk_clear(grid, a, b, |k| k == OCCUPIED),
        Blocks::Uncertain => {
            walk_clear(grid, a, b, |k| k == OCCUPIED || k == FALSE_NEGATIVE || k == FALSE_POSITIVE || k == UNKNOWN)
        }
        Blocks::OccupiedFalseNegative => walk_clear(grid, a, b, |k| k == OCCUPIED || k == FALSE_NEGATIVE),
    }
}

#[inline(always)]
fn walk_clear(grid: &Grid, a: (i64, i64), b: (i64, i64), blocked: impl Fn(u8) -> bool) -> bool {
    let (w, h) = (grid.width as i64, grid.height as i64);
    let ((mut x, mut y), (x1, y1)) = (a, b);
    let (dx, dy) = ((x1 - x).abs(), (y1 - y).abs());
    let (dx2, dy2) = (2 * dx, 2 * dy);
    let mut err = dx - dy;
    let sx = if x1 > x { 1 } else { -1 };
    let sy = if y1 > y { 1 } else { -1 };
    let data = &grid.data[..];
    if let Some(walk) = GridWalk::new(x, y, x1, y1, grid.width, grid.height) {
        // Both ends inside: no bounds or end tests per cell; the end cell itself is not read.
        return walk.none_before_end(|idx| blocked(data[idx]));
    }
    loop {
        if x < 0 || y < 0 || x >= w || y >= h || (x == x1 && y == y1) {
            return true;
        }
        if blocked(data[(y * w + x) as usize]) {
            return false;
        }
        if err > 0 {
            x += sx;
            err -= dy2;
        } else {
            y += sy;
            err += dx2;
        }
    }
}

/// `los_clear` between two nodes for a body of half-width `clearance` (m): the centre line and
/// the two lines offset by ±clearance perpendicular to it must all be clear. With 0 this is the
/// reference's single line.
pub fn edge_clear(maps: &BeliefMaps, grid: &Grid, a: NodeKey, b: NodeKey, blocks: Blocks, clearance: f64) -> bool {
    segment_clear(maps, grid, node_coords(a), node_coords(b), blocks, clearance)
}

/// [`edge_clear`] between two points in world coordinates (m): the centre line from `a` to
/// `b` and, with `clearance > 0`, the two lines offset by ±clearance; an offset line leaving
/// the map is blocked.
pub fn segment_clear(
    maps: &BeliefMaps,
    grid: &Grid,
    a: (f64, f64),
    b: (f64, f64),
    blocks: Blocks,
    clearance: f64,
) -> bool {
    if !los_clear(grid, maps.cell_of(a.0, a.1), maps.cell_of(b.0, b.1), blocks) {
        return false;
    }
    if clearance <= 0.0 {
        return true;
    }
    let ((ax, ay), (bx, by)) = (a, b);
    let len = ((bx - ax).powi(2) + (by - ay).powi(2)).sqrt();
    if len == 0.0 {
        return true;
    }
    let (nx, ny) = (-(by - ay) / len * clearance, (bx - ax) / len * clearance);
    [1.0, -1.0].iter().all(|&s: &f64| {
        let p = maps.cell_of(ax + s * nx, ay + s * ny);
        let q = maps.cell_of(bx + s * nx, by + s * ny);
        grid.in_bounds(p.0, p.1) && grid.in_bounds(q.0, q.1) && los_clear(grid, p, q, blocks)
    })
}

/// An agent's local update window (the reference's `get_updating_map`): an inclusive cell
/// range of the global maps plus the window's own origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Window {
    pub c0: i64,
    pub r0: i64,
    pub c1: i64,
    pub r1: i64,
    pub origin_x: f64,
    pub origin_y: f64,
}

impl Window {
    /// The 96 m window around `loc`, clipped to the map and snapped to cells exactly as the
    /// reference does (the lower corner always moves up one cell).
    pub fn around(maps: &BeliefMaps, loc: (f64, f64)) -> Self {
        let cs = maps.cell_size;
        let mut ox = loc.0 - UPDATING_MAP_SIZE / 2.0;
        let mut oy = loc.1 - UPDATING_MAP_SIZE / 2.0;
        let mut tx = ox + UPDATING_MAP_SIZE;
        let mut ty = oy + UPDATING_MAP_SIZE;
        let max_x = maps.origin_x + cs * (maps.width() as f64 - 1.0);
        let max_y = maps.origin_y + cs * (maps.height() as f64 - 1.0);
        if ox < maps.origin_x {
            ox = maps.origin_x;
        }
        if oy < maps.origin_y {
            oy = maps.origin_y;
        }
        if tx > max_x {
            tx = max_x;
        }
        if ty > max_y {
            ty = max_y;
        }
        let ox = round1((py_floordiv(ox, cs) + 1.0) * cs);
        let oy = round1((py_floordiv(oy, cs) + 1.0) * cs);
        let tx = round1(py_floordiv(tx, cs) * cs);
        let ty = round1(py_floordiv(ty, cs) * cs);
        let (c0, r0) = maps.cell_of(ox, oy);
        let (c1, r1) = maps.cell_of(tx, ty);
        Window { c0, r0, c1, r1, origin_x: ox, origin_y: oy }
    }

    /// The whole map as a window.
    pub fn full(maps: &BeliefMaps) -> Self {
        Window {
            c0: 0,
            r0: 0,
            c1: maps.width() as i64 - 1,
            r1: maps.height() as i64 - 1,
            origin_x: maps.origin_x,
            origin_y: maps.origin_y,
        }
    }

    pub fn width(&self) -> i64 {
        self.c1 - self.c0 + 1
    }
    pub fn height(&self) -> i64 {
        self.r1 - self.r0 + 1
    }

    #[inline]
    pub fn contains(&self, c: (i64, i64)) -> bool {
        c.0 >= self.c0 && c.0 <= self.c1 && c.1 >= self.r0 && c.1 <= self.r1
    }
}

fn lattice_axis(lo: f64, hi: f64) -> Vec<i32> {
    let mut lo = lo;
    let mut hi = hi;
    if py_divmod(lo, NODE_RESOLUTION).1 != 0.0 {
        lo = (py_floordiv(lo, NODE_RESOLUTION) + 1.0) * NODE_RESOLUTION;
    }
    if py_divmod(hi, NODE_RESOLUTION).1 != 0.0 {
        hi = py_floordiv(hi, NODE_RESOLUTION) * NODE_RESOLUTION;
    }
    let n = ((hi + 0.1 - lo) / NODE_RESOLUTION).ceil();
    if n <= 0.0 {
        return Vec::new();
    }
    (0..n as i64).map(|i| round_half_even(round1(lo + i as f64 * NODE_RESOLUTION) / NODE_RESOLUTION) as i32).collect()
}

/// Lattice points of a window, x-major then y ascending (the reference's generation order).
pub fn lattice_keys(maps: &BeliefMaps, w: &Window) -> Vec<NodeKey> {
    let cs = maps.cell_size;
    let xs = lattice_axis(w.origin_x, w.origin_x + (w.width() as f64 - 1.0) * cs);
    let ys = lattice_axis(w.origin_y, w.origin_y + (w.height() as f64 - 1.0) * cs);
    let mut out = Vec::with_capacity(xs.len() * ys.len());
    for &x in &xs {
        for &y in &ys {
            let k = (x, y);
            if w.contains(node_cell(maps, k)) {
                out.push(k);
            }
        }
    }
    out
}

#[cfg(test)]
mod los_tests {
    use super::*;
    use crate::map::RayWalk;
    use rand::{RngExt, SeedableRng};

    /// The walk over the reference's `RayWalk`, as `los_clear` was written before.
    fn los_reference(grid: &Grid, a: (i64, i64), b: (i64, i64), blocks: Blocks) -> bool {
        for (x, y, end) in RayWalk::new(a.0, a.1, b.0, b.1, grid.width, grid.height) {
            if end {
                return true;
            }
            if blocks.blocks(grid.data[y as usize * grid.width + x as usize]) {
                return false;
            }
        }
        true
    }

    #[test]
    fn los_clear_equals_the_raywalk_loop() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let values = [codes::FREE, codes::OCCUPIED, codes::UNKNOWN, codes::FALSE_NEGATIVE, codes::FALSE_POSITIVE];
        for _ in 0..20 {
            let (w, h) = (rng.random_range(1..40usize), rng.random_range(1..40usize));
            let mut g = Grid::filled(w, h, codes::FREE);
            let density = rng.random_range(0.0..0.3);
            for v in g.data.iter_mut() {
                if rng.random_range(0.0..1.0) < density {
                    *v = values[rng.random_range(0..values.len())];
                }
            }
            for _ in 0..500 {
                let mut p = || (rng.random_range(-3..w as i64 + 3), rng.random_range(-3..h as i64 + 3));
                let (a, b) = (p(), p());
                for blocks in
                    [Blocks::OccupiedUnknown, Blocks::Occupied, Blocks::Uncertain, Blocks::OccupiedFalseNegative]
                {
                    assert_eq!(los_clear(&g, a, b, blocks), los_reference(&g, a, b, blocks), "{a:?} {b:?} {blocks:?}");
                }
            }
        }
    }
}
