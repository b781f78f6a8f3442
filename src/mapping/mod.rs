//! The team's shared maps: the current map (observed cells only), the belief mask and the
//! combined map (prior overwritten by observations, occluded cells marked 90/210). Graph mode
//! feeds it with the reference ray walk on the ground truth; physics mode with LiDAR beams
//! through `ScanMapper`.

mod beams;
mod scan_mapper;
mod team_maps;

pub use beams::{clear_from, scan_evidence};
pub use scan_mapper::{Beam, EvidenceParams, ScanMapper};
pub use team_maps::{BeliefMaps, TeamMaps, SENSOR_RANGE_M};
