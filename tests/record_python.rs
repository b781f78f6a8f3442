//! Runs the Python reader tests (tests/python: the `mcap` reader with `mcap-ros2-support`, and
//! rosbags' AnyReader) on recordings written here: the demo set, a recording whose process
//! (`orion-sim testkit record-forever`) was killed with SIGKILL, and a recorded physics run
//! (`orion-sim testkit physics-run`: 20 s of scenarios/office_rehearsal.toml plus the
//! simulated values in physics.json).
//!
//! Needs `python3` with the packages of `.ci/requirements.txt`; without them the test fails
//! and says what to install.

mod nn_common;

use std::path::Path;
use std::process::Command;

use orion_sim::record::synthetic::write_demo_set;

#[test]
fn python_readers_open_the_recordings() {
    if let Err(why) = nn_common::python_ready("pytest, numpy, mcap, mcap_ros2, rosbags") {
        panic!("Python reader tests need `pip install -r .ci/requirements.txt` ({why})");
    }
    let dir = std::env::temp_dir().join(format!("orion_record_py_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    write_demo_set(&dir).unwrap();
    nn_common::record_and_kill(&dir.join("killed.mcap"), 80_000);
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let run = Command::new(env!("CARGO_BIN_EXE_orion-sim"))
        .args(["testkit", "physics-run"])
        .arg(&dir)
        .arg("--scenario")
        .arg(root.join("scenarios/office_rehearsal.toml"))
        .args(["--seconds", "20"])
        .output()
        .unwrap();
    assert!(run.status.success(), "testkit physics-run failed: {}", String::from_utf8_lossy(&run.stderr));
    let out = Command::new("python3")
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider", "tests/python"])
        .current_dir(root)
        .env("ORION_RECORD_DEMO_DIR", &dir)
        .output()
        .unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    eprintln!("{text}");
    assert!(out.status.success(), "Python reader tests failed:\n{text}");
    // Every test ran: none was skipped or deselected.
    assert!(!text.contains("skipped") && !text.contains("deselected"), "Python reader tests skipped some:\n{text}");
    let _ = std::fs::remove_dir_all(&dir);
}
