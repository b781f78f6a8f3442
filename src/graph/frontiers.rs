use super::lattice::Window;
use crate::map::codes;
use crate::mapping::BeliefMaps;
use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};

/// Frontier voxel size (metres).
pub const FRONTIER_CELL_SIZE: f64 = 0.8;

/// A set of frontier cells (global cell indices = row · width + col), down-sampled.
pub type FrontierSet = HashSet<u32>;

/// Counts the 8-neighbours of (c, r) inside the window for which `pred` holds.
#[inline]
fn count_neighbours(data: &[u8], width: usize, w: &Window, c: i64, r: i64, pred: impl Fn(u8) -> bool) -> u32 {
    let mut n = 0;
    for dc in -1..=1i64 {
        for dr in -1..=1i64 {
            if dc == 0 && dr == 0 {
                continue;
            }
            let (cc, rr) = (c + dc, r + dr);
            if cc < w.c0 || cc > w.c1 || rr < w.r0 || rr > w.r1 {
                continue;
            }
            if pred(data[rr as usize * width + cc as usize]) {
                n += 1;
            }
        }
    }
    n
}

/// Keeps, per 0.8 m voxel (index truncated toward zero), the point closest to the voxel's
/// corner; the first one wins ties. `cells` must be in the reference's x-major order.
fn down_sample(maps: &BeliefMaps, cells: &[(i64, i64)]) -> FrontierSet {
    let width = maps.width();
    let mut best: HashMap<(i64, i64), ((f64, f64), u32)> = HashMap::default();
    for &(c, r) in cells {
        let p = maps.coords_of(c, r);
        let v = ((p.0 / FRONTIER_CELL_SIZE) as i64, (p.1 / FRONTIER_CELL_SIZE) as i64);
        let corner = (v.0 as f64 * FRONTIER_CELL_SIZE, v.1 as f64 * FRONTIER_CELL_SIZE);
        let idx = (r as usize * width + c as usize) as u32;
        match best.get_mut(&v) {
            None => {
                best.insert(v, (p, idx));
            }
            Some(cur) => {
                let d_new = ((p.0 - corner.0).powi(2) + (p.1 - corner.1).powi(2)).sqrt();
                let d_old = ((cur.0 .0 - corner.0).powi(2) + (cur.0 .1 - corner.1).powi(2)).sqrt();
                if d_new < d_old {
                    *cur = (p, idx);
                }
            }
        }
    }
    best.into_values().map(|(_, i)| i).collect()
}

/// (prior frontiers, current frontiers) of a window (orion-reference.md §5).
///
/// Current frontiers: FREE cells of the current map with 2–7 UNKNOWN 8-neighbours in the window.
/// Prior frontiers: FREE cells of the combined map with 2–7 FP/FN neighbours that are also
/// current frontiers. Both down-sampled to 0.8 m.
pub fn window_frontiers(maps: &BeliefMaps, w: &Window) -> (FrontierSet, FrontierSet) {
    let width = maps.width();
    let cur = &maps.current.data;
    let comb = &maps.combined.data;
    let mut cur_cells = Vec::new();
    let mut prior_cells = Vec::new();
    // Scan row-major (cache order), then sort into the reference's x-major order, which the
    // down-sampling's first-wins tie rule depends on.
    for r in w.r0..=w.r1 {
        for c in w.c0..=w.c1 {
            let idx = r as usize * width + c as usize;
            if cur[idx] != codes::FREE {
                continue;
            }
            let n = count_neighbours(cur, width, w, c, r, |k| k == codes::UNKNOWN);
            if n > 1 && n < 8 {
                cur_cells.push((c, r));
                if comb[idx] == codes::FREE {
                    let n = count_neighbours(comb, width, w, c, r, |k| {
                        k == codes::FALSE_POSITIVE || k == codes::FALSE_NEGATIVE
                    });
                    if n > 1 && n < 8 {
                        prior_cells.push((c, r));
                    }
                }
            }
        }
    }
    cur_cells.sort_unstable();
    prior_cells.sort_unstable();
    (down_sample(maps, &prior_cells), down_sample(maps, &cur_cells))
}

/// Frontiers over the whole maps, used to prune stale remembered frontiers.
pub fn global_frontiers(maps: &BeliefMaps) -> (FrontierSet, FrontierSet) {
    window_frontiers(maps, &Window::full(maps))
}
