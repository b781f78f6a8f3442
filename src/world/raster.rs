//! World rectangles → occupancy grid (`MapInfo`) at a chosen resolution.

use super::{Bounds, Rect};
use crate::map::{codes, Grid, MapInfo};

/// The ORION cell size (m): `CELL_SIZE` in the reference's parameters.
pub const DEFAULT_RESOLUTION: f64 = 0.4;

/// Rasterises rectangles over `bounds`: a cell is [`codes::OCCUPIED`] when a rectangle overlaps
/// the cell's square by more than a hair (1e-9 m), else [`codes::FREE`]. Overlap rather than
/// centre sampling so that a thin obstacle never vanishes between cell centres; edge contact
/// does not count, so cell-aligned rectangles map back onto exactly their cells.
/// The grid origin is the bounds' minimum corner; the grid covers the bounds rounded up to
/// whole cells.
pub fn rasterize<'a>(rects: impl IntoIterator<Item = &'a Rect>, bounds: &Bounds, cell_size: f64) -> MapInfo {
    assert!(cell_size > 0.0, "cell size must be positive");
    let width = ((bounds.width() / cell_size) - 1e-9).ceil().max(1.0) as usize;
    let height = ((bounds.height() / cell_size) - 1e-9).ceil().max(1.0) as usize;
    let mut grid = Grid::filled(width, height, codes::FREE);
    let (ox, oy) = (bounds.min_x, bounds.min_y);
    const EPS: f64 = 1e-9;
    for rect in rects {
        let (x0, y0, x1, y1) = rect.aabb();
        let c0 = (((x0 - ox) / cell_size).floor().max(0.0)) as usize;
        let r0 = (((y0 - oy) / cell_size).floor().max(0.0)) as usize;
        let c1 = (((x1 - ox) / cell_size).ceil().max(0.0) as usize).min(width);
        let r1 = (((y1 - oy) / cell_size).ceil().max(0.0) as usize).min(height);
        let m = rect.yaw.rem_euclid(std::f64::consts::FRAC_PI_2);
        let axis_aligned = m < 1e-12 || std::f64::consts::FRAC_PI_2 - m < 1e-12;
        for r in r0..r1 {
            for c in c0..c1 {
                let cx0 = ox + c as f64 * cell_size;
                let cy0 = oy + r as f64 * cell_size;
                let hit = if axis_aligned {
                    x0 < cx0 + cell_size - EPS && x1 > cx0 + EPS && y0 < cy0 + cell_size - EPS && y1 > cy0 + EPS
                } else {
                    let cell = Rect::from_min_max(cx0, cy0, cx0 + cell_size, cy0 + cell_size);
                    rect.overlaps(&cell, EPS)
                };
                if hit {
                    grid.set(c, r, codes::OCCUPIED);
                }
            }
        }
    }
    MapInfo { grid, origin_x: ox, origin_y: oy, cell_size }
}
