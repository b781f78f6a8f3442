//! `sensor_msgs`: the planar LiDAR scan (and the image type a marker may carry).

use serde::{Deserialize, Serialize};

use super::std_msgs::Header;

/// `sensor_msgs/msg/LaserScan`. Beam i points at `angle_min + i * angle_increment` in the
/// header frame. REP-117: a beam with no return is `+inf`, a reading too close to be valid is
/// `-inf`, an invalid reading is NaN.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LaserScan {
    pub header: Header,
    pub angle_min: f32,
    pub angle_max: f32,
    pub angle_increment: f32,
    pub time_increment: f32,
    pub scan_time: f32,
    pub range_min: f32,
    pub range_max: f32,
    pub ranges: Vec<f32>,
    pub intensities: Vec<f32>,
}

impl LaserScan {
    pub const TYPE: &'static str = "sensor_msgs/LaserScan";
    pub const DEFINITION: &'static str = "std_msgs/Header header\n\
float32 angle_min\n\
float32 angle_max\n\
float32 angle_increment\n\
float32 time_increment\n\
float32 scan_time\n\
float32 range_min\n\
float32 range_max\n\
float32[] ranges\n\
float32[] intensities\n";
}

/// `sensor_msgs/msg/CompressedImage`: only present as the (empty) `Marker.texture` field.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CompressedImage {
    pub header: Header,
    pub format: String,
    pub data: Vec<u8>,
}

impl CompressedImage {
    pub const TYPE: &'static str = "sensor_msgs/CompressedImage";
    pub const DEFINITION: &'static str = "std_msgs/Header header\nstring format\nuint8[] data\n";
}
