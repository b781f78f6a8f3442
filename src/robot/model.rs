//! The static, planar description of one robot type (what the simulator needs from a URDF).

use crate::error::{InputError, InputResult};
use crate::world::Pose2;
use std::path::{Path, PathBuf};

/// Used when no wheel joint has a `<limit velocity>`: top speed of the wheel rims (m/s).
pub const DEFAULT_MAX_SPEED: f64 = 1.0;
/// Used when the diff-drive plugin has no `<max_wheel_acceleration>` (m/s² at the rim).
pub const DEFAULT_MAX_WHEEL_ACCEL: f64 = 1.0;

/// The robot's outline on the floor, in `base_link` (planar projection of the base_link
/// collision geometry).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Footprint {
    /// A box: centre offset and yaw in base_link, extents along its own x and y (m).
    Rect { offset: Pose2, size_x: f64, size_y: f64 },
    /// A cylinder or sphere: centre offset in base_link and radius (m).
    Circle { offset: Pose2, radius: f64 },
}

impl Footprint {
    /// Radius of the smallest base_link-centred disc containing the footprint.
    pub fn bounding_radius(&self) -> f64 {
        match *self {
            Footprint::Rect { offset, size_x, size_y } => offset.x.hypot(offset.y) + 0.5 * size_x.hypot(size_y),
            Footprint::Circle { offset, radius } => offset.x.hypot(offset.y) + radius,
        }
    }
}

/// Differential-drive parameters (gazebo_ros_diff_drive semantics).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveSpec {
    /// Distance between the wheel contact points (m).
    pub wheel_separation: f64,
    /// Wheel radius (m).
    pub wheel_radius: f64,
    /// Largest wheel rim speed (m/s); also the robot's top linear speed.
    pub max_wheel_speed: f64,
    /// Largest change of a wheel's rim speed per second (m/s²). gazebo_ros_diff_drive applies
    /// `max_wheel_acceleration` to the rim speed, so the same number means the same here.
    pub max_wheel_accel: f64,
    /// `<max_wheel_torque>` (N·m), kept for reference; the planar model does not use torque.
    pub max_wheel_torque: Option<f64>,
}

impl DriveSpec {
    /// Top linear speed (m/s): both wheels at the rim speed limit.
    pub fn max_speed(&self) -> f64 {
        self.max_wheel_speed
    }
    /// Top turn rate in place (rad/s): wheels at ±max rim speed.
    pub fn max_yaw_rate(&self) -> f64 {
        2.0 * self.max_wheel_speed / self.wheel_separation
    }
}

/// A planar LiDAR as a Gazebo `<sensor type="ray">` describes it.
#[derive(Clone, Debug, PartialEq)]
pub struct LidarSpec {
    /// The link the sensor is attached to (the `laser` frame of the scans).
    pub frame: String,
    /// Sensor pose in base_link (planar projection).
    pub pose: Pose2,
    /// Height of the scan plane above base_link (m).
    pub height: f64,
    pub update_rate: f64,
    pub samples: usize,
    pub min_angle: f64,
    pub max_angle: f64,
    pub range_min: f64,
    pub range_max: f64,
    /// Range quantisation step (m); 0 = none.
    pub range_resolution: f64,
    /// Gaussian range noise from `<noise>`: mean (bias) and standard deviation (m).
    pub noise_mean: f64,
    pub noise_stddev: f64,
}

/// Everything physics, sensing and control need about one robot type. Static model data: it
/// never changes during a run, and one model can back any number of robots.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotModel {
    pub name: String,
    /// The description this came from (a URDF, or the SDF model of an SDF-only robot).
    pub source: PathBuf,
    /// The gz-sim / Gazebo SDF model the drive and the LiDAR were read from, when they do not
    /// come from `source`.
    pub gazebo_model: Option<PathBuf>,
    pub footprint: Footprint,
    /// Total mass of all links (kg); a missing `<inertial>` counts as 0, and a total of 0
    /// falls back to 1 kg so the body stays dynamic.
    pub mass: f64,
    pub drive: DriveSpec,
    pub lidar: LidarSpec,
    /// Values the description did not give, one entry per field: `field=value (why)`, e.g.
    /// `max_wheel_speed=1.0 m/s (no <limit velocity> on the wheel joints)`.
    pub defaults_used: Vec<String>,
    /// Values the scenario set over the description's (or the defaults), as `field=value`.
    pub overrides: Vec<String>,
}

