//! `tf2_msgs`: the message of `/tf` and `/tf_static`.

use serde::{Deserialize, Serialize};

use super::geometry_msgs::TransformStamped;

/// `tf2_msgs/msg/TFMessage`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TFMessage {
    pub transforms: Vec<TransformStamped>,
}

impl TFMessage {
    pub const TYPE: &'static str = "tf2_msgs/TFMessage";
    pub const DEFINITION: &'static str = "geometry_msgs/TransformStamped[] transforms\n";
}
