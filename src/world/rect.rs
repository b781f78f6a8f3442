//! An oriented rectangle: the one shape shelves, obstacles and merged grid cells are made of.

/// An oriented rectangle in the world frame (metres, radians). `size_x` is the extent along the
/// rectangle's own x axis (after rotation by `yaw`), `size_y` along its y axis.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Rect {
    pub cx: f64,
    pub cy: f64,
    pub yaw: f64,
    pub size_x: f64,
    pub size_y: f64,
}

impl Rect {
    pub fn new(cx: f64, cy: f64, yaw: f64, size_x: f64, size_y: f64) -> Self {
        Rect { cx, cy, yaw, size_x, size_y }
    }

    /// An axis-aligned rectangle from its corners.
    pub fn from_min_max(min_x: f64, min_y: f64, max_x: f64, max_y: f64) -> Self {
        Rect::new((min_x + max_x) / 2.0, (min_y + max_y) / 2.0, 0.0, max_x - min_x, max_y - min_y)
    }

    /// The four corners, counter-clockwise.
    pub fn corners(&self) -> [(f64, f64); 4] {
        let (s, c) = self.yaw.sin_cos();
        let (hx, hy) = (self.size_x / 2.0, self.size_y / 2.0);
        [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)].map(|(x, y)| (self.cx + c * x - s * y, self.cy + s * x + c * y))
    }

    /// The axis-aligned bounding box `(min_x, min_y, max_x, max_y)`.
    pub fn aabb(&self) -> (f64, f64, f64, f64) {
        let cs = self.corners();
        let mut b = (f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
        for (x, y) in cs {
            b.0 = b.0.min(x);
            b.1 = b.1.min(y);
            b.2 = b.2.max(x);
            b.3 = b.3.max(y);
        }
        b
    }

    /// Whether the point lies inside or on the boundary.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        let (s, c) = self.yaw.sin_cos();
        let (dx, dy) = (x - self.cx, y - self.cy);
        let lx = c * dx + s * dy;
        let ly = -s * dx + c * dy;
        lx.abs() <= self.size_x / 2.0 && ly.abs() <= self.size_y / 2.0
    }

    /// Whether the interiors of the two rectangles overlap by more than `eps` (separating axis
    /// test). Rectangles that only touch along an edge do not overlap, so merged grid cells
    /// rasterise back onto exactly their own cells.
    pub fn overlaps(&self, other: &Rect, eps: f64) -> bool {
        let a = self.corners();
        let b = other.corners();
        for axis_src in [self.yaw, other.yaw] {
            let (s, c) = axis_src.sin_cos();
            for (ax, ay) in [(c, s), (-s, c)] {
                let proj = |pts: &[(f64, f64); 4]| {
                    let mut lo = f64::INFINITY;
                    let mut hi = f64::NEG_INFINITY;
                    for &(x, y) in pts {
                        let p = x * ax + y * ay;
                        lo = lo.min(p);
                        hi = hi.max(p);
                    }
                    (lo, hi)
                };
                let (alo, ahi) = proj(&a);
                let (blo, bhi) = proj(&b);
                if ahi - blo <= eps || bhi - alo <= eps {
                    return false;
                }
            }
        }
        true
    }

    /// The same rectangle grown by `margin` on every side.
    pub fn inflated(&self, margin: f64) -> Rect {
        Rect { size_x: self.size_x + 2.0 * margin, size_y: self.size_y + 2.0 * margin, ..*self }
    }

    /// Distance from a point to the rectangle (0 inside).
    pub fn distance_to_point(&self, x: f64, y: f64) -> f64 {
        let (s, c) = self.yaw.sin_cos();
        let (dx, dy) = (x - self.cx, y - self.cy);
        let lx = (c * dx + s * dy).abs() - self.size_x / 2.0;
        let ly = (-s * dx + c * dy).abs() - self.size_y / 2.0;
        lx.max(0.0).hypot(ly.max(0.0))
    }
}
