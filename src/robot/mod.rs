//! Robot descriptions: a planar `RobotModel` read from URDF plus its `<gazebo>` plugin and sensor tags.

mod model;
mod urdf;

pub use model::{DriveSpec, Footprint, LidarSpec, RobotModel, DEFAULT_MAX_SPEED, DEFAULT_MAX_WHEEL_ACCEL};
pub use urdf::{load_robot, parse_robot};
