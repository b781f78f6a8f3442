//! Waypoint tracking: a unicycle controller turning the next waypoint into (v, ω) commands.

mod tracker;

pub use tracker::{TrackerCommand, TrackerParams, WaypointTracker};
