//! Warehouse worlds: shelves as rectangles, ground truth vs prior, perturbation, grid import,
//! rasterisation and generated pallet-rack warehouses.

mod file;
pub mod generate;
mod merge;
mod perturb;
mod point_grid;
mod pose;
mod raster;
mod rect;
pub mod sdf;
#[allow(clippy::module_inception)]
mod world;

pub(crate) use file::toml_error;
pub use file::{gazebo_import, load_world, GazeboImport};
pub use generate::{aisle_centres, cross_aisle_centres, warehouse_layout, warehouse_toml, Layout, WarehouseParams};
pub use merge::merge_occupied;
pub use perturb::{perturb, Perturbation, PerturbationReport};
pub use point_grid::PointGrid;
pub use pose::{asin_upper, bearing_bin, fast_atan2, wrap_angle, Pose2, PoseSpan, ATAN2_ERR};
pub use raster::{rasterize, DEFAULT_RESOLUTION};
pub use rect::Rect;
pub use world::{Bounds, StartArea, World};
