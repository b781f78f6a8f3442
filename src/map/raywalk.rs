/// The reference's line walk between two integer cells: a 4-connected Bresenham variant that
/// never steps diagonally (orion-reference.md §3.1). Every line primitive (sensor, belief
/// shadow, line-of-sight checks) uses it, so it lives in one place.
///
/// The iterator yields `(x, y, is_end)` starting at the start cell; it stops after the end
/// cell or when a cell leaves `[0, width) × [0, height)`.
#[derive(Clone, Debug)]
pub struct RayWalk {
    x: i64,
    y: i64,
    x1: i64,
    y1: i64,
    dx2: i64,
    dy2: i64,
    err: i64,
    sx: i64,
    sy: i64,
    width: i64,
    height: i64,
    done: bool,
}

impl RayWalk {
    pub fn new(x0: i64, y0: i64, x1: i64, y1: i64, width: usize, height: usize) -> Self {
        let dx = (x1 - x0).abs();
        let dy = (y1 - y0).abs();
        RayWalk {
            x: x0,
            y: y0,
            x1,
            y1,
            dx2: 2 * dx,
            dy2: 2 * dy,
            err: dx - dy,
            sx: if x1 > x0 { 1 } else { -1 },
            sy: if y1 > y0 { 1 } else { -1 },
            width: width as i64,
            height: height as i64,
            done: false,
        }
    }
}

impl Iterator for RayWalk {
    type Item = (i64, i64, bool);

    #[inline]
    fn next(&mut self) -> Option<Self::Item> {
        if self.done || self.x < 0 || self.y < 0 || self.x >= self.width || self.y >= self.height {
            return None;
        }
        let out = (self.x, self.y, self.x == self.x1 && self.y == self.y1);
        if out.2 {
            self.done = true;
        } else if self.err > 0 {
            self.x += self.sx;
            self.err -= self.dy2;
        } else {
            self.y += self.sy;
            self.err += self.dx2;
        }
        Some(out)
    }
}

/// Whether cell `(x, y)` lies in `[0, width) × [0, height)`.
#[inline(always)]
fn on_grid(x: i64, y: i64, width: usize, height: usize) -> bool {
    x >= 0 && y >= 0 && x < width as i64 && y < height as i64
}

/// The stepping of a [`RayWalk`] as row-major cell indices, from a start on the grid: the
/// current cell and the error term that picks each step's axis.
#[derive(Clone, Debug)]
struct IndexSteps {
    idx: usize,
    err: i64,
    dx2: i64,
    dy2: i64,
    step_x: isize,
    step_y: isize,
}

impl IndexSteps {
    /// From `(x0, y0)` (on a grid `width` cells wide) towards `(x1, y1)`; `(dx, dy)` the
    /// distances along each axis.
    #[inline]
    fn new(x0: i64, y0: i64, x1: i64, y1: i64, width: i64) -> (Self, (i64, i64)) {
        let (dx, dy) = ((x1 - x0).abs(), (y1 - y0).abs());
        let steps = IndexSteps {
            idx: (y0 * width + x0) as usize,
            err: dx - dy,
            dx2: 2 * dx,
            dy2: 2 * dy,
            step_x: if x1 > x0 { 1 } else { -1 },
            step_y: if y1 > y0 { width as isize } else { -(width as isize) },
        };
        (steps, (dx, dy))
    }

    /// Whether the next step moves along x (else along y).
    #[inline(always)]
    fn along_x(&self) -> bool {
        self.err > 0
    }

    /// Moves to the next cell.
    #[inline(always)]
    fn advance(&mut self) {
        if self.err > 0 {
            self.idx = self.idx.wrapping_add_signed(self.step_x);
            self.err -= self.dy2;
        } else {
            self.idx = self.idx.wrapping_add_signed(self.step_y);
            self.err += self.dx2;
        }
    }
}

/// A [`RayWalk`] whose two ends both lie in the grid, as row-major cell indices: the whole walk
/// then stays in the ends' bounding box (so in the grid) and reaches the end after exactly
/// `dx + dy` steps (each step moves one axis towards it, never past it), so neither the bounds
/// nor the end are tested per cell. Yields `(index, is_end)`, the same cells in the same order
/// as the `RayWalk`.
#[derive(Clone, Debug)]
pub struct GridWalk {
    steps: IndexSteps,
    left: i64,
}

