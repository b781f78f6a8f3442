//! How well two occupancy grids of the same place agree (e.g. an imported world against a
//! robot's SLAM map of the same building).

use super::grid::{codes, MapInfo};

/// Agreement of a grid with a reference grid, counted over the reference's known cells
/// (free or occupied) whose centres fall inside the other grid.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Agreement {
    /// Reference cells compared.
    pub cells: usize,
    /// |occupied in both| / |occupied in either|.
    pub occupied_iou: f64,
    /// |free in both| / |free in either|.
    pub free_iou: f64,
    /// The occupied IoU when a cell counts as matched if the other grid has an occupied cell
    /// within `tolerance_cells` (Chebyshev distance): what is left when small misalignments
    /// (SLAM drift, wall thickness) are forgiven.
    pub occupied_iou_tolerant: f64,
    pub tolerance_cells: usize,
}

fn occupied_near(m: &MapInfo, c: i64, r: i64, k: i64) -> bool {
    for dr in -k..=k {
        for dc in -k..=k {
            if m.grid.in_bounds(c + dc, r + dr) && m.grid.get((c + dc) as usize, (r + dr) as usize) == codes::OCCUPIED {
                return true;
            }
        }
    }
    false
}

/// Compares `ours` with `reference` cell by cell, looking each reference cell centre up in
/// `ours` (so the grids may differ in origin; equal resolutions compare cell for cell).
pub fn compare(ours: &MapInfo, reference: &MapInfo, tolerance_cells: usize) -> Agreement {
    let (mut occ_both, mut occ_either, mut free_both, mut free_either, mut cells) =
        (0usize, 0usize, 0usize, 0usize, 0usize);
    let (mut tol_ref_hit, mut tol_ours_hit, mut ref_occ, mut ours_occ) = (0usize, 0usize, 0usize, 0usize);
    let k = tolerance_cells as i64;
    let rs = reference.cell_size;
    // Our cell holding the reference cell's centre, and a reference cell near one of ours.
    let ours_cell = |c: usize, r: usize| -> Option<(i64, i64)> {
        let x = reference.origin_x + (c as f64 + 0.5) * rs;
        let y = reference.origin_y + (r as f64 + 0.5) * rs;
        let oc = ((x - ours.origin_x) / ours.cell_size).floor() as i64;
        let or = ((y - ours.origin_y) / ours.cell_size).floor() as i64;
        ours.grid.in_bounds(oc, or).then_some((oc, or))
    };
    for r in 0..reference.grid.height {
        for c in 0..reference.grid.width {
            let rv = reference.grid.get(c, r);
            if rv != codes::FREE && rv != codes::OCCUPIED {
                continue;
            }
            let Some((oc, or)) = ours_cell(c, r) else { continue };
            cells += 1;
            let ov = ours.grid.get(oc as usize, or as usize);
            let (ro, oo) = (rv == codes::OCCUPIED, ov == codes::OCCUPIED);
            occ_both += (ro && oo) as usize;
            occ_either += (ro || oo) as usize;
            free_both += (!ro && !oo) as usize;
            free_either += (!ro || !oo) as usize;
            if ro {
                ref_occ += 1;
                tol_ref_hit += occupied_near(ours, oc, or, k) as usize;
            }
            if oo {
                ours_occ += 1;
                tol_ours_hit += occupied_near(reference, c as i64, r as i64, k) as usize;
            }
        }
    }
    let ratio = |a: usize, b: usize| if b == 0 { 1.0 } else { a as f64 / b as f64 };
    // Tolerant IoU: matched cells of each side over the union, counting a matched pair once.
    let matched = 0.5 * (tol_ref_hit + tol_ours_hit) as f64;
    let union = ref_occ as f64 + ours_occ as f64 - matched;
    Agreement {
        cells,
        occupied_iou: ratio(occ_both, occ_either),
        free_iou: ratio(free_both, free_either),
        occupied_iou_tolerant: if union <= 0.0 { 1.0 } else { matched / union },
        tolerance_cells,
    }
}

/// [`compare`] after the best whole-cell shift of `ours` within ±`max_shift` reference cells
/// (SLAM maps are rarely in the simulator's frame to the centimetre): the shift (m) that
/// maximises the tolerant occupied IoU, and the agreement there. Ties keep the smaller shift.
pub fn compare_registered(
    ours: &MapInfo,
    reference: &MapInfo,
    tolerance_cells: usize,
    max_shift: usize,
) -> ((f64, f64), Agreement) {
    let k = max_shift as i64;
    let s = reference.cell_size;
    let mut best = ((0.0, 0.0), compare(ours, reference, tolerance_cells));
    let mut best_norm = 0;
    for dy in -k..=k {
        for dx in -k..=k {
            let mut o = ours.clone();
            o.origin_x += dx as f64 * s;
            o.origin_y += dy as f64 * s;
            let a = compare(&o, reference, tolerance_cells);
            let norm = dx.abs().max(dy.abs());
            let better = a.occupied_iou_tolerant > best.1.occupied_iou_tolerant + 1e-12
                || (a.occupied_iou_tolerant >= best.1.occupied_iou_tolerant - 1e-12 && norm < best_norm);
            if better {
                best = ((dx as f64 * s, dy as f64 * s), a);
                best_norm = norm;
            }
        }
    }
    best
}
