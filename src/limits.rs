//! Every bound on input in one place: the values the loaders check against, the shared checks,
//! and the table that `orion-sim limits` prints (the README holds a copy, kept equal by a
//! test). A value past a bound is bad input: one line naming the file and field with the
//! limit in the message, exit code 2, before anything is allocated or run.
//!
//! The loaders keep their own field-by-field checks (they know the field names and units);
//! the bounds themselves, and the arithmetic that cannot wrap, live here.

use std::path::Path;

use crate::error::{num, InputError, InputResult};

// Scenarios.
/// Simulated seconds a run may last.
pub const MAX_TIME_LIMIT_S: f64 = 1e6;
/// Physics steps per simulated second.
pub const MAX_PHYSICS_HZ: f64 = 10_000.0;
/// Slowest LiDAR sweep rate.
pub const MIN_LIDAR_HZ: f64 = 0.1;
/// Beams per sweep.
pub const MAX_LIDAR_SAMPLES: usize = 100_000;
/// Belief-map cell size bounds (m).
pub const MIN_MAP_RESOLUTION: f64 = 0.02;
pub const MAX_MAP_RESOLUTION: f64 = 10.0;
/// Arrival tolerance at a waypoint or target (m).
pub const MAX_WAYPOINT_TOLERANCE: f64 = 5.0;
/// |yaw| of a start pose (rad).
pub const MAX_ABS_YAW: f64 = 100.0;
/// LiDAR Gaussian range noise σ (m).
pub const MAX_GAUSSIAN_SIGMA: f64 = 100.0;

/// Lane nodes × robots of a `flow` run: the distance fields of its PIBT steps (8 bytes each).
pub const MAX_FLOW_FIELD_ENTRIES: f64 = 2.5e8;

// Maps and worlds.
/// Cells of any grid: belief maps, map_server images, MovingAI maps, rasterised worlds.
pub const MAX_GRID_CELLS: usize = 100_000_000;
/// Shelves (boxes) in one world file.
pub const MAX_SHELVES: usize = 100_000;
/// Obstacles a derived prior adds.
pub const MAX_PRIOR_ADDED: usize = 1_000;
/// Nesting of SDF models and includes.
pub const MAX_SDF_NESTING: usize = 32;
/// Collision triangles of an SDF world's meshes.
pub const MAX_TRIANGLES: usize = 20_000_000;

// Robot descriptions.
/// XML element nesting of a URDF or SDF file.
pub const MAX_XML_DEPTH: usize = 256;
/// xacro include depth, macro/expression evaluation depth, expanded output and one value.
pub const MAX_XACRO_INCLUDE_DEPTH: usize = 32;
pub const MAX_XACRO_EVAL_DEPTH: usize = 100;
pub const MAX_XACRO_OUTPUT: usize = 64 << 20;
pub const MAX_XACRO_VALUE: usize = 1 << 20;
/// SDF frame chains (`relative_to`).
pub const MAX_SDF_FRAME_DEPTH: usize = 64;
/// Tilt of a LiDAR out of the plane (degrees).
pub const MAX_LIDAR_TILT_DEG: f64 = 10.0;

// Graph mode, training, validation.
/// Agents of a graph-mode episode.
pub const MAX_GRAPH_AGENTS: usize = 64;
/// Team sizes a training config may draw.
pub const MAX_TRAIN_AGENTS: usize = 10;
/// Transitions an option-critic replay may hold (about 0.1 MB each).
pub const MAX_REPLAY: usize = 100_000;
/// Runs of one validation suite.
pub const MAX_SUITE_RUNS: usize = 100_000;
/// Cells of a belief-grid approach path search.
pub const MAX_APPROACH_CELLS: usize = 2_000_000;
/// Uncompressed size a chunk of a recording to recover may claim.
pub const MAX_MCAP_CHUNK_BYTES: u64 = 1 << 30;

/// One row of the limits table.
pub struct Limit {
    pub what: &'static str,
    pub bound: String,
    pub applies_to: &'static str,
}