impl GridWalk {
    /// `None` when either end lies outside `[0, width) × [0, height)`.
    #[inline]
    pub fn new(x0: i64, y0: i64, x1: i64, y1: i64, width: usize, height: usize) -> Option<Self> {
        if !(on_grid(x0, y0, width, height) && on_grid(x1, y1, width, height)) {
            return None;
        }
        let (steps, (dx, dy)) = IndexSteps::new(x0, y0, x1, y1, width as i64);
        Some(GridWalk { steps, left: dx + dy })
    }

    /// Whether `blocked` holds for none of the cells before the end (the end itself is not
    /// tested), stopping at the first that it holds for: a counted loop without the end test.
    #[inline(always)]
    pub fn none_before_end(self, mut blocked: impl FnMut(usize) -> bool) -> bool {
        self.until_end(|idx| !blocked(idx)).is_some()
    }

    /// Gives `each` the cells before the end in walk order, while it returns true; then the
    /// end cell, or `None` when `each` stopped the walk. The same cells as the iterator, in a
    /// counted loop without the end test per cell.
    #[inline(always)]
    pub fn until_end(self, mut each: impl FnMut(usize) -> bool) -> Option<usize> {
        let GridWalk { mut steps, left } = self;
        for _ in 0..left {
            if !each(steps.idx) {
                return None;
            }
            steps.advance();
        }
        Some(steps.idx)
    }
}

/// A [`RayWalk`] from a start on the grid towards an end off it, as row-major cell indices.
/// Each step moves one axis towards the end, so the walk leaves the grid when a step would
/// take x (or y) past the grid's last column (row) in its direction: counting the steps left
/// on each axis replaces the per-cell bounds and end tests. The same cells, in the same order,
/// as the `RayWalk` (none of them is its end, which lies off the grid).
#[derive(Clone, Debug)]
pub struct ExitWalk {
    steps: IndexSteps,
    /// Steps along x (y) that stay on the grid.
    room_x: i64,
    room_y: i64,
}

impl ExitWalk {
    /// `None` unless `(x0, y0)` lies in `[0, width) × [0, height)` and `(x1, y1)` does not.
    #[inline]
    pub fn new(x0: i64, y0: i64, x1: i64, y1: i64, width: usize, height: usize) -> Option<Self> {
        if !on_grid(x0, y0, width, height) || on_grid(x1, y1, width, height) {
            return None;
        }
        let (w, h) = (width as i64, height as i64);
        let (steps, _) = IndexSteps::new(x0, y0, x1, y1, w);
        Some(ExitWalk {
            steps,
            room_x: if x1 > x0 { w - 1 - x0 } else { x0 },
            room_y: if y1 > y0 { h - 1 - y0 } else { y0 },
        })
    }

    /// Gives `each` the walk's cells in order while it returns true, until the walk leaves
    /// the grid.
    #[inline(always)]
    pub fn until_exit(self, mut each: impl FnMut(usize) -> bool) {
        let ExitWalk { mut steps, mut room_x, mut room_y } = self;
        while each(steps.idx) {
            if steps.along_x() {
                if room_x == 0 {
                    return;
                }
                room_x -= 1;
            } else {
                if room_y == 0 {
                    return;
                }
                room_y -= 1;
            }
            steps.advance();
        }
    }
}

impl Iterator for GridWalk {
    type Item = (usize, bool);

