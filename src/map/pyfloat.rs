//! Float helpers that reproduce the reference's numerics bit for bit (Python floor division,
//! numpy round-half-to-even, rounding to 0.1 m). Lattice and window bounds depend on them.

/// Python's `divmod(a, b)` for floats (CPython `float_divmod`), so that `a // b` and `a % b`
/// agree with the reference on values like −9.2 // 0.4.
pub fn py_divmod(vx: f64, wx: f64) -> (f64, f64) {
    let mut m = vx % wx; // fmod
    let mut div = (vx - m) / wx;
    if m != 0.0 {
        if (wx < 0.0) != (m < 0.0) {
            m += wx;
            div -= 1.0;
        }
    } else {
        m = 0.0f64.copysign(wx);
    }
    let floordiv = if div != 0.0 {
        let mut f = div.floor();
        if div - f > 0.5 {
            f += 1.0;
        }
        f
    } else {
        0.0f64.copysign(vx / wx)
    };
    (floordiv, m)
}

/// Python's `a // b` for floats.
pub fn py_floordiv(a: f64, b: f64) -> f64 {
    py_divmod(a, b).0
}

/// numpy's `round` (half to even).
#[inline]
pub fn round_half_even(v: f64) -> f64 {
    v.round_ties_even()
}

/// numpy's `around(v, 1)`.
#[inline]
pub fn round1(v: f64) -> f64 {
    (v * 10.0).round_ties_even() / 10.0
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn floor_division_matches_python() {
        assert_eq!(py_floordiv(-9.2, 0.4), -23.0);
        assert_eq!(py_floordiv(1.2, 0.4), 2.0);
        assert_eq!(py_floordiv(-8.0, 4.0), -2.0);
        assert_eq!(py_divmod(-8.8, 4.0).0, -3.0);
        assert!((py_divmod(-8.8, 4.0).1 - 3.2).abs() < 1e-12);
        assert_eq!(round1(-8.800000000000001), -8.8);
        assert_eq!(round_half_even(2.5), 2.0);
    }
}
