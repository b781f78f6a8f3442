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
use crate::limits::MAX_APPROACH_CELLS as MAX_CELLS;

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

/// Cells of `maps.current` a body of `radius` may stand on under the freespace assumption:
/// every cell farther than `radius − half a cell` from an *observed* obstacle (unknown space is
/// passable). The erosion is conservative, so a `false` cell is one no such body can occupy.
pub fn optimistic_passable(maps: &BeliefMaps, radius: f64) -> Vec<bool> {
    let g = &maps.current;
    let (w, h) = (g.width, g.height);
    let cs = maps.cell_size;
    let reach = (radius - cs / 2.0).max(0.0) / cs;
    let k = reach.floor() as i64;
    let offsets: Vec<(i64, i64)> = (-k..=k)
        .flat_map(|dr| (-k..=k).map(move |dc| (dc, dr)))
        .filter(|&(dc, dr)| ((dc * dc + dr * dr) as f64).sqrt() <= reach)
        .collect();
    let mut pass = vec![true; w * h];
    for (i, &v) in g.data.iter().enumerate() {
        if v != crate::map::codes::OCCUPIED {
            continue;
        }
        let (c, r) = ((i % w) as i64, (i / w) as i64);
        for &(dc, dr) in &offsets {
            let (cc, rr) = (c + dc, r + dr);
            if cc >= 0 && rr >= 0 && (cc as usize) < w && (rr as usize) < h {
                pass[rr as usize * w + cc as usize] = false;
            }
        }
    }
    pass
}

/// Whether a 4-connected way over `passable` cells (see [`optimistic_passable`]) joins the
/// cells of `from` and `to` (no body squeezes between two obstacle cells that touch at a
/// corner). A `false` is a proof, on the team's observations, that no body of
/// that radius reaches `to`: every way there crosses observed obstacles.
pub fn optimistically_reachable(maps: &BeliefMaps, passable: &[bool], from: (f64, f64), to: (f64, f64)) -> bool {
    let (w, h) = (maps.width() as i64, maps.height() as i64);
    let (a, b) = (maps.cell_of(from.0, from.1), maps.cell_of(to.0, to.1));
    let inside = |c: (i64, i64)| c.0 >= 0 && c.1 >= 0 && c.0 < w && c.1 < h;
    if !inside(a) || !inside(b) {
        return false;
    }
    let idx = |c: (i64, i64)| (c.1 * w + c.0) as usize;
    let goal = idx(b);
    let mut seen = vec![false; passable.len()];
    // The robot's own cell counts as passable: it stands there.
    let mut stack = vec![idx(a)];
    seen[idx(a)] = true;
    while let Some(i) = stack.pop() {
        if i == goal {
            return true;
        }
        let (c, r) = (i as i64 % w, i as i64 / w);
        for (dc, dr) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
            let n = (c + dc, r + dr);
            if inside(n) {
                let j = idx(n);
                if !seen[j] && passable[j] {
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
    }
    false
}

#[cfg(test)]
mod reach_tests {
    use super::*;
    use crate::map::codes;

    #[test]
    fn a_walled_off_target_is_proved_unreachable_unknown_space_is_not() {
        // 20 × 20 cells of 0.5 m, all unknown; a closed square of observed walls around (15, 15).
        let mut maps = BeliefMaps::new(Grid::filled(20, 20, codes::FREE), 0.0, 0.0, 0.5);
        let (from, to) = ((1.0, 1.0), (7.5, 7.5));
        let pass = optimistic_passable(&maps, 0.3);
        assert!(optimistically_reachable(&maps, &pass, from, to), "unknown space is passable");
        for i in 12..=18 {
            for (c, r) in [(i, 12), (i, 18), (12, i), (18, i)] {
                maps.observe_cell(r * 20 + c, codes::OCCUPIED);
            }
        }
        let pass = optimistic_passable(&maps, 0.3);
        assert!(!optimistically_reachable(&maps, &pass, from, to));
        // A one-cell door: too narrow for a 0.6 m body once walls are eroded, wide enough for a point.
        maps.observe_cell(15 * 20 + 12, codes::FREE);
        assert!(optimistically_reachable(&maps, &optimistic_passable(&maps, 0.2), from, to));
        assert!(!optimistically_reachable(&maps, &optimistic_passable(&maps, 0.8), from, to));
    }
}
