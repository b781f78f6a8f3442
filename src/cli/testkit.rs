//! `orion-sim testkit …` (hidden): helper processes for the integration tests and the Python
//! reader tests, so that a test that needs a second process runs the real binary instead of
//! re-running its own test binary behind an environment variable.
//!
//! - `testkit record-forever PATH`: records the small synthetic load (src/record/synthetic.rs)
//!   into PATH (`.mcap` file or bag folder) without end; the caller kills it (SIGKILL) once the
//!   file is long enough and checks what a killed recording leaves behind.
//! - `testkit demo-set DIR`: writes the reader-test recordings (`demo.mcap`, `demo_bag/`,
//!   `demo.json`) into DIR (created).
//! - `testkit physics-run DIR --scenario S [--seconds T]`: runs the scenario (greedy planner,
//!   T s) recording `DIR/physics.mcap`, and writes what the simulation produced (robot 0's
//!   first scans, robot 1's pose every second, the map geometry) into `DIR/physics.json` for
//!   the readers to compare against (tests/python/test_physics_run.py).

use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::episode::PhysicsEpisode;
use crate::planner::GreedyPlanner;
use crate::record::synthetic::{write_demo_set, SyntheticLoad};
use crate::record::{secs_to_ns, PhysicsRecorder, Recorder, RecorderOptions};
use crate::scenario::Scenario;

#[derive(clap::Subcommand, Debug)]
pub enum What {
    /// Record the small synthetic load into PATH until the process is killed.
    RecordForever {
        /// The recording: a `.mcap` file or a bag folder.
        path: PathBuf,
        /// Uncompressed bytes per chunk (small chunks: the file grows chunk by chunk).
        #[arg(long, default_value_t = 16 * 1024)]
        chunk_size: u64,
    },
    /// Write the demo recordings the Python reader tests read (demo.mcap, demo_bag/, demo.json).
    DemoSet {
        /// The folder to write into (created).
        dir: PathBuf,
    },
    /// Record a physics run into DIR/physics.mcap and the simulated values into DIR/physics.json.
    PhysicsRun {
        /// The folder to write into (created).
        dir: PathBuf,
        /// The scenario to run (greedy planner).
        #[arg(long)]
        scenario: PathBuf,
        /// Simulated seconds (the scenario's time limit is replaced).
        #[arg(long, default_value_t = 20.0)]
        seconds: f64,
    },
}

pub fn run(what: What) -> anyhow::Result<()> {
    match what {
        What::RecordForever { path, chunk_size } => {
            let mut load = SyntheticLoad::small();
            load.ticks = u64::MAX;
            let opts = RecorderOptions { chunk_size, ..Default::default() };
            let mut rec = Recorder::create(&path, &load.robot_streams(), &load.info(), &opts)?;
            // Throttle a little so that a watching process sees the file grow chunk by chunk.
            load.drive(&mut rec, |k| {
                if k % 5 == 0 {
                    std::thread::sleep(Duration::from_millis(1));
                }
            })?;
            anyhow::bail!("record-forever: the synthetic load ended; it should run until killed")
        }
        What::DemoSet { dir } => {
            std::fs::create_dir_all(&dir)?;
            write_demo_set(&dir)?;
            Ok(())
        }
        What::PhysicsRun { dir, scenario, seconds } => {
            std::fs::create_dir_all(&dir)?;
            physics_run(&dir, &scenario, seconds)
        }
    }
}

/// Records `seconds` of `scenario` into `dir/physics.mcap` and writes what the simulation
/// produced (scans, poses, map geometry) into `dir/physics.json`.
fn physics_run(dir: &Path, scenario: &Path, seconds: f64) -> anyhow::Result<()> {
    let mut loaded = Scenario::load_all(scenario)?;
    loaded.scenario.time_limit = seconds;
    let mut ep = PhysicsEpisode::new(loaded)?;
    let mut rec = PhysicsRecorder::create(&dir.join("physics.mcap"), &ep, std::fs::read_to_string(scenario)?)?;
    let mut scans = Vec::new();
    let mut poses = Vec::new();
    let mut planner = GreedyPlanner;
    ep.run(&mut planner, |v| {
        rec.record(v)?;
        for (i, s) in v.scans {
            if *i == 0 && scans.len() < 3 {
                let ranges: Vec<Option<f32>> = s.ranges.iter().map(|r| r.is_finite().then_some(*r)).collect();
                scans.push(serde_json::json!({"stamp_ns": secs_to_ns(s.stamp), "ranges": ranges,
                    "angle_min": s.angle_min, "angle_increment": s.angle_increment, "range_max": s.range_max}));
            }
        }
        let t = v.run.sim.time();
        if (t * 50.0).round() as u64 % 50 == 0 && v.run.n_robots() > 1 {
            let p = v.run.sim.pose(v.run.robots[1].handle);
            poses.push(serde_json::json!({"t_ns": secs_to_ns(t), "x": p.x, "y": p.y, "yaw": p.yaw}));
        }
        Ok(())
    })?;
    rec.finish()?;
    let m = &ep.belief.maps;
    let side = serde_json::json!({
        "robots": ep.n_robots(),
        "starts": ep.scenario.scenario.robots.iter().map(|r| [r.start.x, r.start.y, r.start.yaw]).collect::<Vec<_>>(),
        "scans_robot0": scans,
        "poses_robot1": poses,
        "map": {"width": m.width(), "height": m.height(), "resolution": m.cell_size,
                "origin_x": m.origin_x - m.cell_size / 2.0, "origin_y": m.origin_y - m.cell_size / 2.0},
        "shelves": ep.scenario.world.truth().count(),
        "seed": ep.scenario.scenario.seed,
    });
    std::fs::write(dir.join("physics.json"), serde_json::to_string(&side)?)?;
    Ok(())
}
