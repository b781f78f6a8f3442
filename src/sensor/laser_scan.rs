//! The LaserScan-like output of one LiDAR sweep (sensor_msgs/LaserScan fields, SI units).

use crate::world::{Pose2, PoseSpan};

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

/// What one range value means, decoded from any [`crate::sensor::NoHit`] encoding.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BeamReturn {
    /// An obstacle at this range (m).
    Hit(f64),
    /// Nothing within `range_max`: the beam saw free space up to `range_max`.
    NoReturn,
    /// Something closer than `range_min`.
    TooClose,
    /// Unknown (NaN): the beam tells nothing.
    Invalid,
}

impl LaserScan {
    /// Decodes beam `i`. With the `MaxRange` encoding, `range_max` reads as no return and `0`
    /// as too close; with `Nan`, NaN is [`BeamReturn::Invalid`].
    pub fn beam(&self, i: usize) -> BeamReturn {
        let r = self.ranges[i];
        if r.is_nan() {
            BeamReturn::Invalid
        } else if r == f32::INFINITY || r as f64 >= self.range_max {
            BeamReturn::NoReturn
        } else if r == f32::NEG_INFINITY || (r as f64) < self.range_min {
            BeamReturn::TooClose
        } else {
            BeamReturn::Hit(r as f64)
        }
    }

    /// The point in `map` at `range` along beam `i` (from the beam's own origin).
    pub fn point(&self, i: usize, range: f64) -> (f64, f64) {
        let o = self.beam_origin(i);
        let th = o.yaw + self.angle(i);
        (o.x + range * th.cos(), o.y + range * th.sin())
    }

    /// The nominal bearing of beam `i` in the laser frame.
    pub fn angle(&self, i: usize) -> f64 {
        self.angle_min + i as f64 * self.angle_increment
    }

    /// The laser pose in `map` when beam `i` was measured (interpolated along the sweep).
    pub fn beam_origin(&self, i: usize) -> Pose2 {
        self.origins().at(i)
    }

    /// The beams' origins ([`Self::beam_origin`]), with the sweep's constants worked out once.
    pub fn origins(&self) -> BeamOrigins {
        let n = self.ranges.len();
        BeamOrigins {
            span: PoseSpan::between(&self.sensor_pose, &self.sensor_pose_end),
            last: if n > 1 { (n - 1) as f64 } else { 0.0 },
        }
    }
}

/// Where each beam of a sweep starts: the first beam's pose interpolated towards the last's
/// ([`Pose2::interpolate`]) at `t = i/(n − 1)`.
#[derive(Clone, Copy, Debug)]
pub struct BeamOrigins {
    span: PoseSpan,
    /// `n − 1` (0 for a single beam).
    last: f64,
}

impl BeamOrigins {
    #[inline]
    pub fn at(&self, i: usize) -> Pose2 {
        self.span.at(if self.last > 0.0 { i as f64 / self.last } else { 0.0 })
    }

    /// The turn (rad, wrapped) from the first beam's pose to the last's.
    pub fn turn(&self) -> f64 {
        self.span.turn()
    }
}
