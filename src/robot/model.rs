//! The static, planar description of one robot type (what the simulator needs from a URDF).

use crate::world::Pose2;
use std::path::PathBuf;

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
    /// The URDF this came from (for messages and logs).
    pub source: PathBuf,
    pub footprint: Footprint,
    /// Total mass of all links (kg); a missing `<inertial>` counts as 0, and a total of 0
    /// falls back to 1 kg so the body stays dynamic.
    pub mass: f64,
    pub drive: DriveSpec,
    pub lidar: LidarSpec,
}
