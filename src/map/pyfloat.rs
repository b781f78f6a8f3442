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

/// numpy's `round` (half to even), bit for bit `f64::round_ties_even`. Below 2^51 in
/// magnitude it adds and subtracts 1.5·2^52, which rounds to an integer (ties to even) in the
/// default rounding mode without a libm call on CPUs lacking a rounding instruction.
#[inline]
pub fn round_half_even(v: f64) -> f64 {
    const SHIFT: f64 = 6_755_399_441_055_744.0; // 1.5 · 2^52
    if v.abs() < 2_251_799_813_685_248.0 {
        ((v + SHIFT) - SHIFT).copysign(v)
    } else {
        v.round_ties_even()
    }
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
    fn round_half_even_matches_the_std_rounding_bit_for_bit() {
        let mut vals =
            vec![0.0, -0.0, 0.5, -0.5, 1.5, 2.5, -2.5, 0.49999999999999994, 1e15 + 0.5, -7.3, 3e18, f64::MAX];
        let mut x = 0.123_f64;
        for _ in 0..10_000 {
            x = (x * 9301.0 + 49297.0) % 233280.0;
            vals.push((x - 116640.0) / 37.0);
            vals.push((x - 116640.0).round() / 2.0);
        }
        for v in vals {
            assert_eq!(round_half_even(v).to_bits(), v.round_ties_even().to_bits(), "{v}");
        }
    }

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
