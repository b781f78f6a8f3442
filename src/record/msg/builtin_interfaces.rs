//! `builtin_interfaces`: the time types every stamped ROS 2 message carries.

use serde::{Deserialize, Serialize};

/// `builtin_interfaces/msg/Time`: a point in (sim) time as whole seconds plus nanoseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

impl Time {
    pub const TYPE: &'static str = "builtin_interfaces/Time";
    pub const DEFINITION: &'static str = "int32 sec\nuint32 nanosec\n";

    /// Splits nanoseconds since the start of the simulation into (sec, nanosec). Sim time fits
    /// an `i32` of seconds for 68 years of simulated time; beyond that the seconds saturate.
    pub fn from_ns(ns: u64) -> Self {
        let sec = (ns / 1_000_000_000).min(i32::MAX as u64) as i32;
        Time { sec, nanosec: (ns % 1_000_000_000) as u32 }
    }

    /// The inverse of [`Time::from_ns`] (negative seconds clamp to zero).
    pub fn to_ns(self) -> u64 {
        self.sec.max(0) as u64 * 1_000_000_000 + self.nanosec as u64
    }
}

/// `builtin_interfaces/msg/Duration` (used by `Marker.lifetime`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Duration {
    pub sec: i32,
    pub nanosec: u32,
}

impl Duration {
    pub const TYPE: &'static str = "builtin_interfaces/Duration";
    pub const DEFINITION: &'static str = "int32 sec\nuint32 nanosec\n";
}
