//! A planar pose in SI units (REP-103: x forward, y left, yaw counter-clockwise from +x).

/// A planar pose: position in metres, heading in radians. Used for world-frame (`map`) poses
/// and for mount offsets relative to `base_link`.
#[derive(Clone, Copy, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Pose2 {
    pub x: f64,
    pub y: f64,
    pub yaw: f64,
}

impl Pose2 {
    pub const fn new(x: f64, y: f64, yaw: f64) -> Self {
        Pose2 { x, y, yaw }
    }

    /// `self ∘ other`: `other` expressed in `self`'s frame, returned in the parent frame.
    pub fn compose(&self, other: &Pose2) -> Pose2 {
        let (s, c) = self.yaw.sin_cos();
        Pose2 {
            x: self.x + c * other.x - s * other.y,
            y: self.y + s * other.x + c * other.y,
            yaw: wrap_angle(self.yaw + other.yaw),
        }
    }

    /// A point given in this pose's frame, in the parent frame.
    pub fn transform_point(&self, x: f64, y: f64) -> (f64, f64) {
        let (s, c) = self.yaw.sin_cos();
        (self.x + c * x - s * y, self.y + s * x + c * y)
    }

    /// Linear interpolation of position and shortest-arc interpolation of heading; `t` in [0, 1].
    /// Used to place each LiDAR beam along the sweep (motion distortion).
    pub fn interpolate(&self, other: &Pose2, t: f64) -> Pose2 {
        PoseSpan::between(self, other).at(t)
    }

    /// Euclidean distance between the positions.
    pub fn distance(&self, other: &Pose2) -> f64 {
        (self.x - other.x).hypot(self.y - other.y)
    }
}

/// The bin of a bearing (rad, any branch) among `bins` equal bins starting at −π.
#[inline]
pub fn bearing_bin(a: f64, bins: usize) -> usize {
    use std::f64::consts::{PI, TAU};
    // Bearings (of a sweep's beams, or towards teammates) lie within a few turns of 0: shift
    // them positive, truncate, and fold back by subtraction (no floor or integer division on
    // the hot path); anything else (NaN included) takes the slow way.
    let u = (a + 7.0 * PI) * (bins as f64 / TAU);
    if !(0.0..16.0 * bins as f64).contains(&u) {
        let t = ((a + PI) * (bins as f64 / TAU)).floor() as i64;
        return t.rem_euclid(bins as i64) as usize;
    }
    // 0 ≤ u < 16·bins: truncation through i64 is one instruction (to usize it is not) and
    // gives the same integer.
    let mut t = u as i64 as usize;
    while t >= bins {
        t -= bins;
    }
    t
}

/// Wraps an angle into (-π, π].
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::PI;
    // Within one turn of zero `a % 2π` is `a` itself, so `rem_euclid` is one addition: the
    // same value without the remainder call.
    let mut r = if a.abs() < 2.0 * PI {
        if a < 0.0 {
            a + 2.0 * PI
        } else {
            a
        }
    } else {
        a.rem_euclid(2.0 * PI)
    };
    if r > PI {
        r -= 2.0 * PI;
    }
    r
}

/// The way from one pose to another ([`Pose2::interpolate`]), with the differences of the two
/// poses computed once, for interpolating many times between the same two (a sweep's beam
/// origins).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseSpan {
    start: Pose2,
    /// End minus start: x, y and the shortest-arc turn.
    delta: (f64, f64, f64),
}

impl PoseSpan {
    pub fn between(start: &Pose2, end: &Pose2) -> Self {
        PoseSpan { start: *start, delta: (end.x - start.x, end.y - start.y, wrap_angle(end.yaw - start.yaw)) }
    }

    /// The pose at `t` in [0, 1]: linear in position, at a constant turn rate in heading.
    #[inline]
    pub fn at(&self, t: f64) -> Pose2 {
        let s = self.start;
        Pose2 { x: s.x + self.delta.0 * t, y: s.y + self.delta.1 * t, yaw: wrap_angle(s.yaw + self.delta.2 * t) }
    }

    /// The turn (rad, wrapped to (−π, π]) from start to end.
    pub fn turn(&self) -> f64 {
        self.delta.2
    }
}

