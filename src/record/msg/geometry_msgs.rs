//! `geometry_msgs`: points, poses, twists, transforms and their stamped forms (3D types; the
//! simulator fills z = 0 and rotations about z only).

use serde::de::{Error as _, SeqAccess, Visitor};
use serde::ser::SerializeTuple;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::std_msgs::Header;

/// `geometry_msgs/msg/Point`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl Point {
    pub const TYPE: &'static str = "geometry_msgs/Point";
    pub const DEFINITION: &'static str = "float64 x\nfloat64 y\nfloat64 z\n";
}

/// `geometry_msgs/msg/Vector3`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl Vector3 {
    pub const TYPE: &'static str = "geometry_msgs/Vector3";
    pub const DEFINITION: &'static str = "float64 x\nfloat64 y\nfloat64 z\n";
}

/// `geometry_msgs/msg/Quaternion` (x, y, z, w).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }
    }
}

impl Quaternion {
    pub const TYPE: &'static str = "geometry_msgs/Quaternion";
    pub const DEFINITION: &'static str = "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n";

    /// The rotation by `yaw` radians about +z (REP-103: counter-clockwise seen from above).
    pub fn from_yaw(yaw: f64) -> Self {
        let (s, c) = (0.5 * yaw).sin_cos();
        Quaternion { x: 0.0, y: 0.0, z: s, w: c }
    }

    /// The yaw of a rotation about z (the inverse of [`Quaternion::from_yaw`]).
    pub fn yaw(&self) -> f64 {
        (2.0 * (self.w * self.z + self.x * self.y)).atan2(1.0 - 2.0 * (self.y * self.y + self.z * self.z))
    }
}

/// `geometry_msgs/msg/Pose`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub position: Point,
    pub orientation: Quaternion,
}

impl Pose {
    pub const TYPE: &'static str = "geometry_msgs/Pose";
    pub const DEFINITION: &'static str = "Point position\nQuaternion orientation\n";

    /// A planar pose: position (x, y, 0), heading `yaw` about +z.
    pub fn planar(x: f64, y: f64, yaw: f64) -> Self {
        Pose { position: Point { x, y, z: 0.0 }, orientation: Quaternion::from_yaw(yaw) }
    }
}

/// `geometry_msgs/msg/Twist`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    pub linear: Vector3,
    pub angular: Vector3,
}

impl Twist {
    pub const TYPE: &'static str = "geometry_msgs/Twist";
    pub const DEFINITION: &'static str = "Vector3 linear\nVector3 angular\n";
}

/// A row-major 6×6 covariance over (x, y, z, rot x, rot y, rot z): the `float64[36]` field of
/// the `*WithCovariance` messages. CDR writes a fixed-size array as its elements without a
/// length, which is a serde tuple (serde's own array impls stop at 32 elements).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Covariance(pub [f64; 36]);

impl Default for Covariance {
    fn default() -> Self {
        Covariance([0.0; 36])
    }
}

impl Covariance {
    /// A diagonal covariance; `diag[i]` is the variance of component i.
    pub fn diagonal(diag: [f64; 6]) -> Self {
        let mut c = [0.0; 36];
        for (i, v) in diag.iter().enumerate() {
            c[i * 6 + i] = *v;
        }
        Covariance(c)
    }
}

impl Serialize for Covariance {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut t = serializer.serialize_tuple(36)?;
        for v in &self.0 {
            t.serialize_element(v)?;
        }
        t.end()
    }
}

impl<'de> Deserialize<'de> for Covariance {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Covariance;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("36 float64 values")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Covariance, A::Error> {
                let mut c = [0.0; 36];
                for (i, slot) in c.iter_mut().enumerate() {
                    *slot = seq.next_element()?.ok_or_else(|| A::Error::invalid_length(i, &self))?;
                }
                Ok(Covariance(c))
            }
        }
        deserializer.deserialize_tuple(36, V)
    }
}

/// `geometry_msgs/msg/PoseWithCovariance`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    pub pose: Pose,
    pub covariance: Covariance,
}

impl PoseWithCovariance {
    pub const TYPE: &'static str = "geometry_msgs/PoseWithCovariance";
    pub const DEFINITION: &'static str = "Pose pose\nfloat64[36] covariance\n";
}

/// `geometry_msgs/msg/TwistWithCovariance`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    pub twist: Twist,
    pub covariance: Covariance,
}

impl TwistWithCovariance {
    pub const TYPE: &'static str = "geometry_msgs/TwistWithCovariance";
    pub const DEFINITION: &'static str = "Twist twist\nfloat64[36] covariance\n";
}

/// `geometry_msgs/msg/PoseStamped`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseStamped {
    pub header: Header,
    pub pose: Pose,
}

impl PoseStamped {
    pub const TYPE: &'static str = "geometry_msgs/PoseStamped";
    pub const DEFINITION: &'static str = "std_msgs/Header header\nPose pose\n";
}

/// `geometry_msgs/msg/PointStamped`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PointStamped {
    pub header: Header,
    pub point: Point,
}

impl PointStamped {
    pub const TYPE: &'static str = "geometry_msgs/PointStamped";
    pub const DEFINITION: &'static str = "std_msgs/Header header\nPoint point\n";
}

/// `geometry_msgs/msg/Transform`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    pub translation: Vector3,
    pub rotation: Quaternion,
}

impl Transform {
    pub const TYPE: &'static str = "geometry_msgs/Transform";
    pub const DEFINITION: &'static str = "Vector3 translation\nQuaternion rotation\n";

    /// A planar transform: translation (x, y, 0), rotation `yaw` about +z.
    pub fn planar(x: f64, y: f64, yaw: f64) -> Self {
        Transform { translation: Vector3 { x, y, z: 0.0 }, rotation: Quaternion::from_yaw(yaw) }
    }
}

/// `geometry_msgs/msg/TransformStamped`: `transform` maps `child_frame_id` coordinates into
/// `header.frame_id` coordinates.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    pub header: Header,
    pub child_frame_id: String,
    pub transform: Transform,
}

impl TransformStamped {
    pub const TYPE: &'static str = "geometry_msgs/TransformStamped";
    pub const DEFINITION: &'static str = "std_msgs/Header header\nstring child_frame_id\nTransform transform\n";
}
