//! Run recording: an MCAP writer in the ROS 2 profile (CDR messages, `ros2msg` schemas,
//! sim-time stamps) that rosbag2, rosbags, Foxglove and the `mcap` readers open.

mod error;
mod info;
mod inputs;
pub mod msg;
mod physics_run;
mod qos;
mod rate;
mod recorder;
pub mod recover;
pub mod schema;
pub mod synthetic;

pub use error::RecordError;
pub use info::{RecordInfo, METADATA_NAME};
pub use inputs::{
    occupancy_from_codes, ros_occupancy, GridView, LidarParams, MapTopic, OdomSample, Pose2, RobotStreams, RobotTf,
    ShelfBox,
};
pub use physics_run::PhysicsRecorder;
pub use qos::Qos;
pub use rate::RateLimiter;
pub use recorder::{
    check_record_path, is_ros_name_token, RecordSummary, Recorder, RecorderOptions, LIBRARY, MAP_FRAME,
};

/// Seconds of sim time to the recorder's nanoseconds (rounded; negative clamps to 0).
pub fn secs_to_ns(t: f64) -> u64 {
    if t <= 0.0 {
        0
    } else {
        (t * 1e9).round() as u64
    }
}
