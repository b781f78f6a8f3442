//! Runs the Python reader tests (tests/python: the `mcap` reader with `mcap-ros2-support`, and
//! rosbags' AnyReader) on recordings written here: the demo set plus a recording whose
//! process (this binary, re-run as `python_crash_child`) was killed with SIGKILL.
//!
//! Needs `python3` with the packages of `.ci/requirements.txt`. Without them the test says so
//! and passes, except under `CI` (set by the CI runner), where it fails.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use orion_sim::episode::PhysicsEpisode;
use orion_sim::planner::GreedyPlanner;
use orion_sim::record::synthetic::{write_demo_set, SyntheticLoad};
use orion_sim::record::{PhysicsRecorder, Recorder, RecorderOptions};
use orion_sim::scenario::Scenario;

/// Records 20 s of the office rehearsal scenario into `dir/physics.mcap`, and writes what the
/// simulation produced (scans, poses, map geometry) into `dir/physics.json` for the readers
/// to compare against.
fn write_physics_run(dir: &Path) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/office_rehearsal.toml");
    let mut loaded = Scenario::load_all(&path).unwrap();
    loaded.scenario.time_limit = 20.0;
    let mut ep = PhysicsEpisode::new(loaded).unwrap();
    let mut rec =
        PhysicsRecorder::create(&dir.join("physics.mcap"), &ep, std::fs::read_to_string(&path).unwrap()).unwrap();
    let mut scans = Vec::new();
    let mut poses = Vec::new();
    let mut planner = GreedyPlanner;
    ep.run(&mut planner, |v| {
        rec.record(v)?;
        for (i, s) in v.scans {
            if *i == 0 && scans.len() < 3 {
                let ranges: Vec<Option<f32>> = s.ranges.iter().map(|r| r.is_finite().then_some(*r)).collect();
                scans.push(serde_json::json!({"stamp_ns": orion_sim::record::secs_to_ns(s.stamp), "ranges": ranges,
                    "angle_min": s.angle_min, "angle_increment": s.angle_increment, "range_max": s.range_max}));
            }
        }
        let t = v.run.sim.time();
        if (t * 50.0).round() as u64 % 50 == 0 {
            let p = v.run.sim.pose(v.run.handles[1]);
            poses.push(serde_json::json!({"t_ns": orion_sim::record::secs_to_ns(t), "x": p.x, "y": p.y, "yaw": p.yaw}));
        }
        Ok(())
    })
    .unwrap();
    rec.finish().unwrap();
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
    std::fs::write(dir.join("physics.json"), serde_json::to_string(&side).unwrap()).unwrap();
}

const CHILD_ENV: &str = "ORION_RECORD_PY_CRASH_CHILD";

/// The child: records the small synthetic load until it is killed.
#[test]
fn python_crash_child() {
    let Some(path) = std::env::var_os(CHILD_ENV) else { return };
    let mut load = SyntheticLoad::small();
    load.ticks = u64::MAX;
    let opts = RecorderOptions { chunk_size: 16 * 1024, ..Default::default() };
    let mut rec = Recorder::create(&PathBuf::from(path), &load.robot_streams(), &load.info(), &opts).unwrap();
    load.drive(&mut rec, |k| {
        if k % 5 == 0 {
            std::thread::sleep(Duration::from_millis(1));
        }
    })
    .unwrap();
}

fn write_killed(path: &Path) {
    let mut child = Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "python_crash_child", "--nocapture", "--test-threads=1"])
        .env(CHILD_ENV, path)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(60);
    while std::fs::metadata(path).map(|m| m.len()).unwrap_or(0) < 80_000 {
        assert!(child.try_wait().unwrap().is_none(), "recording child exited early");
        assert!(Instant::now() < deadline, "recording child too slow");
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
}

fn python_ready() -> Result<(), String> {
    let probe = Command::new("python3")
        .args(["-c", "import pytest, numpy, mcap, mcap_ros2, rosbags"])
        .output()
        .map_err(|e| format!("cannot run python3: {e}"))?;
    if probe.status.success() {
        Ok(())
    } else {
        Err(String::from_utf8_lossy(&probe.stderr).trim().to_string())
    }
}

#[test]
fn python_readers_open_the_recordings() {
    if let Err(why) = python_ready() {
        panic!("Python reader tests need `pip install -r .ci/requirements.txt` ({why})");
    }
    let dir = std::env::temp_dir().join(format!("orion_record_py_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    write_demo_set(&dir).unwrap();
    write_killed(&dir.join("killed.mcap"));
    write_physics_run(&dir);
    let root = env!("CARGO_MANIFEST_DIR");
    let out = Command::new("python3")
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider", "tests/python"])
        .current_dir(root)
        .env("ORION_RECORD_DEMO_DIR", &dir)
        .output()
        .unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    eprintln!("{text}");
    assert!(out.status.success(), "Python reader tests failed:\n{text}");
    let _ = std::fs::remove_dir_all(&dir);
}