impl RobotModel {
    /// One line for the run's log: which defaults and scenario values this robot runs with.
    pub fn provenance_line(&self, robot: &str) -> String {
        let defaults = if self.defaults_used.is_empty() { "none".to_string() } else { self.defaults_used.join(", ") };
        let mut line = format!("{robot} ({}): defaults used: {defaults}", self.name);
        if !self.overrides.is_empty() {
            line.push_str(&format!(" · set by the scenario: {}", self.overrides.join(", ")));
        }
        line
    }

    /// Applies a scenario's [`ModelOverrides`]: the value replaces the description's (or the
    /// default) and the field leaves [`RobotModel::defaults_used`].
    pub fn apply_overrides(&mut self, o: &ModelOverrides) {
        let mut set = |field: &str, unit: &str, v: Option<f64>, slot: &mut f64, defaults: &mut Vec<String>| {
            if let Some(v) = v {
                *slot = v;
                defaults.retain(|d| !d.starts_with(&format!("{field}=")));
                self.overrides.push(format!("{field}={v:?} {unit}"));
            }
        };
        let d = &mut self.defaults_used;
        set("max_wheel_speed", "m/s", o.max_wheel_speed, &mut self.drive.max_wheel_speed, d);
        set("max_wheel_accel", "m/s²", o.max_wheel_accel, &mut self.drive.max_wheel_accel, d);
        set("wheel_separation", "m", o.wheel_separation, &mut self.drive.wheel_separation, d);
        set("wheel_radius", "m", o.wheel_radius, &mut self.drive.wheel_radius, d);
        set("mass", "kg", o.mass, &mut self.mass, d);
    }
}

/// Where a robot's description comes from (a scenario's `[[robots]]` entry).
#[derive(Clone, Debug, PartialEq)]
pub enum RobotDescription {
    /// A URDF (or xacro) file; the drive and the LiDAR come from its `<gazebo>` tags, or from
    /// `gazebo_model` (an SDF model: its diff-drive `<plugin>` and its LiDAR `<sensor>`).
    Urdf { urdf: PathBuf, gazebo_model: Option<PathBuf> },
    /// An SDF model alone: footprint, wheels and LiDAR all from the model.
    Sdf { sdf: PathBuf },
}

impl RobotDescription {
    /// The main description file (the URDF, or the SDF model).
    pub fn path(&self) -> &Path {
        match self {
            RobotDescription::Urdf { urdf, .. } => urdf,
            RobotDescription::Sdf { sdf } => sdf,
        }
    }

    /// Reads the description into a [`RobotModel`].
    pub fn load(&self) -> InputResult<RobotModel> {
        match self {
            RobotDescription::Urdf { urdf, gazebo_model: None } => super::urdf::load_robot(urdf),
            RobotDescription::Urdf { urdf, gazebo_model: Some(sdf) } => super::sdf::load_urdf_with_model(urdf, sdf),
            RobotDescription::Sdf { sdf } => super::sdf::load_sdf_robot(sdf),
        }
    }
}

/// Per-robot values a scenario may set over the description's (`[[robots]]` keys of the same
/// names): what a description lacks, or what the real robot's datasheet says better.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelOverrides {
    /// Top wheel rim speed = top linear speed (m/s).
    pub max_wheel_speed: Option<f64>,
    /// Largest rim acceleration (m/s²).
    pub max_wheel_accel: Option<f64>,
    pub wheel_separation: Option<f64>,
    pub wheel_radius: Option<f64>,
    /// Total mass (kg).
    pub mass: Option<f64>,
}

impl ModelOverrides {
    pub fn is_empty(&self) -> bool {
        *self == ModelOverrides::default()
    }

    /// Every given value a positive finite number; errors name `path` and `field_prefix.key`.
    pub fn check(&self, path: &Path, field_prefix: &str) -> InputResult<()> {
        for (k, v) in [
            ("max_wheel_speed", self.max_wheel_speed),
            ("max_wheel_accel", self.max_wheel_accel),
            ("wheel_separation", self.wheel_separation),
            ("wheel_radius", self.wheel_radius),
            ("mass", self.mass),
        ] {
            if let Some(v) = v {
                if !(v.is_finite() && v > 0.0) {
                    return Err(InputError::new(
                        path,
                        format!("{field_prefix}{k}: must be a positive number, got {}", crate::error::num(v)),
                    ));
                }
            }
        }
        Ok(())
    }
}
