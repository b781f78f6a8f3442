//! Points on a uniform grid, for neighbour queries that look at nearby points only.

/// Points on a uniform grid: which lie within a radius of a point, in index order, looking
/// only at the grid cells the disc covers.
#[derive(Clone, Debug)]
pub struct PointGrid {
    points: Vec<(f64, f64)>,
    cell: f64,
    origin: (f64, f64),
    cols: usize,
    rows: usize,
    /// CSR over cells: the points of cell c are `items[start[c]..start[c + 1]]`, ascending.
    start: Vec<u32>,
    items: Vec<u32>,
}

impl PointGrid {
    /// `cell`: the grid's cell size (m). Non-finite points are kept out of every cell (they are
    /// never within any radius).
    pub fn new(points: &[(f64, f64)], cell: f64) -> Self {
        let finite = || points.iter().filter(|p| p.0.is_finite() && p.1.is_finite());
        let (mut lo, mut hi) = ((f64::INFINITY, f64::INFINITY), (f64::NEG_INFINITY, f64::NEG_INFINITY));
        for p in finite() {
            lo = (lo.0.min(p.0), lo.1.min(p.1));
            hi = (hi.0.max(p.0), hi.1.max(p.1));
        }
        if lo.0 > hi.0 {
            lo = (0.0, 0.0);
            hi = (0.0, 0.0);
        }
        // At most ~4 cells per point: a sparse fleet on a huge floor does not allocate the floor.
        let mut cell = cell.max(1e-3);
        // (Counted in f64: the extent of far-flung points may not fit a usize product.)
        let budget = (4 * points.len().max(1) + 16) as f64;
        let cells = |cell: f64| (((hi.0 - lo.0) / cell).floor() + 1.0) * (((hi.1 - lo.1) / cell).floor() + 1.0);
        while cells(cell) > budget {
            cell *= 2.0;
        }
        let cols = ((hi.0 - lo.0) / cell) as usize + 1;
        let rows = ((hi.1 - lo.1) / cell) as usize + 1;
        let mut grid =
            PointGrid { points: points.to_vec(), cell, origin: lo, cols, rows, start: vec![], items: vec![] };
        let mut count = vec![0u32; cols * rows + 1];
        let cells: Vec<Option<usize>> = points.iter().map(|&p| grid.cell_of(p)).collect();
        for c in cells.iter().flatten() {
            count[c + 1] += 1;
        }
        for c in 0..cols * rows {
            count[c + 1] += count[c];
        }
        let mut fill = count.clone();
        let mut items = vec![0u32; count[cols * rows] as usize];
        for (i, c) in cells.iter().enumerate() {
            if let Some(c) = *c {
                items[fill[c] as usize] = i as u32;
                fill[c] += 1;
            }
        }
        grid.start = count;
        grid.items = items;
        grid
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    fn cell_of(&self, p: (f64, f64)) -> Option<usize> {
        if !(p.0.is_finite() && p.1.is_finite()) {
            return None;
        }
        let c = (((p.0 - self.origin.0) / self.cell) as usize).min(self.cols - 1);
        let r = (((p.1 - self.origin.1) / self.cell) as usize).min(self.rows - 1);
        Some(r * self.cols + c)
    }

    /// Indices of the points within `radius` of `at` (distance ≤ radius), ascending.
    pub fn within(&self, at: (f64, f64), radius: f64) -> Vec<usize> {
        let mut out = Vec::new();
        self.any_within(at, radius, |i| {
            out.push(i);
            false
        });
        out.sort_unstable();
        out
    }

    /// Whether `pred` holds for a point within `radius` of `at`; `pred` sees those points
    /// (in no particular order) until it returns true. No allocation.
    pub fn any_within(&self, at: (f64, f64), radius: f64, mut pred: impl FnMut(usize) -> bool) -> bool {
        if !(radius >= 0.0) || !(at.0.is_finite() && at.1.is_finite()) {
            return false;
        }
        let span = |v: f64, o: f64, n: usize| -> Option<(usize, usize)> {
            let a = ((v - radius - o) / self.cell).floor();
            let b = ((v + radius - o) / self.cell).floor();
            if b < 0.0 || a > (n - 1) as f64 {
                return None;
            }
            Some((a.max(0.0) as usize, (b as usize).min(n - 1)))
        };
        let (Some((c0, c1)), Some((r0, r1))) =
            (span(at.0, self.origin.0, self.cols), span(at.1, self.origin.1, self.rows))
        else {
            return false;
        };
        let r2 = radius * radius;
        for r in r0..=r1 {
            let (a, b) = (self.start[r * self.cols + c0] as usize, self.start[r * self.cols + c1 + 1] as usize);
            for &i in &self.items[a..b] {
                let p = self.points[i as usize];
                if (p.0 - at.0).powi(2) + (p.1 - at.1).powi(2) <= r2 && pred(i as usize) {
                    return true;
                }
            }
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn point_grid_finds_exactly_the_points_within_the_radius() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let pts: Vec<(f64, f64)> =
            (0..400).map(|_| (rng.random_range(-50.0..150.0), rng.random_range(0.0..80.0))).collect();
        for cell in [0.5, 2.0, 7.0, 500.0] {
            let g = PointGrid::new(&pts, cell);
            for _ in 0..200 {
                let at = (rng.random_range(-80.0..180.0), rng.random_range(-30.0..110.0));
                let r = rng.random_range(0.0..30.0);
                let brute: Vec<usize> = (0..pts.len())
                    .filter(|&i| (pts[i].0 - at.0).powi(2) + (pts[i].1 - at.1).powi(2) <= r * r)
                    .collect();
                assert_eq!(g.within(at, r), brute, "cell {cell}, at {at:?}, r {r}");
            }
        }
        assert!(PointGrid::new(&[], 2.0).within((0.0, 0.0), 10.0).is_empty());
        // Points a world apart, and absurd query radii, neither overflow nor allocate the floor.
        let far = PointGrid::new(&[(-1e300, 0.0), (1e300, 1e300), (3.0, 4.0)], 0.5);
        assert_eq!(far.within((3.0, 4.0), 1.0), vec![2]);
        assert_eq!(far.within((0.0, 0.0), f64::MAX).len(), 3);
        let g = PointGrid::new(&[(f64::NAN, 0.0), (1.0, 1.0)], 2.0);
        assert_eq!(g.within((1.0, 1.0), 0.5), vec![1]);
    }
}
