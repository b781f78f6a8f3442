//! ROS 2 message types as serde structs (CDR little-endian via the `cdr` crate), grouped by
//! ROS package, each with its `.msg` definition.

pub mod builtin_interfaces;
pub mod geometry_msgs;
pub mod nav_msgs;
pub mod rosgraph_msgs;
pub mod sensor_msgs;
pub mod std_msgs;
pub mod tf2_msgs;
pub mod visualization_msgs;

pub use builtin_interfaces::{Duration, Time};
pub use geometry_msgs::{
    Covariance, Point, PointStamped, Pose, PoseStamped, PoseWithCovariance, Quaternion, Transform, TransformStamped,
    Twist, TwistWithCovariance, Vector3,
};
pub use nav_msgs::{MapMetaData, OccupancyGrid, Odometry, Path};
pub use rosgraph_msgs::Clock;
pub use sensor_msgs::{CompressedImage, LaserScan};
pub use std_msgs::{ColorRGBA, Header};
pub use tf2_msgs::TFMessage;
pub use visualization_msgs::{Marker, MarkerArray, MeshFile, UVCoordinate};

/// A ROS 2 message type: its name as `.msg` files refer to it (`pkg/Type`) and its own
/// definition text (dependencies are resolved by [`crate::record::schema`]).
pub trait RosMessage: serde::Serialize {
    /// `pkg/Type`, as written in a field declaration and after `MSG: ` in a schema.
    const TYPE: &'static str;
    /// The `.msg` text of this type alone (fields and constants; comments omitted).
    const DEFINITION: &'static str;
}

macro_rules! ros_message {
    ($($t:ty),* $(,)?) => {
        $(impl RosMessage for $t {
            const TYPE: &'static str = <$t>::TYPE;
            const DEFINITION: &'static str = <$t>::DEFINITION;
        })*

        /// The definition text of every type in this module, by `pkg/Type` name.
        pub fn definition_of(type_name: &str) -> Option<&'static str> {
            $(if type_name == <$t>::TYPE {
                return Some(<$t>::DEFINITION);
            })*
            None
        }

        /// Every message type this module defines, as `pkg/Type`.
        pub const ALL_TYPES: &[&str] = &[$(<$t>::TYPE),*];
    };
}

ros_message!(
    Time,
    Duration,
    Header,
    ColorRGBA,
    Point,
    Vector3,
    Quaternion,
    Pose,
    Twist,
    PoseWithCovariance,
    TwistWithCovariance,
    PoseStamped,
    PointStamped,
    Transform,
    TransformStamped,
    LaserScan,
    CompressedImage,
    Odometry,
    Path,
    MapMetaData,
    OccupancyGrid,
    TFMessage,
    Clock,
    UVCoordinate,
    MeshFile,
    Marker,
    MarkerArray,
);
