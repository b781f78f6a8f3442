//! Occupancy grids with the reference cell codes, their loaders (ORION PNG pairs, ROS
//! map_server PGM+YAML) and the reference's 4-connected ray walk.

mod grid;

pub use grid::{codes, Grid, MapInfo};
