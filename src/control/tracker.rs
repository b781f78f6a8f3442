//! A unicycle waypoint controller with speed limits and a stopping-distance profile.

use crate::robot::DriveSpec;
use crate::world::{wrap_angle, Pose2};

/// Controller settings (SI units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackerParams {
    /// Linear speed limit (m/s).
    pub max_v: f64,
    /// Turn-rate limit (rad/s).
    pub max_omega: f64,
    /// Deceleration used to plan the approach (m/s²): v ≤ √(2·a·d) so the robot can stop at
    /// the waypoint.
    pub max_decel: f64,
    /// Arrival radius (m), judged on the continuous position.
    pub tolerance: f64,
    /// Heading gain (1/s): ω = k·heading error, saturated.
    pub k_heading: f64,
    /// Above this heading error (rad) the robot turns in place before driving.
    pub turn_in_place: f64,
}

impl TrackerParams {
    /// Limits taken from the drive: top speed, the in-place turn rate a wheel-speed budget
    /// allows, and the wheel acceleration; `tolerance` from the scenario.
    pub fn for_drive(drive: &DriveSpec, tolerance: f64) -> Self {
        let decel = if drive.max_wheel_accel.is_finite() { drive.max_wheel_accel } else { 10.0 };
        TrackerParams {
            max_v: drive.max_speed(),
            max_omega: drive.max_yaw_rate().min(std::f64::consts::PI),
            max_decel: decel,
            tolerance,
            k_heading: 2.5,
            turn_in_place: std::f64::consts::FRAC_PI_3,
        }
    }
}

/// One control output.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackerCommand {
    pub v: f64,
    pub omega: f64,
    /// The robot is within `tolerance` of the waypoint (the command is then zero).
    pub arrived: bool,
    /// Distance to the waypoint (m).
    pub distance: f64,
}

/// Stateless unicycle controller: `command(pose, waypoint)` depends on nothing else, so it
/// replays exactly and can be shared by all robots of one type.
///
/// Law: with distance d and heading error α to the waypoint, ω = sat(k·α, max_omega);
/// if |α| > turn_in_place then v = 0, else v = min(max_v, √(2·max_decel·d)) · cos α.
/// Arrival is `d ≤ tolerance` in continuous space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WaypointTracker {
    pub params: TrackerParams,
}

impl WaypointTracker {
    pub fn new(params: TrackerParams) -> Self {
        WaypointTracker { params }
    }

    pub fn command(&self, pose: &Pose2, waypoint: (f64, f64)) -> TrackerCommand {
        let p = &self.params;
        let (dx, dy) = (waypoint.0 - pose.x, waypoint.1 - pose.y);
        let d = dx.hypot(dy);
        if d <= p.tolerance {
            return TrackerCommand { v: 0.0, omega: 0.0, arrived: true, distance: d };
        }
        let alpha = wrap_angle(dy.atan2(dx) - pose.yaw);
        let omega = (p.k_heading * alpha).clamp(-p.max_omega, p.max_omega);
        let v =
            if alpha.abs() > p.turn_in_place { 0.0 } else { p.max_v.min((2.0 * p.max_decel * d).sqrt()) * alpha.cos() };
        TrackerCommand { v, omega, arrived: false, distance: d }
    }
}
