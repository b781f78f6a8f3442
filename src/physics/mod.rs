//! Rigid-body physics on rapier2d: shelves as fixed colliders, robots as diff-drive bodies, contacts and clearance.

mod contacts;
mod diff_drive;
mod sim;
mod static_index;

pub use contacts::{ContactEvent, ContactOther, ContactStats};
pub use diff_drive::{actuate, wheel_targets, WheelState};
pub use sim::{PhysicsConfig, PhysicsSim, RobotHandle};
pub use static_index::{box_of, Fixed, Prim, StaticIndex};
