//! Occupancy grids with the reference cell codes, their loaders (ORION PNG pairs, ROS
//! map_server PGM+YAML) and the reference's 4-connected ray walk.

mod compare;
mod grid;
mod map_server;
mod orion;
mod pyfloat;
mod ray_fan;
mod raywalk;

pub use compare::{compare, compare_registered, Agreement};
pub use grid::{codes, Grid, MapInfo, MAX_GRID_CELLS};
pub use map_server::load_map_server;
pub use orion::{load_orion_pair, read_grey_png, write_grey_png, OrionPair};
pub use pyfloat::{py_divmod, py_floordiv, round1, round_half_even};
pub use ray_fan::{ray_fan, RayFan, MAX_FAN_RANGE};
pub use raywalk::{ExitWalk, GridWalk, RayWalk};
