//! orion-sim: a physics-backed, continuous-space 2D simulator for cooperative multi-robot
//! navigation in warehouses whose prior map is out of date, with the ORION pipeline.
//!
//! See ARCHITECTURE.md for the bird's-eye view and the codemap.

pub mod control;
pub mod episode;
pub mod error;
pub mod graph;
pub mod map;
pub mod mapf;
pub mod mapping;
pub mod metrics;
pub mod nn;
pub mod observe;
pub mod physics;
pub mod planner;
pub mod record;
pub mod robot;
pub mod scenario;
pub mod sensor;
pub mod world;
pub mod cli;
