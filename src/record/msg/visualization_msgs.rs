//! `visualization_msgs`: markers (the shelves are drawn as CUBE markers).

use serde::{Deserialize, Serialize};

use super::builtin_interfaces::Duration;
use super::geometry_msgs::{Point, Pose, Vector3};
use super::sensor_msgs::CompressedImage;
use super::std_msgs::{ColorRGBA, Header};

/// `visualization_msgs/msg/UVCoordinate` (texture coordinates; unused here).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct UVCoordinate {
    pub u: f32,
    pub v: f32,
}

impl UVCoordinate {
    pub const TYPE: &'static str = "visualization_msgs/UVCoordinate";
    pub const DEFINITION: &'static str = "float32 u\nfloat32 v\n";
}

/// `visualization_msgs/msg/MeshFile` (embedded mesh; unused here).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MeshFile {
    pub filename: String,
    pub data: Vec<u8>,
}

impl MeshFile {
    pub const TYPE: &'static str = "visualization_msgs/MeshFile";
    pub const DEFINITION: &'static str = "string filename\nuint8[] data\n";
}

/// `visualization_msgs/msg/Marker` (the Jazzy field set, which Humble shares).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Marker {
    pub header: Header,
    pub ns: String,
    pub id: i32,
    pub r#type: i32,
    pub action: i32,
    pub pose: Pose,
    pub scale: Vector3,
    pub color: ColorRGBA,
    pub lifetime: Duration,
    pub frame_locked: bool,
    pub points: Vec<Point>,
    pub colors: Vec<ColorRGBA>,
    pub texture_resource: String,
    pub texture: CompressedImage,
    pub uv_coordinates: Vec<UVCoordinate>,
    pub text: String,
    pub mesh_resource: String,
    pub mesh_file: MeshFile,
    pub mesh_use_embedded_materials: bool,
}

impl Marker {
    pub const TYPE: &'static str = "visualization_msgs/Marker";
    pub const CUBE: i32 = 1;
    pub const ADD: i32 = 0;
    pub const DELETE: i32 = 2;
    pub const DELETEALL: i32 = 3;
    pub const DEFINITION: &'static str = "int32 ARROW=0\n\
int32 CUBE=1\n\
int32 SPHERE=2\n\
int32 CYLINDER=3\n\
int32 LINE_STRIP=4\n\
int32 LINE_LIST=5\n\
int32 CUBE_LIST=6\n\
int32 SPHERE_LIST=7\n\
int32 POINTS=8\n\
int32 TEXT_VIEW_FACING=9\n\
int32 MESH_RESOURCE=10\n\
int32 TRIANGLE_LIST=11\n\
int32 ARROW_STRIP=12\n\
\n\
int32 ADD=0\n\
int32 MODIFY=0\n\
int32 DELETE=2\n\
int32 DELETEALL=3\n\
\n\
std_msgs/Header header\n\
string ns\n\
int32 id\n\
int32 type\n\
int32 action\n\
geometry_msgs/Pose pose\n\
geometry_msgs/Vector3 scale\n\
std_msgs/ColorRGBA color\n\
builtin_interfaces/Duration lifetime\n\
bool frame_locked\n\
geometry_msgs/Point[] points\n\
std_msgs/ColorRGBA[] colors\n\
string texture_resource\n\
sensor_msgs/CompressedImage texture\n\
UVCoordinate[] uv_coordinates\n\
string text\n\
string mesh_resource\n\
MeshFile mesh_file\n\
bool mesh_use_embedded_materials\n";
}

/// `visualization_msgs/msg/MarkerArray`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MarkerArray {
    pub markers: Vec<Marker>,
}

impl MarkerArray {
    pub const TYPE: &'static str = "visualization_msgs/MarkerArray";
    pub const DEFINITION: &'static str = "Marker[] markers\n";
}
