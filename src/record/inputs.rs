//! The plain values the run loop hands to the [`super::Recorder`]: planar poses, LiDAR
//! geometry, odometry samples, shelf boxes and map views. They carry no ROS types, so the
//! simulation never depends on the message layer.

use crate::map::{codes, MapInfo};

/// Planar poses are the world's (REP-103: x forward, y left, yaw counter-clockwise).
pub use crate::world::Pose2;

/// The fixed geometry of one robot's 2D LiDAR, copied into every `LaserScan`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LidarParams {
    /// Angle of the first beam (rad, in the laser frame).
    pub angle_min: f32,
    /// Angle between consecutive beams (rad).
    pub angle_increment: f32,
    /// Number of beams per scan.
    pub beams: usize,
    /// Time between beams (s); 0 for a scan taken at one instant.
    pub time_increment: f32,
    /// Time between scans (s).
    pub scan_time: f32,
    pub range_min: f32,
    pub range_max: f32,
}

impl LidarParams {
    /// `angle_max` as ROS defines it: the angle of the last beam.
    pub fn angle_max(&self) -> f32 {
        self.angle_min + self.angle_increment * (self.beams.saturating_sub(1)) as f32
    }
}

/// One robot's recorded streams: its namespace (`robot_0`, used for topics `/robot_0/...` and
/// frame prefixes `robot_0/odom`, ...), its LiDAR and where the LiDAR sits on the base.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotStreams {
    pub name: String,
    pub lidar: LidarParams,
    /// `base_link → laser`, published once on `/tf_static`.
    pub laser_mount: Pose2,
}

/// One odometry reading: the pose in the robot's odom frame, body velocities, and variances
/// (the covariance diagonal; the planar model leaves z, roll and pitch at zero).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OdomSample {
    pub pose: Pose2,
    /// Forward speed (m/s, base_link x).
    pub v: f64,
    /// Yaw rate (rad/s).
    pub w: f64,
    /// Variances of x, y, yaw (m², m², rad²).
    pub pose_var: [f64; 3],
    /// Variances of v and w.
    pub twist_var: [f64; 2],
}

/// A robot's two tf links at one instant: `map → odom` (the odometry drift correction) and
/// `odom → base_link` (the odometry pose).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RobotTf {
    pub map_to_odom: Pose2,
    pub odom_to_base: Pose2,
}

/// A shelf as a box on the floor: centre, heading, footprint and height (metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShelfBox {
    pub center: Pose2,
    pub size_x: f64,
    pub size_y: f64,
    pub height: f64,
}

/// The four map topics.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MapTopic {
    /// `/map/prior`: the out-of-date map the robots start from.
    Prior,
    /// `/map/truth`: the ground-truth shelf layout.
    Truth,
    /// `/map/current`: what the robots' scans have revealed so far.
    Current,
    /// `/map/combined`: current map with the prior filling the unobserved cells.
    Combined,
}

impl MapTopic {
    pub const ALL: [MapTopic; 4] = [MapTopic::Prior, MapTopic::Truth, MapTopic::Current, MapTopic::Combined];

    pub fn topic(self) -> &'static str {
        match self {
            MapTopic::Prior => "/map/prior",
            MapTopic::Truth => "/map/truth",
            MapTopic::Current => "/map/current",
            MapTopic::Combined => "/map/combined",
        }
    }

    pub(crate) fn index(self) -> usize {
        self as usize
    }
}

/// An occupancy grid in ROS values, borrowed from the caller: `data[row * width + col]`,
/// row 0 at `origin_y`, values 0 (free) … 100 (occupied), -1 unknown.
#[derive(Clone, Copy, Debug)]
pub struct GridView<'a> {
    pub width: u32,
    pub height: u32,
    /// Cell edge (m).
    pub resolution: f32,
    /// World position of the outer corner of cell (0, 0) (m).
    pub origin_x: f64,
    pub origin_y: f64,
    pub data: &'a [i8],
}

/// The ROS occupancy value of a reference cell code (`crate::map::codes`). The two
/// "unverified" codes of the combined map are the prior's belief, not an observation, so they
/// get 25 / 75 (probably free / probably occupied) rather than 0 / 100; any other code is -1.
pub fn ros_occupancy(code: u8) -> i8 {
    match code {
        codes::FREE => 0,
        codes::OCCUPIED => 100,
        codes::FALSE_POSITIVE => 25,
        codes::FALSE_NEGATIVE => 75,
        _ => -1,
    }
}

/// Converts a grid of reference codes into ROS occupancy values, reusing `out`.
/// `MapInfo`'s origin is read as the corner of cell (0, 0), as in ROS map_server.
pub fn occupancy_from_codes(map: &MapInfo, out: &mut Vec<i8>) {
    out.clear();
    out.extend(map.grid.data.iter().map(|&c| ros_occupancy(c)));
}
