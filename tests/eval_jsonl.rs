//! `orion-sim eval`'s episodes log: every finished episode is one JSON line, flushed as it ends;
//! `--resume` after a cut (the log truncated inside a line, as a kill leaves it) runs only the
//! missing episodes and reports exactly what an uninterrupted run reports; a damaged log is
//! bad input (exit 2, one line naming the file and the line).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("orion_eval_jsonl_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `eval` on the three small map pairs, 3 agents, 12 steps, plus `extra`.
fn eval(threads: &str, extra: &[&std::ffi::OsStr]) -> Output {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("worlds/orion");
    Command::new(env!("CARGO_BIN_EXE_orion-sim"))
        .args(["eval", "--agents", "3", "--max-steps", "12", "--threads", threads, "--prior-dir"])
        .arg(root.join("maps_priori_test_new_3"))
        .arg("--truth-dir")
        .arg(root.join("maps_GT_test_new_3"))
        .args(extra)
        .output()
        .unwrap()
}

fn ok(out: Output) -> Output {
    assert!(out.status.success(), "eval failed: {}", String::from_utf8_lossy(&out.stderr));
    out
}

fn read_json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// The map indices of the log's episode lines (after the header), checking each line parses.
fn logged_indices(log: &Path) -> Vec<u64> {
    let text = std::fs::read_to_string(log).unwrap();
    assert!(text.ends_with('\n'), "the log ends with a whole line");
    let mut lines = text.lines();
    let header: serde_json::Value = serde_json::from_str(lines.next().unwrap()).unwrap();
    assert_eq!(header["kind"], "eval-episodes");
    lines
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            assert!(v["episode"]["map"].is_string(), "an episode record: {l}");
            v["index"].as_u64().unwrap()
        })
        .collect()
}

#[test]
fn resume_after_a_torn_log_gives_the_uninterrupted_report() {
    let d = tmp("resume");
    let full = d.join("full.json");
    ok(eval("2", &["--json".as_ref(), full.as_os_str()]));
    let full_log = d.join("full.episodes.jsonl");
    assert!(full_log.is_file(), "default log F.episodes.jsonl next to --json F");
    let mut idx = logged_indices(&full_log);
    idx.sort();
    assert_eq!(idx, [0, 1, 2], "every episode logged once");
    let want = read_json(&full);
    assert_eq!(want["episodes"].as_array().unwrap().len(), 3);
    let text = std::fs::read_to_string(&full_log).unwrap();
    let lines: Vec<&str> = text.split_inclusive('\n').collect();
    assert_eq!(lines.len(), 4, "header + 3 episodes");

    // Cut after the first K lines (K = 1: the header only) plus half of the next line.
    for k in 1..lines.len() {
        let log = d.join(format!("cut{k}.jsonl"));
        let next = lines[k];
        let cut = format!("{}{}", lines[..k].concat(), &next[..next.len() / 2]);
        std::fs::write(&log, &cut).unwrap();
        let json = d.join(format!("resumed{k}.json"));
        let out = ok(eval(
            "1",
            &["--json".as_ref(), json.as_os_str(), "--log".as_ref(), log.as_os_str(), "--resume".as_ref()],
        ));
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(&format!("{} of 3 episodes already done", k - 1)), "{stderr}");
        let got = read_json(&json);
        assert_eq!(got["episodes"], want["episodes"], "K = {k}: episode records, in map order");
        assert_eq!(got["summary"], want["summary"], "K = {k}: summary");
        assert_eq!(got, want, "K = {k}: the whole report");
        let mut idx = logged_indices(&log);
        assert_eq!(idx.len(), 3, "K = {k}: every episode once: {idx:?}");
        idx.sort();
        assert_eq!(idx, [0, 1, 2], "K = {k}");
        // Nothing left to run: resuming a complete log gives the same report again.
        let again = d.join(format!("again{k}.json"));
        let out = ok(eval(
            "2",
            &["--json".as_ref(), again.as_os_str(), "--log".as_ref(), log.as_os_str(), "--resume".as_ref()],
        ));
        assert!(String::from_utf8_lossy(&out.stderr).contains("3 of 3 episodes already done"));
        assert_eq!(read_json(&again), want);
        assert_eq!(logged_indices(&log).len(), 3);
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// Runs, expects exit 2 and one stderr line containing every needle.
fn expect_input_error(out: Output, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "one line expected: {stderr}");
    for n in needles {
        assert!(lines[0].contains(n), "`{n}` missing in: {}", lines[0]);
    }
}

#[test]
fn a_damaged_log_is_refused_naming_the_file_and_line() {
    let d = tmp("bad");
    let log = d.join("log.jsonl");
    ok(eval("2", &["--log".as_ref(), log.as_os_str()]));
    let text = std::fs::read_to_string(&log).unwrap();
    let lines: Vec<&str> = text.split_inclusive('\n').collect();
    let logs = log.display().to_string();

    // Garbage in the middle: line 3 of 4.
    let bad = format!("{}{}{{\"index\": 1, garbage\n{}", lines[0], lines[1], lines[3]);
    std::fs::write(&log, &bad).unwrap();
    expect_input_error(
        eval("1", &["--log".as_ref(), log.as_os_str(), "--resume".as_ref()]),
        &[&logs, "line 3", "not an episode record"],
    );
    assert_eq!(std::fs::read_to_string(&log).unwrap(), bad, "a refused log is left as it was");

    // An episode of another evaluation (an index past the maps).
    let other = lines[1].replacen("\"index\":", "\"index\":7", 1);
    std::fs::write(&log, format!("{}{other}", lines[0])).unwrap();
    expect_input_error(eval("1", &["--log".as_ref(), log.as_os_str(), "--resume".as_ref()]), &[&logs, "line 2"]);

    // Other settings: the header says --max-steps 12.
    std::fs::write(&log, &text).unwrap();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("worlds/orion");
    let out = Command::new(env!("CARGO_BIN_EXE_orion-sim"))
        .args(["eval", "--agents", "3", "--max-steps", "20", "--prior-dir"])
        .arg(root.join("maps_priori_test_new_3"))
        .arg("--truth-dir")
        .arg(root.join("maps_GT_test_new_3"))
        .arg("--log")
        .arg(&log)
        .arg("--resume")
        .output()
        .unwrap();
    expect_input_error(out, &[&logs, "line 1", "max_steps 12 (this run: 20)"]);

    // Not JSON at all.
    std::fs::write(&log, "hello\nworld\n").unwrap();
    expect_input_error(eval("1", &["--log".as_ref(), log.as_os_str(), "--resume".as_ref()]), &[&logs, "line 1"]);

    // --resume with no log to resume from.
    expect_input_error(eval("1", &["--resume".as_ref()]), &["--resume", "--log"]);
    let _ = std::fs::remove_dir_all(&d);
}
