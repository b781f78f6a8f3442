//! The LaserScan-like output of one LiDAR sweep (sensor_msgs/LaserScan fields, SI units).

use crate::world::Pose2;

/// One sweep, laid out like `sensor_msgs/LaserScan`. Beam `i` points at
/// `angle_min + i·angle_increment` in the laser frame and was measured at
/// `stamp + i·time_increment`. Ranges follow REP-117 by default: `+inf` = no return,
/// `-inf` = closer than `range_min` (see [`crate::sensor::NoHit`] for the other encodings).
#[derive(Clone, Debug, PartialEq)]
pub struct LaserScan {
    /// Simulation time of the first beam (s).
    pub stamp: f64,
    /// The laser link's name (the TF frame of the ranges).
    pub frame_id: String,
    pub angle_min: f64,
    pub angle_max: f64,
    pub angle_increment: f64,
    /// Time between beams (s); 0 when the sweep is simulated as instantaneous.
    pub time_increment: f64,
    /// Time between scans (s).
    pub scan_time: f64,
    pub range_min: f64,
    pub range_max: f64,
    pub ranges: Vec<f32>,
    /// The laser frame's pose in `map` at `stamp` (first beam).
    pub sensor_pose: Pose2,
    /// The laser frame's pose in `map` at the last beam (equal to `sensor_pose` without
    /// motion distortion).
    pub sensor_pose_end: Pose2,
}

impl LaserScan {
    /// The nominal bearing of beam `i` in the laser frame.
    pub fn angle(&self, i: usize) -> f64 {
        self.angle_min + i as f64 * self.angle_increment
    }

    /// The laser pose in `map` when beam `i` was measured (interpolated along the sweep).
    pub fn beam_origin(&self, i: usize) -> Pose2 {
        let n = self.ranges.len();
        let t = if n > 1 {
            i as f64 / (n - 1) as f64
        } else {
            0.0
        };
        self.sensor_pose.interpolate(&self.sensor_pose_end, t)
    }
}
