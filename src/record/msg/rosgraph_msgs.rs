//! `rosgraph_msgs`: the `/clock` message that lets ROS tools run on sim time.

use serde::{Deserialize, Serialize};

use super::builtin_interfaces::Time;

/// `rosgraph_msgs/msg/Clock`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Clock {
    pub clock: Time,
}

impl Clock {
    pub const TYPE: &'static str = "rosgraph_msgs/Clock";
    pub const DEFINITION: &'static str = "builtin_interfaces/Time clock\n";
}
