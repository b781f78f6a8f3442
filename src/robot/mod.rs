//! Robot descriptions: a planar `RobotModel` read from a URDF (plain or xacro) with its
//! `<gazebo>` plugin and sensor tags (gazebo_ros or gz-sim), from a URDF paired with its gz-sim
//! SDF model, or from an SDF model alone.

mod gazebo;
mod model;
mod sdf;
mod urdf;
pub mod xacro;

pub use gazebo::{DEFAULT_LIDAR_HZ, LIDAR_TYPES};
pub use model::{
    DriveSpec, Footprint, LidarSpec, ModelOverrides, RobotDescription, RobotModel, DEFAULT_MAX_SPEED,
    DEFAULT_MAX_WHEEL_ACCEL,
};
pub use sdf::{load_sdf_robot, load_urdf_with_model, parse_sdf_robot, parse_urdf_with_model, MAX_LIDAR_TILT_DEG};
pub use urdf::{load_robot, parse_robot, MAX_XML_DEPTH};
