//! LiDAR: rays cast against the physics scene (shelves and other robots), noise models, LaserScan output.

mod laser_scan;
mod lidar;
mod noise;
mod rng;
mod scene;
mod unit;

pub use laser_scan::{BeamOrigins, BeamReturn, LaserScan};
pub use lidar::{scan, LidarConfig, Sweep};
pub use noise::{LidarNoise, NoHit};
pub use rng::stream_rng;
pub use scene::{BinnedScene, RayScene, StaticView, SweepRays, VIEW_SLACK};
pub use unit::{cast_sweep, LidarUnit};
