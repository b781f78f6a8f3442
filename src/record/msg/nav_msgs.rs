//! `nav_msgs`: odometry, planned paths and occupancy grids.

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::builtin_interfaces::Time;
use super::geometry_msgs::{Pose, PoseStamped, PoseWithCovariance, TwistWithCovariance};
use super::std_msgs::Header;

/// `nav_msgs/msg/Odometry`: pose in `header.frame_id` (odom), twist in `child_frame_id`
/// (base_link).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Odometry {
    pub header: Header,
    pub child_frame_id: String,
    pub pose: PoseWithCovariance,
    pub twist: TwistWithCovariance,
}

impl Odometry {
    pub const TYPE: &'static str = "nav_msgs/Odometry";
    pub const DEFINITION: &'static str = "std_msgs/Header header\n\
string child_frame_id\n\
geometry_msgs/PoseWithCovariance pose\n\
geometry_msgs/TwistWithCovariance twist\n";
}

/// `nav_msgs/msg/Path`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Path {
    pub header: Header,
    pub poses: Vec<PoseStamped>,
}

impl Path {
    pub const TYPE: &'static str = "nav_msgs/Path";
    pub const DEFINITION: &'static str = "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses\n";
}

/// `nav_msgs/msg/MapMetaData`: `origin` is the pose of the corner of cell (0, 0) in the
/// header frame; cells are `resolution` metres square.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MapMetaData {
    pub map_load_time: Time,
    pub resolution: f32,
    pub width: u32,
    pub height: u32,
    pub origin: Pose,
}

impl MapMetaData {
    pub const TYPE: &'static str = "nav_msgs/MapMetaData";
    pub const DEFINITION: &'static str = "builtin_interfaces/Time map_load_time\n\
float32 resolution\n\
uint32 width\n\
uint32 height\n\
geometry_msgs/Pose origin\n";
}

/// `nav_msgs/msg/OccupancyGrid`: row-major cells starting at (0, 0), x fastest; values are
/// occupancy probabilities in percent (0 free … 100 occupied), -1 unknown.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct OccupancyGrid {
    pub header: Header,
    pub info: MapMetaData,
    #[serde(serialize_with = "int8_as_bytes", deserialize_with = "int8_from_seq")]
    pub data: Vec<i8>,
}

impl OccupancyGrid {
    pub const TYPE: &'static str = "nav_msgs/OccupancyGrid";
    pub const DEFINITION: &'static str = "std_msgs/Header header\nMapMetaData info\nint8[] data\n";
}

/// An `int8[]` is a length plus raw bytes in CDR, exactly what `serialize_bytes` writes; this
/// writes a large grid in one copy instead of one serializer call per cell.
fn int8_as_bytes<S: Serializer>(data: &[i8], serializer: S) -> Result<S::Ok, S::Error> {
    // SAFETY: i8 and u8 have the same size, alignment and validity (every bit pattern is
    // valid), so a slice of one is a slice of the other.
    let bytes = unsafe { std::slice::from_raw_parts(data.as_ptr().cast::<u8>(), data.len()) };
    serializer.serialize_bytes(bytes)
}

fn int8_from_seq<'de, D: Deserializer<'de>>(deserializer: D) -> Result<Vec<i8>, D::Error> {
    Vec::<i8>::deserialize(deserializer)
}