/// An upper bound on `x.asin()` for `0 ≤ x < 1` without the libm call: tan(asin x) =
/// x/√(1 − x²) ≥ asin x. For bearing bounds that only need to contain the true angle.
#[inline]
pub fn asin_upper(x: f64) -> f64 {
    x / (1.0 - x * x).sqrt()
}

/// The largest error (rad) of [`fast_atan2`] against `f64::atan2` (tested on a dense set).
pub const ATAN2_ERR: f64 = 1e-7;

/// `y.atan2(x)` within [`ATAN2_ERR`] (the same branch: (−π, π], −π for `y = −0.0, x < 0`),
/// without the libm call: an odd polynomial on |z| ≤ tan(π/8) after folding by octant.
/// For bounds that only need to contain the true bearing: add the error to their slack.
pub fn fast_atan2(y: f64, x: f64) -> f64 {
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};
    const TAN_PI_8: f64 = 0.414_213_562_373_095_03;
    let (ax, ay) = (x.abs(), y.abs());
    let (num, den) = if ay <= ax { (ay, ax) } else { (ax, ay) };
    if den == 0.0 {
        return y.atan2(x);
    }
    let z = num / den;
    let poly = |z: f64| {
        let z2 = z * z;
        z * (0.999_999_927_833_033_5
            + z2 * (-0.333_324_075_736_204_04
                + z2 * (0.199_668_467_672_499_43 + z2 * (-0.137_972_966_022_693_96 + z2 * 0.078_559_536_528_760_85))))
    };
    let mut a = if z > TAN_PI_8 { FRAC_PI_4 + poly((z - 1.0) / (z + 1.0)) } else { poly(z) };
    if ay > ax {
        a = FRAC_PI_2 - a;
    }
    if x < 0.0 {
        a = PI - a;
    }
    if y.is_sign_negative() {
        -a
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// The fast path of `wrap_angle` gives the bits of the plain `rem_euclid` form.
    #[test]
    fn wrap_angle_equals_rem_euclid_bit_for_bit() {
        let plain = |a: f64| {
            let mut r = a.rem_euclid(2.0 * PI);
            if r > PI {
                r -= 2.0 * PI;
            }
            r
        };
        let mut cases = vec![0.0, -0.0, PI, -PI, 2.0 * PI, -2.0 * PI, 1e300, -1e-300, f64::NAN, f64::INFINITY];
        for k in -4000..=4000 {
            let a = k as f64 * 0.00417;
            cases.extend([a, a.next_up(), a.next_down(), 2.0 * PI * (k as f64 / 1000.0)]);
        }
        cases.extend([(2.0 * PI).next_down(), (-2.0 * PI).next_up(), (2.0 * PI).next_up(), (-2.0 * PI).next_down()]);
        for a in cases {
            assert_eq!(wrap_angle(a).to_bits(), plain(a).to_bits(), "{a:e}");
        }
    }

    #[test]
    fn asin_upper_bounds_asin_from_above_and_stays_close_for_small_ratios() {
        for k in 0..100_000 {
            let x = k as f64 / 100_000.0;
            let (b, a) = (asin_upper(x), x.asin());
            assert!(b >= a, "x {x}: {b} < {a}");
            if x <= 0.1 {
                assert!(b - a <= x * x * x / 2.0 + 1e-15, "x {x}: {b} is loose against {a}");
            }
        }
    }

    #[test]
    fn fast_atan2_is_within_its_stated_error_on_the_same_branch() {
        let mut worst: f64 = 0.0;
        let n = 200_000;
        for k in 0..n {
            let t = k as f64 / n as f64 * std::f64::consts::TAU - std::f64::consts::PI;
            for r in [1e-3, 0.7, 25.0] {
                let (x, y) = (r * t.cos(), r * t.sin());
                worst = worst.max((fast_atan2(y, x) - y.atan2(x)).abs());
            }
        }
        for (y, x) in [(0.0, 1.0), (0.0, -1.0), (-0.0, -1.0), (1.0, 0.0), (-1.0, 0.0), (1.0, 1.0), (-2.0, -2.0)] {
            worst = worst.max((fast_atan2(y, x) - f64::atan2(y, x)).abs());
        }
        assert!(worst < ATAN2_ERR, "worst error {worst:e}");
        assert!(worst > 0.0, "the polynomial is an approximation: the bound is exercised");
    }
}
