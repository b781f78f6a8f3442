//! Waypoint tracking (a unicycle controller turning the next waypoint into (v, ω) commands)
//! and the traffic and safety rules between robots (`traffic`).

mod tracker;
pub mod traffic;

pub use tracker::{TrackerCommand, TrackerParams, WaypointTracker};