    #[inline(always)]
    fn next(&mut self) -> Option<Self::Item> {
        if self.left < 0 {
            return None;
        }
        let out = (self.steps.idx, self.left == 0);
        self.left -= 1;
        self.steps.advance();
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn walk_is_four_connected_and_reaches_the_end() {
        let cells: Vec<_> = RayWalk::new(0, 0, 3, 2, 10, 10).collect();
        assert_eq!(cells.first(), Some(&(0, 0, false)));
        assert_eq!(cells.last(), Some(&(3, 2, true)));
        for w in cells.windows(2) {
            let d = (w[1].0 - w[0].0).abs() + (w[1].1 - w[0].1).abs();
            assert_eq!(d, 1);
        }
        assert_eq!(cells.len(), 6);
        // Leaving the array stops the walk.
        assert_eq!(RayWalk::new(1, 1, -5, 1, 10, 10).count(), 2);
    }

    #[test]
    fn grid_walk_gives_the_ray_walks_cells_when_both_ends_are_inside() {
        let (w, h) = (37usize, 23usize);
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = |m: i64| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state % m as u64) as i64 - 3
        };
        let mut inside = 0;
        for _ in 0..20_000 {
            let (x0, y0, x1, y1) = (next(w as i64 + 6), next(h as i64 + 6), next(w as i64 + 6), next(h as i64 + 6));
            let walk: Vec<(usize, bool)> =
                RayWalk::new(x0, y0, x1, y1, w, h).map(|(x, y, end)| ((y * w as i64 + x) as usize, end)).collect();
            match GridWalk::new(x0, y0, x1, y1, w, h) {
                Some(g) => {
                    inside += 1;
                    assert_eq!(g.clone().collect::<Vec<_>>(), walk, "({x0},{y0}) -> ({x1},{y1})");
                    let mut before = Vec::new();
                    assert!(g.clone().none_before_end(|i| {
                        before.push(i);
                        false
                    }));
                    assert_eq!(before, walk[..walk.len() - 1].iter().map(|c| c.0).collect::<Vec<_>>());
                    let mut each = Vec::new();
                    let end = g.clone().until_end(|i| {
                        each.push(i);
                        true
                    });
                    assert_eq!((each, end), (before.clone(), walk.last().map(|c| c.0)));
                    // Stopped at the k-th cell before the end: those k cells, and no end.
                    let k = before.len() / 2;
                    let mut seen = 0;
                    let stopped = g.clone().until_end(|_| {
                        seen += 1;
                        seen <= k
                    });
                    assert_eq!(
                        (stopped, seen),
                        if k < before.len() { (None, k + 1) } else { (walk.last().map(|c| c.0), k) }
                    );
                    assert_eq!(walk.last().map(|c| c.1), Some(true));
                }
                None => assert!(
                    x0 < 0
                        || y0 < 0
                        || x1 < 0
                        || y1 < 0
                        || x0 >= w as i64
                        || x1 >= w as i64
                        || y0 >= h as i64
                        || y1 >= h as i64
                ),
            }
        }
        assert!(inside > 5_000, "{inside}");
    }

    #[test]
    fn exit_walk_gives_the_ray_walks_cells_from_a_start_on_the_grid_to_an_end_off_it() {
        let (w, h) = (37usize, 23usize);
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = |lo: i64, hi: i64| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            lo + (state % (hi - lo) as u64) as i64
        };
        let mut leaving = 0;
        for _ in 0..20_000 {
            let (x0, y0) = (next(-2, w as i64 + 2), next(-2, h as i64 + 2));
            let (x1, y1) = (next(-60, w as i64 + 60), next(-60, h as i64 + 60));
            let walk: Vec<usize> =
                RayWalk::new(x0, y0, x1, y1, w, h).map(|(x, y, _)| (y * w as i64 + x) as usize).collect();
            let start_in = x0 >= 0 && y0 >= 0 && x0 < w as i64 && y0 < h as i64;
            let end_in = x1 >= 0 && y1 >= 0 && x1 < w as i64 && y1 < h as i64;
            match ExitWalk::new(x0, y0, x1, y1, w, h) {
                Some(e) => {
                    assert!(start_in && !end_in);
                    leaving += 1;
                    let mut cells = Vec::new();
                    e.clone().until_exit(|i| {
                        cells.push(i);
                        true
                    });
                    assert_eq!(cells, walk, "({x0},{y0}) -> ({x1},{y1})");
                    // Stopped by `each`: the cells up to and including the one it refused.
                    let k = walk.len() / 2;
                    let mut seen = Vec::new();
                    e.until_exit(|i| {
                        seen.push(i);
                        seen.len() <= k
                    });
                    assert_eq!(seen, walk[..(k + 1).min(walk.len())]);
                }
                None => assert!(!start_in || end_in),
            }
        }
        assert!(leaving > 5_000, "{leaving}");
    }
}