/// The limits table, in the order `orion-sim limits` prints it.
pub fn table() -> Vec<Limit> {
    let l = |what, bound: String, applies_to| Limit { what, bound, applies_to };
    vec![
        l("time_limit", format!("0 < t ≤ {} s", num(MAX_TIME_LIMIT_S)), "scenario, run --time-limit"),
        l("rates.physics_hz", format!("50 ≤ hz ≤ {}", num(MAX_PHYSICS_HZ)), "scenario"),
        l("rates.lidar_hz", format!("{} ≤ hz ≤ physics_hz", num(MIN_LIDAR_HZ)), "scenario"),
        l("lidar.samples", format!("1 ≤ n ≤ {MAX_LIDAR_SAMPLES}"), "scenario, URDF/SDF sensor"),
        l("lidar.noise.gaussian_sigma", format!("0 ≤ σ ≤ {} m", num(MAX_GAUSSIAN_SIGMA)), "scenario, URDF/SDF noise"),
        l(
            "map_resolution",
            format!("{} ≤ r ≤ {} m", num(MIN_MAP_RESOLUTION), num(MAX_MAP_RESOLUTION)),
            "scenario",
        ),
        l("waypoint_tolerance", format!("0 < d ≤ {} m", num(MAX_WAYPOINT_TOLERANCE)), "scenario"),
        l(
            "flow",
            format!("lane nodes (one per 4 m² of the world) × robots ≤ {}", num(MAX_FLOW_FIELD_ENTRIES)),
            "scenario with flow = true, bench loop --flow",
        ),
        l("robots[i].start yaw", format!("|yaw| ≤ {} rad", num(MAX_ABS_YAW)), "scenario"),
        l(
            "grid cells",
            format!("≤ {} (width × height, checked without wrapping)", num(MAX_GRID_CELLS as f64)),
            "belief maps, map_server PGM/PNG, MovingAI .map, world rasters",
        ),
        l("shelves", format!("≤ {MAX_SHELVES} per world"), "world TOML (shelf_rows counts included)"),
        l("prior.added", format!("≤ {MAX_PRIOR_ADDED}"), "world TOML"),
        l("SDF model/include nesting", format!("≤ {MAX_SDF_NESTING} levels"), "[gazebo] worlds"),
        l("mesh triangles", format!("≤ {}", num(MAX_TRIANGLES as f64)), "[gazebo] worlds"),
        l("XML nesting", format!("≤ {MAX_XML_DEPTH} levels"), "URDF, SDF"),
        l(
            "xacro",
            format!(
                "includes ≤ {MAX_XACRO_INCLUDE_DEPTH} deep, evaluation ≤ {MAX_XACRO_EVAL_DEPTH} deep, output ≤ {} MiB, one value ≤ {} MiB",
                MAX_XACRO_OUTPUT >> 20,
                MAX_XACRO_VALUE >> 20
            ),
            "URDF (xacro subset)",
        ),
        l("SDF frame chain", format!("≤ {MAX_SDF_FRAME_DEPTH} frames"), "SDF robots"),
        l("LiDAR tilt", format!("≤ {} °", num(MAX_LIDAR_TILT_DEG)), "URDF/SDF sensor pose"),
        l("agents", format!("1 ≤ n ≤ {MAX_GRAPH_AGENTS}"), "eval, observe (graph mode)"),
        l("agents", format!("1 ≤ n ≤ {MAX_TRAIN_AGENTS}"), "training config"),
        l("sac.replay_size", format!("batch ≤ n ≤ {} (≈ 0.1 MB per transition)", num(MAX_REPLAY as f64)), "training config"),
        l("suite runs", format!("≤ {MAX_SUITE_RUNS}"), "validate suites (cases × seeds × variations)"),
        l("MCAP chunk", format!("≤ {} MiB uncompressed", MAX_MCAP_CHUNK_BYTES >> 20), "recover (a larger chunk counts as damaged)"),
        l(
            "numbers",
            "finite (NaN and ±inf refused) wherever a number is read".to_string(),
            "every file and flag",
        ),
    ]
}

/// The table as markdown (what `orion-sim limits` prints and the README holds).
pub fn markdown() -> String {
    let mut s = String::from("| bound | limit | where |\n|---|---|---|\n");
    for r in table() {
        s.push_str(&format!("| `{}` | {} | {} |\n", r.what, r.bound, r.applies_to));
    }
    s
}

/// `width × height` cells, refused (naming `path` and `field`) when it wraps or exceeds
/// [`MAX_GRID_CELLS`].
pub fn grid_cells(path: &Path, field: &str, width: usize, height: usize) -> InputResult<usize> {
    match width.checked_mul(height) {
        Some(c) if c <= MAX_GRID_CELLS => Ok(c),
        _ => Err(InputError::new(
            path,
            format!("{field}: {width} × {height} cells is above the limit of {MAX_GRID_CELLS} cells"),
        )),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn grid_cells_do_not_wrap() {
        let p = std::path::Path::new("m.pgm");
        assert_eq!(super::grid_cells(p, "size", 100, 100).unwrap(), 10_000);
        let e = super::grid_cells(p, "size", 1 << 32, 1 << 32).unwrap_err().to_string();
        assert!(e.contains("m.pgm") && e.contains("size") && e.contains("100000000"), "{e}");
    }
}
