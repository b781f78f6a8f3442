//! Runs the Python reader tests (tests/python: the `mcap` reader with `mcap-ros2-support`, and
//! rosbags' AnyReader) on recordings written here: the demo set plus a recording whose
//! process (this binary, re-run as `python_crash_child`) was killed with SIGKILL.
//!
//! Needs `python3` with the packages of `.ci/requirements.txt`. Without them the test says so
//! and passes, except under `CI` (set by the CI runner), where it fails.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use orion_sim::record::synthetic::{write_demo_set, SyntheticLoad};
use orion_sim::record::{Recorder, RecorderOptions};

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
        let msg = format!("Python reader tests need `pip install -r .ci/requirements.txt` ({why})");
        assert!(std::env::var_os("CI").is_none(), "{msg}");
        eprintln!("SKIPPED: {msg}");
        return;
    }
    let dir = std::env::temp_dir().join(format!("orion_record_py_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    write_demo_set(&dir).unwrap();
    write_killed(&dir.join("killed.mcap"));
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
