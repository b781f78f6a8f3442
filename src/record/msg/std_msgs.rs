//! `std_msgs`: the header of stamped messages and the marker colour.

use serde::{Deserialize, Serialize};

use super::builtin_interfaces::Time;

/// `std_msgs/msg/Header`: stamp (sim time) and the frame the data is expressed in.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

impl Header {
    pub const TYPE: &'static str = "std_msgs/Header";
    pub const DEFINITION: &'static str = "builtin_interfaces/Time stamp\nstring frame_id\n";

    pub fn new(stamp_ns: u64, frame_id: impl Into<String>) -> Self {
        Header { stamp: Time::from_ns(stamp_ns), frame_id: frame_id.into() }
    }
}

/// `std_msgs/msg/ColorRGBA`, components in [0, 1].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ColorRGBA {
    pub r: f32,
    pub g: f32,
    pub b: f32,
    pub a: f32,
}

impl ColorRGBA {
    pub const TYPE: &'static str = "std_msgs/ColorRGBA";
    pub const DEFINITION: &'static str = "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n";
}
