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
}
