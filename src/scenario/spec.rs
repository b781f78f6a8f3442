//! The parts of a scenario, after path resolution and validation.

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
    /// The URDF (resolved against the scenario file).
    pub urdf: PathBuf,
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
