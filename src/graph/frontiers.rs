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
    // down-sampling's first-wins tie rule depends on. UNKNOWN 8-neighbours inside the window
    // are counted from column sums of the three rows around each row (`vsum`, rolled along
    // the rows), so a cell costs three additions instead of eight probes.
    let ww = (w.c1 - w.c0 + 1).max(0) as usize;
    let unknown_row = |r: i64, out: &mut Vec<u8>| {
        out.clear();
        if r < w.r0 || r > w.r1 {
            out.resize(ww, 0);
        } else {
            let base = r as usize * width + w.c0 as usize;
            out.extend(cur[base..base + ww].iter().map(|&k| (k == codes::UNKNOWN) as u8));
        }
    };
    let (mut above, mut here, mut below) = (Vec::with_capacity(ww), Vec::with_capacity(ww), Vec::with_capacity(ww));
    unknown_row(w.r0 - 1, &mut above);
    unknown_row(w.r0, &mut here);
    let mut vsum = vec![0u8; ww + 2];
    for r in w.r0..=w.r1 {
        unknown_row(r + 1, &mut below);
        for (((v, &a), &h), &b) in vsum[1..=ww].iter_mut().zip(&above).zip(&here).zip(&below) {
            *v = a + h + b;
        }
        let row = r as usize * width + w.c0 as usize;
        // Slices of the row and the sums, so that the scan has no per-cell bounds checks.
        let (cur_row, sums) = (&cur[row..row + ww], &vsum[..ww + 2]);
        for (j, (&k, win)) in cur_row.iter().zip(sums.windows(3)).enumerate() {
            if k != codes::FREE {
                continue;
            }
            // The centre is FREE, so it adds nothing to its own column sum.
            let n = win[0] + win[1] + win[2];
            if n > 1 && n < 8 {
                let c = w.c0 + j as i64;
                cur_cells.push((c, r));
                if comb[row + j] == codes::FREE {
                    let n = count_neighbours(comb, width, w, c, r, |k| {
                        k == codes::FALSE_POSITIVE || k == codes::FALSE_NEGATIVE
                    });
                    if n > 1 && n < 8 {
                        prior_cells.push((c, r));
                    }
                }
            }
        }
        std::mem::swap(&mut above, &mut here);
        std::mem::swap(&mut here, &mut below);
    }
    cur_cells.sort_unstable();
    prior_cells.sort_unstable();
    (down_sample(maps, &prior_cells), down_sample(maps, &cur_cells))
}

/// Frontiers over the whole maps, used to prune stale remembered frontiers.
pub fn global_frontiers(maps: &BeliefMaps) -> (FrontierSet, FrontierSet) {
    window_frontiers(maps, &Window::full(maps))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::Grid;
    use rand::{RngExt, SeedableRng};

    /// The frontier cells by probing each cell's 8 neighbours (the definition).
    fn probed(maps: &BeliefMaps, w: &Window) -> (Vec<(i64, i64)>, Vec<(i64, i64)>) {
        let width = maps.width();
        let (cur, comb) = (&maps.current.data, &maps.combined.data);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for r in w.r0..=w.r1 {
            for c in w.c0..=w.c1 {
                let idx = r as usize * width + c as usize;
                if cur[idx] != codes::FREE {
                    continue;
                }
                let n = count_neighbours(cur, width, w, c, r, |k| k == codes::UNKNOWN);
                if n > 1 && n < 8 {
                    a.push((c, r));
                    let m = count_neighbours(comb, width, w, c, r, |k| {
                        k == codes::FALSE_POSITIVE || k == codes::FALSE_NEGATIVE
                    });
                    if comb[idx] == codes::FREE && m > 1 && m < 8 {
                        b.push((c, r));
                    }
                }
            }
        }
        a.sort_unstable();
        b.sort_unstable();
        (b, a)
    }

    #[test]
    fn row_sums_find_the_frontiers_that_probing_finds() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let (wd, ht) = (70usize, 50usize);
        for round in 0..30 {
            let mut prior = Grid::filled(wd, ht, codes::FREE);
            for v in prior.data.iter_mut() {
                *v = [codes::FREE, codes::OCCUPIED, codes::FALSE_POSITIVE, codes::FALSE_NEGATIVE]
                    [rng.random_range(0..4)];
            }
            let mut maps = BeliefMaps::new(prior, 0.0, 0.0, 0.4);
            // Patches of FREE in UNKNOWN, so that frontiers are common.
            for v in maps.current.data.iter_mut() {
                *v = if rng.random_range(0.0..1.0) < 0.6 { codes::FREE } else { codes::UNKNOWN };
            }
            let c0 = rng.random_range(0..wd as i64 - 2);
            let r0 = rng.random_range(0..ht as i64 - 2);
            let w = Window {
                c0,
                r0,
                c1: rng.random_range(c0 + 1..wd as i64),
                r1: rng.random_range(r0 + 1..ht as i64),
                origin_x: 0.0,
                origin_y: 0.0,
            };
            let windows = [w, Window::full(&maps)];
            for w in &windows {
                let (prior_fast, cur_fast) = window_frontiers(&maps, w);
                let (prior_cells, cur_cells) = probed(&maps, w);
                assert_eq!(cur_fast, down_sample(&maps, &cur_cells), "round {round}");
                assert_eq!(prior_fast, down_sample(&maps, &prior_cells), "round {round}");
                assert!(!cur_cells.is_empty());
            }
        }
    }
}
