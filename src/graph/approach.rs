//! The last stretch to a target that no straight edge reaches (physics mode): a shortest path
//! on the belief grid for a body of the graph's clearance, shortened to the few waypoints a
//! tracker drives in straight lines.

use super::combined::disc_free;
use super::lattice::{segment_clear, Blocks};
use crate::map::Grid;
use crate::mapping::BeliefMaps;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// How far beyond the box spanned by the two ends the search may go (m).
const MARGIN: f64 = 6.0;
/// Most cells a search may look at.
const MAX_CELLS: usize = 2_000_000;

#[derive(PartialEq)]
struct Item(f64, usize);
impl Eq for Item {}
impl PartialOrd for Item {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Item {
    fn cmp(&self, o: &Self) -> Ordering {
        o.0.total_cmp(&self.0).then_with(|| o.1.cmp(&self.1))
    }
}

/// Waypoints (excluding `from`, ending at `to`) of a shortest 8-connected path over cells where
/// a body of `radius` fits on `grid`, with every straight stretch between waypoints clear for
/// that body; `None` when there is no such path within the search box.
pub fn grid_path(
    maps: &BeliefMaps,
    grid: &Grid,
    from: (f64, f64),
    to: (f64, f64),
    radius: f64,
) -> Option<Vec<(f64, f64)>> {
    let cs = maps.cell_size;
    let (a, b) = (maps.cell_of(from.0, from.1), maps.cell_of(to.0, to.1));
    let m = (MARGIN / cs).ceil() as i64;
    let c0 = (a.0.min(b.0) - m).max(0);
    let r0 = (a.1.min(b.1) - m).max(0);
    let c1 = (a.0.max(b.0) + m).min(grid.width as i64 - 1);
    let r1 = (a.1.max(b.1) + m).min(grid.height as i64 - 1);
    if c1 < c0 || r1 < r0 {
        return None;
    }
    let (w, h) = ((c1 - c0 + 1) as usize, (r1 - r0 + 1) as usize);
    if w.checked_mul(h).is_none_or(|n| n > MAX_CELLS) {
        return None;
    }
    let inside = |c: (i64, i64)| c.0 >= c0 && c.0 <= c1 && c.1 >= r0 && c.1 <= r1;
    if !inside(a) || !inside(b) {
        return None;
    }
    let idx = |c: (i64, i64)| (c.1 - r0) as usize * w + (c.0 - c0) as usize;
    let at = |i: usize| ((i % w) as i64 + c0, (i / w) as i64 + r0);
    // 0 unknown, 1 free, 2 blocked.
    let mut fits = vec![0u8; w * h];
    let fit = |i: usize, fits: &mut Vec<u8>| {
        if fits[i] == 0 {
            let (c, r) = at(i);
            fits[i] = if disc_free(maps, grid, maps.coords_of(c, r), radius) { 1 } else { 2 };
        }
        fits[i] == 1
    };
    let (s, g) = (idx(a), idx(b));
    let heur = |i: usize| {
        let (c, r) = at(i);
        (((c - b.0) as f64).hypot((r - b.1) as f64)) * cs
    };
    let mut dist = vec![f64::INFINITY; w * h];
    let mut parent = vec![usize::MAX; w * h];
    let mut heap = BinaryHeap::new();
    dist[s] = 0.0;
    heap.push(Item(heur(s), s));
    let mut found = false;
    while let Some(Item(_, i)) = heap.pop() {
        if i == g {
            found = true;
            break;
        }
        let (c, r) = at(i);
        for (dc, dr) in [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)] {
            let n = (c + dc, r + dr);
            if !inside(n) {
                continue;
            }
            let j = idx(n);
            if j != g && !fit(j, &mut fits) {
                continue;
            }
            let step = if dc != 0 && dr != 0 { std::f64::consts::SQRT_2 * cs } else { cs };
            let d = dist[i] + step;
            if d < dist[j] {
                dist[j] = d;
                parent[j] = i;
                heap.push(Item(d + heur(j), j));
            }
        }
    }
    if !found {
        return None;
    }
    let mut cells = vec![g];
    while let Some(&last) = cells.last() {
        if last == s {
            break;
        }
        cells.push(parent[last]);
    }
    cells.reverse();
    let mut pts: Vec<(f64, f64)> = cells.iter().map(|&i| maps.coords_of(at(i).0, at(i).1)).collect();
    pts[0] = from;
    *pts.last_mut().unwrap() = to;
    // Shorten: from each kept point, jump to the farthest point still reachable in a straight
    // line for the body.
    let mut out = Vec::new();
    let mut k = 0;
    while k + 1 < pts.len() {
        let mut next = k + 1;
        for j in (k + 2..pts.len()).rev() {
            if segment_clear(maps, grid, pts[k], pts[j], Blocks::OccupiedFalseNegative, radius) {
                next = j;
                break;
            }
        }
        out.push(pts[next]);
        k = next;
    }
    Some(out)
}
