//! The parts of a scenario, after path resolution and validation.

use crate::robot::{ModelOverrides, RobotDescription};
use crate::sensor::{LidarNoise, NoHit};
use crate::world::Pose2;
use std::path::PathBuf;

/// Which planner decides the waypoints.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannerSpec {
    /// One of [`super::KNOWN_PLANNERS`].
    pub name: String,
    /// Network weights (resolved against the scenario file), for learned planners.
    pub weights: Option<PathBuf>,
}

/// One robot of the run.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotSpec {
    /// Namespace-style name (`robot_0`, … unless given).
    pub name: String,
    /// The description: a URDF (with its gz-sim model, if given) or an SDF model, resolved
    /// against the scenario file.
    pub description: RobotDescription,
    /// Values set over the description's (`max_wheel_speed`, …).
    pub overrides: ModelOverrides,
    /// base_link pose in `map` at t = 0.
    pub start: Pose2,
    /// Goal position in `map`, if the task has one (exploration runs have none).
    pub target: Option<(f64, f64)>,
}

/// Scenario-wide replacements for the URDF's LiDAR geometry and rate; `None` keeps the URDF's.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LidarOverrides {
    pub samples: Option<usize>,
    pub angle_min: Option<f64>,
    pub angle_max: Option<f64>,
    pub range_min: Option<f64>,
    pub range_max: Option<f64>,
    pub rate_hz: Option<f64>,
}

/// LiDAR noise settings. The starting point is the URDF's `<noise>` and range resolution when
/// `from_urdf` is true (the default), else no noise; each `Some` field then replaces its value.
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseOverrides {
    #[serde(default = "yes")]
    pub from_urdf: bool,
    /// A named sensor's range noise (see [`NoiseProfile`]), applied on top of the URDF's (or no)
    /// noise; the explicit fields below still win.
    pub profile: Option<NoiseProfile>,
    pub bias: Option<f64>,
    pub gaussian_sigma: Option<f64>,
    pub proportional: Option<f64>,
    pub angular_sigma: Option<f64>,
    pub dropout: Option<f64>,
    pub spurious: Option<f64>,
    pub resolution: Option<f64>,
    pub no_hit: Option<NoHit>,
    pub motion_distortion: Option<bool>,
}

fn yes() -> bool {
    true
}

impl Default for NoiseOverrides {
    fn default() -> Self {
        NoiseOverrides {
            from_urdf: true,
            profile: None,
            bias: None,
            gaussian_sigma: None,
            proportional: None,
            angular_sigma: None,
            dropout: None,
            spurious: None,
            resolution: None,
            no_hit: None,
            motion_distortion: None,
        }
    }
}

impl NoiseOverrides {
    /// The noise for a robot whose URDF noise is `urdf`.
    pub fn resolve(&self, urdf: LidarNoise) -> LidarNoise {
        let mut n = if self.from_urdf { urdf } else { LidarNoise::none() };
        if let Some(p) = self.profile {
            p.apply(&mut n);
        }
        macro_rules! take {
            ($($f:ident),*) => { $( if let Some(v) = self.$f { n.$f = v; } )* };
        }
        take!(
            bias,
            gaussian_sigma,
            proportional,
            angular_sigma,
            dropout,
            spurious,
            resolution,
            no_hit,
            motion_distortion
        );
        n
    }
}

/// Range-noise figures of real 2D LiDARs, from their datasheets. A profile sets only the
/// range-noise terms (bias, σ, proportional σ, quantisation); dropout, spurious returns,
/// bearing jitter and the no-return encoding stay as the scenario has them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NoiseProfile {
    /// Exact ranges: every noise term zero (dropout and spurious returns too).
    Ideal,
    /// SICK TiM551 (TiM55x/TiM56x operating instructions, 8015886, technical data: "measurement
    /// error (typically): statistical (1σ) 20 mm, systematic ±60 mm"). σ = 0.02 m; the
    /// systematic error is applied at its worst case, a constant +0.06 m bias.
    SickTim551,
    /// Slamtec RPLIDAR A1M8 (datasheet rev. 3.0, measurement performance: "distance
    /// resolution < 1 % of the distance, all distance range"; < 0.5 mm below 1.5 m). Taken as a
    /// range-proportional σ of 1 % and a 0.5 mm quantisation.
    RplidarA1,
}

impl NoiseProfile {
    pub const ALL: [NoiseProfile; 3] = [NoiseProfile::Ideal, NoiseProfile::SickTim551, NoiseProfile::RplidarA1];

    /// The name used in scenario and suite files.
    pub fn name(self) -> &'static str {
        match self {
            NoiseProfile::Ideal => "ideal",
            NoiseProfile::SickTim551 => "sick_tim551",
            NoiseProfile::RplidarA1 => "rplidar_a1",
        }
    }

    pub fn apply(self, n: &mut LidarNoise) {
        match self {
            NoiseProfile::Ideal => {
                let keep = (n.no_hit, n.motion_distortion);
                *n = LidarNoise::none();
                (n.no_hit, n.motion_distortion) = keep;
            }
            NoiseProfile::SickTim551 => {
                n.bias = 0.06;
                n.gaussian_sigma = 0.02;
                n.proportional = 0.0;
                n.resolution = 0.0;
            }
            NoiseProfile::RplidarA1 => {
                n.bias = 0.0;
                n.gaussian_sigma = 0.0;
                n.proportional = 0.01;
                n.resolution = 0.0005;
            }
        }
    }
}
