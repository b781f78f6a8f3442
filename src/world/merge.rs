//! Occupied grid cells → few axis-aligned rectangles (greedy maximal rectangles).

use super::Rect;
use crate::map::MapInfo;

/// Covers exactly the cells holding `code` with disjoint axis-aligned rectangles.
///
/// Greedy: scanning row-major, the first uncovered cell starts a rectangle that grows right as
/// far as the row allows, then grows row by row while the whole span stays `code` and uncovered.
/// This is not the minimum cover (NP-hard for rectilinear polygons in general) but gives one
/// rectangle per shelf for shelf-like blobs, and never one collider per cell.
pub fn merge_occupied(map: &MapInfo, code: u8) -> Vec<Rect> {
    let g = &map.grid;
    let (w, h) = (g.width, g.height);
    let mut covered = vec![false; w * h];
    let mut out = Vec::new();
    let is_free_slot = |covered: &Vec<bool>, c: usize, r: usize| g.data[r * w + c] == code && !covered[r * w + c];
    for r in 0..h {
        let mut c = 0;
        while c < w {
            if !is_free_slot(&covered, c, r) {
                c += 1;
                continue;
            }
            let mut c1 = c + 1;
            while c1 < w && is_free_slot(&covered, c1, r) {
                c1 += 1;
            }
            let mut r1 = r + 1;
            while r1 < h && (c..c1).all(|cc| is_free_slot(&covered, cc, r1)) {
                r1 += 1;
            }
            for rr in r..r1 {
                for cc in c..c1 {
                    covered[rr * w + cc] = true;
                }
            }
            let s = map.cell_size;
            out.push(Rect::from_min_max(
                map.origin_x + c as f64 * s,
                map.origin_y + r as f64 * s,
                map.origin_x + c1 as f64 * s,
                map.origin_y + r1 as f64 * s,
            ));
            c = c1;
        }
    }
    out
}
