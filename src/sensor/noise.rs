//! LiDAR noise models. Every draw comes from the caller's per-robot stream.

use crate::robot::LidarSpec;

/// How beams without a valid return are written (REP-117 is the default).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NoHit {
    /// REP-117: `+inf` for no return, `-inf` for a return closer than `range_min`.
    #[default]
    Inf,
    /// `NaN` for both (Flatland's convention).
    Nan,
    /// `range_max` for no return and `0.0` (below `range_min`, i.e. invalid) for too close
    /// (legacy drivers, Stage).
    MaxRange,
}

/// The noise applied to each beam, in this order:
/// 1. angular jitter: the ray is cast at `bearing + N(0, angular_sigma)` and reported at the
///    nominal bearing;
/// 2. dropout: with probability `dropout` the beam returns nothing;
/// 3. spurious return: with probability `spurious` the beam reports a uniform range in
///    `[range_min, true range)` (dust, a hanging cable; `range_max` when nothing was hit);
/// 4. range noise: `bias + N(0, σ)` with `σ² = gaussian_sigma² + (proportional·r)²`;
/// 5. quantisation to `resolution` (0 = none);
/// 6. the result is checked against `[range_min, range_max]` and encoded by `no_hit`.
///
/// [`LidarNoise::none`] gives exact ranges; only the encoding of missing returns remains.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LidarNoise {
    /// Constant range bias (m).
    pub bias: f64,
    /// Range-independent Gaussian σ (m).
    pub gaussian_sigma: f64,
    /// Range-proportional σ per metre of range (dimensionless, e.g. 0.01 = 1 %).
    pub proportional: f64,
    /// Bearing jitter σ (rad).
    pub angular_sigma: f64,
    /// Probability that a beam returns nothing.
    pub dropout: f64,
    /// Probability of a spurious short return.
    pub spurious: f64,
    /// Range quantisation step (m).
    pub resolution: f64,
    pub no_hit: NoHit,
    /// Cast each beam from the sensor pose at its own time in the sweep (rolling scan) instead
    /// of casting the whole sweep from one pose.
    pub motion_distortion: bool,
}

impl Default for LidarNoise {
    fn default() -> Self {
        LidarNoise::none()
    }
}

impl LidarNoise {
    /// No noise, no distortion: exact ranges.
    pub const fn none() -> Self {
        LidarNoise {
            bias: 0.0,
            gaussian_sigma: 0.0,
            proportional: 0.0,
            angular_sigma: 0.0,
            dropout: 0.0,
            spurious: 0.0,
            resolution: 0.0,
            no_hit: NoHit::Inf,
            motion_distortion: false,
        }
    }

    /// The URDF's `<noise>` (Gaussian mean and stddev) and range resolution, nothing else.
    pub fn from_spec(spec: &LidarSpec) -> Self {
        LidarNoise {
            bias: spec.noise_mean,
            gaussian_sigma: spec.noise_stddev,
            resolution: spec.range_resolution,
            ..Self::none()
        }
    }

    /// Whether any random draw is needed.
    pub fn is_random(&self) -> bool {
        self.gaussian_sigma > 0.0
            || self.proportional > 0.0
            || self.angular_sigma > 0.0
            || self.dropout > 0.0
            || self.spurious > 0.0
    }

    /// The first out-of-range parameter, as `(field, message)`.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        let nonneg = [
            ("gaussian_sigma", self.gaussian_sigma),
            ("proportional", self.proportional),
            ("angular_sigma", self.angular_sigma),
            ("resolution", self.resolution),
        ];
        for (k, v) in nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return Err((k, format!("must be a finite number >= 0, got {v}")));
            }
        }
        if !self.bias.is_finite() {
            return Err(("bias", "must be finite".into()));
        }
        // Beyond these a sensor model is no longer a sensor (and draws overflow nothing useful).
        for (k, v, max) in [
            ("gaussian_sigma", self.gaussian_sigma, crate::limits::MAX_GAUSSIAN_SIGMA),
            ("bias", self.bias.abs(), 100.0),
            ("proportional", self.proportional, 10.0),
            ("angular_sigma", self.angular_sigma, std::f64::consts::PI),
            ("resolution", self.resolution, 10.0),
        ] {
            if v > max {
                return Err((k, format!("{} is above the limit of {max}", crate::error::num(v))));
            }
        }
        for (k, v) in [("dropout", self.dropout), ("spurious", self.spurious)] {
            if !(0.0..=1.0).contains(&v) {
                return Err((k, format!("must be a probability in [0, 1], got {v}")));
            }
        }
        Ok(())
    }
}
