//! Helpers shared by the integration tests: the test data shipped in `tests/data` (see its
//! README), the seed-1155 checkpoint in both formats, and a recording process killed mid-run.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// `tests/data` of this repository: everything the tests read ships there.
pub fn data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data")
}

/// The reference fixtures (`tests/data/orion-reference`): observations, network outputs,
/// episodes, and the seed-1155 checkpoint as `.pth` (for the `.safetensors` form see
/// [`policy_safetensors`]).
pub fn fixtures() -> PathBuf {
    data().join("orion-reference")
}

/// The ORION map pairs the tests use (`tests/data/orion-maps`, same folder names as the full
/// set: `maps_priori`, `maps_GT`, `maps_{priori,GT}_test_new_{3,5}`).
pub fn orion_maps() -> PathBuf {
    data().join("orion-maps")
}

/// The seed-1155 checkpoint's `.pth` (the reference's `torch.save` dict).
pub fn policy_pth() -> PathBuf {
    fixtures().join("policy_random_seed1155.pth")
}

/// The seed-1155 policy as `.safetensors` (its `policy_model` state_dict alone, as the
/// reference's `policy_random_seed1155.safetensors`), made from the `.pth` once per test
/// process into cargo's test scratch folder. Only the `.pth` ships; `nn_weights` checks the
/// made file against a digest of the reference's `.safetensors`.
pub fn policy_safetensors() -> PathBuf {
    static P: OnceLock<PathBuf> = OnceLock::new();
    P.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("orion-reference");
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("policy_random_seed1155.safetensors");
        let sd = orion_sim::nn::read_state_dict(&policy_pth(), Some("policy_model")).unwrap();
        // Written beside and renamed: test binaries running at the same time never see half a file.
        let tmp = dir.join(format!("policy_random_seed1155.{}.tmp", std::process::id()));
        candle_core::safetensors::save(&sd.tensors, &tmp).unwrap();
        std::fs::rename(&tmp, &out).unwrap();
        out
    })
    .clone()
}

/// Starts `orion-sim testkit record-forever PATH` (the small synthetic load, 16 KiB chunks),
/// waits until the file holds `min_bytes`, and SIGKILLs it: no destructor, no summary, no footer.
pub fn record_and_kill(path: &Path, min_bytes: u64) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_orion-sim"))
        .args(["testkit", "record-forever"])
        .arg(path)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let len = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
        if len >= min_bytes {
            break;
        }
        if child.try_wait().unwrap().is_some() {
            let out = child.wait_with_output().unwrap();
            panic!("recording process exited early ({}): {}", out.status, String::from_utf8_lossy(&out.stderr));
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("the recording process wrote only {len} of {min_bytes} bytes in 60 s");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL on Unix
    child.wait().unwrap();
}

/// Whether `python3` runs and imports `modules` (comma separated); the error says what failed.
/// Tests that need the Python readers fail with it: they never skip.
pub fn python_ready(modules: &str) -> Result<(), String> {
    let probe = std::process::Command::new("python3")
        .args(["-c", &format!("import {modules}")])
        .output()
        .map_err(|e| format!("cannot run python3: {e}"))?;
    if probe.status.success() {
        Ok(())
    } else {
        Err(String::from_utf8_lossy(&probe.stderr).trim().to_string())
    }
}
