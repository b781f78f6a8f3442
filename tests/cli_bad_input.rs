//! Malformed inputs give a one-line error naming the file and the problem, exit code 2.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_orion-sim"))
}

mod nn_common;

/// The ORION map pairs of tests/data.
fn maps() -> PathBuf {
    nn_common::orion_maps()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("orion-sim-badinput-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs, expects exit 2 and a single stderr line containing every needle.
fn expect_input_error(cmd: &mut Command, needles: &[&str]) {
    let out = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    assert_eq!(err.trim().lines().count(), 1, "one line expected: {err}");
    for n in needles {
        assert!(err.contains(n), "`{n}` missing in: {err}");
    }
}

fn write_png(path: &Path, w: u32, h: u32, px: &[u8]) {
    let f = std::fs::File::create(path).unwrap();
    let mut e = png::Encoder::new(std::io::BufWriter::new(f), w, h);
    e.set_color(png::ColorType::Grayscale);
    e.set_depth(png::BitDepth::Eight);
    e.write_header().unwrap().write_image_data(px).unwrap();
}

#[test]
fn missing_map_file() {
    let d = tmp("missing");
    let p = d.join("nope.png");
    expect_input_error(
        bin().args(["observe", "--agents", "3", "--out"]).arg(&d).arg("--prior").arg(&p).arg("--truth").arg(&p),
        &["nope.png", "cannot open"],
    );
}

#[test]
fn non_png_file() {
    let d = tmp("nonpng");
    let p = d.join("text.png");
    std::fs::write(&p, "this is not an image").unwrap();
    expect_input_error(
        bin().args(["observe", "--agents", "1", "--out"]).arg(&d).arg("--prior").arg(&p).arg("--truth").arg(&p),
        &["text.png", "PNG"],
    );
}

#[test]
fn map_without_markers() {
    let d = tmp("nomarkers");
    let p = d.join("blank.png");
    write_png(&p, 50, 40, &vec![255u8; 2000]);
    expect_input_error(
        bin().args(["observe", "--agents", "1", "--out"]).arg(&d).arg("--prior").arg(&p).arg("--truth").arg(&p),
        &["blank.png", "markers"],
    );
}

#[test]
fn more_agents_than_markers() {
    let prior = maps().join("maps_priori_test_new_3/img_0.png");
    let truth = maps().join("maps_GT_test_new_3/img_0.png");
    let d = tmp("toomany");
    expect_input_error(
        bin().args(["observe", "--agents", "5", "--out"]).arg(&d).arg("--prior").arg(&prior).arg("--truth").arg(&truth),
        &["img_0.png", "markers for 3 agents", "5 requested"],
    );
}

#[test]
fn yaml_with_missing_field() {
    let d = tmp("yaml");
    std::fs::write(d.join("m.pgm"), b"P5\n2 2\n255\n\x00\xff\xff\x00").unwrap();
    let y = d.join("m.yaml");
    std::fs::write(&y, "image: m.pgm\nresolution: 0.05\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
        .unwrap();
    expect_input_error(bin().arg("map").arg(&y), &["m.yaml", "origin"]);
}

#[test]
fn absurd_map_files_are_refused_before_allocating() {
    let d = tmp("hugepgm");
    let y = d.join("m.yaml");
    std::fs::write(&y, "image: m.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
        .unwrap();
    // 2^32 × 2^32 (the product wraps in 64 bits to 0) and a 10^11-pixel ASCII PGM.
    for header in ["P5\n4294967296 4294967296\n255\n", "P2\n316228 316228\n255\n0 0 0\n"] {
        std::fs::write(d.join("m.pgm"), header).unwrap();
        expect_input_error(bin().arg("map").arg(&y), &["m.pgm", "above the limit of 100000000 cells"]);
    }
    std::fs::write(d.join("m.pgm"), b"P5\n2 2\n255\n\x00\xff\xff\x00").unwrap();
    std::fs::write(&y, "image: m.pgm\nresolution: 0.05\norigin: [nan, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
        .unwrap();
    expect_input_error(bin().arg("map").arg(&y), &["m.yaml", "origin", "finite"]);
}

#[test]
fn good_yaml_is_read() {
    let d = tmp("yamlok");
    // 2×2: top row (y = 1) black, white; bottom row white, black.
    std::fs::write(d.join("m.pgm"), b"P5\n2 2\n255\n\x00\xff\xff\x00").unwrap();
    let y = d.join("m.yaml");
    std::fs::write(&y, "image: m.pgm\nresolution: 0.05\norigin: [-1.0, 2.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n").unwrap();
    let m = orion_sim::map::load_map_server(&y).unwrap();
    assert_eq!((m.grid.width, m.grid.height, m.cell_size, m.origin_x, m.origin_y), (2, 2, 0.05, -1.0, 2.0));
    // Row index grows with y: the PGM's first row is row 1.
    assert_eq!(m.grid.get(0, 1), orion_sim::map::codes::OCCUPIED);
    assert_eq!(m.grid.get(1, 1), orion_sim::map::codes::FREE);
    assert_eq!(m.grid.get(0, 0), orion_sim::map::codes::FREE);
    assert_eq!(m.grid.get(1, 0), orion_sim::map::codes::OCCUPIED);
}

#[test]
fn unknown_planner() {
    let prior = maps().join("maps_priori_test_new_3");
    let truth = maps().join("maps_GT_test_new_3");
    expect_input_error(
        bin()
            .args(["eval", "--agents", "3", "--maps", "img_0", "--planner", "teleport", "--prior-dir"])
            .arg(&prior)
            .arg("--truth-dir")
            .arg(&truth),
        &["--planner", "teleport"],
    );
}

#[test]
fn eval_results_do_not_depend_on_the_thread_count() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("worlds/orion");
    let d = tmp("threads");
    let mut outs = Vec::new();
    for t in ["1", "2"] {
        let json = d.join(format!("t{t}.json"));
        let st = bin()
            .args(["eval", "--agents", "3", "--max-steps", "12", "--threads", t, "--prior-dir"])
            .arg(root.join("maps_priori_test_new_3"))
            .arg("--truth-dir")
            .arg(root.join("maps_GT_test_new_3"))
            .arg("--json")
            .arg(&json)
            .status()
            .unwrap();
        assert!(st.success());
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        let eps = v["episodes"].as_array().unwrap();
        assert_eq!(eps.len(), 3);
        for e in eps {
            for field in [
                "map",
                "agents",
                "planner",
                "max_dist",
                "mean_dist",
                "min_dist",
                "steps",
                "success",
                "explored_rate",
                "dist",
                "trajectory",
            ] {
                assert!(e.get(field).is_some(), "episode record lacks `{field}`");
            }
        }
        outs.push(v);
    }
    assert_eq!(outs[0], outs[1]);
}

#[test]
fn observe_writes_the_fixture_format() {
    let prior = maps().join("maps_priori_test_new_3/img_0.png");
    let truth = maps().join("maps_GT_test_new_3/img_0.png");
    let d = tmp("observe");
    let st = bin()
        .args(["observe", "--agents", "3", "--step", "0", "--out"])
        .arg(&d)
        .arg("--prior")
        .arg(&prior)
        .arg("--truth")
        .arg(&truth)
        .status()
        .unwrap();
    assert!(st.success());
    let fixtures = nn_common::fixtures();
    for a in 0..3 {
        let name = format!("img_0_3agents_step0_agent{a}.json");
        let ours: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join(&name)).unwrap()).unwrap();
        let theirs: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(fixtures.join(&name)).unwrap()).unwrap();
        let mut k1: Vec<&String> = ours.as_object().unwrap().keys().collect();
        let mut k2: Vec<&String> = theirs.as_object().unwrap().keys().filter(|k| *k != "output").collect();
        k1.sort();
        k2.sort();
        assert_eq!(k1, k2, "field names");
        for f in [
            "case",
            "n_nodes",
            "current_index",
            "targets",
            "target_cells",
            "collaboration_list",
            "origin",
            "map_shape_rows_cols",
        ] {
            assert_eq!(ours[f], theirs[f], "{name}: {f}");
        }
    }
    for png in ["img_0_3agents_step0_current.png", "img_0_3agents_step0_combined.png"] {
        let a = orion_sim::map::read_grey_png(&d.join(png)).unwrap();
        let b = orion_sim::map::read_grey_png(&fixtures.join(png)).unwrap();
        assert!(a == b, "{png} differs");
    }
}

#[test]
fn bench_loop_runs_a_scenario_and_reports_the_split() {
    let out = bin()
        .args(["bench", "loop", "--robots", "3,4", "--seconds", "3", "--threads", "1,2", "--scenario"])
        .arg(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/warehouse_3robots.toml"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}{}", String::from_utf8_lossy(&out.stderr));
    // One row for the scenario as written, one for 4 generated robots, each on 1 and 2
    // threads; all ran 3 s, and the thread count changes nothing but the times.
    let rows: Vec<Vec<&str>> = text
        .lines()
        .filter(|l| l.trim_start().starts_with('3') || l.trim_start().starts_with('4'))
        .map(|r| r.split_whitespace().collect())
        .collect();
    assert_eq!(rows.len(), 4, "{text}");
    for (r, threads) in rows.iter().zip(["1", "2", "1", "2"]) {
        assert_eq!(r[1], threads, "{r:?}");
        assert_eq!(r[2], "binned", "{r:?}");
        assert_eq!(r[3], "3.0", "{r:?}");
    }
    // rounds, arrived, contacts and give-ways (columns 15..19) agree across thread counts.
    for pair in rows.chunks(2) {
        assert_eq!(pair[0][15..19], pair[1][15..19], "{text}");
    }
    for bad in [["bench", "loop", "--scenario", "nope.toml"], ["bench", "loop", "--threads", "0"]] {
        let e = bin().args(bad).output().unwrap();
        assert_eq!(e.status.code(), Some(2), "{bad:?}");
    }
}

#[test]
fn bench_loop_refuses_more_robots_than_the_world_has_free_start_points() {
    // The 30 m × 10 m office holds a few dozen free 4 m lattice points: 5000 robots are
    // refused with the world named, before any row is measured (never a run with fewer).
    let scenario = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/office_rehearsal.toml");
    let mut cmd = bin();
    cmd.args(["bench", "loop", "--robots", "3,5000", "--seconds", "1", "--scenario"]).arg(&scenario);
    expect_input_error(&mut cmd, &["office_30x10.toml", "--robots 5000", "free start points"]);
    let out = cmd.output().unwrap();
    assert!(out.stdout.is_empty(), "nothing measured: {}", String::from_utf8_lossy(&out.stdout));
}

#[test]
fn unwritable_outputs_are_refused_before_the_work() {
    let maps = maps();
    // The shipped training config names the full map set beside the checkout; this one names
    // the pairs in tests/data, so that only the output folder is wrong.
    let tiny = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/training/tiny.toml"))
        .unwrap()
        .replace("../../../shared/data/orion-maps/maps_priori", &maps.join("maps_priori").display().to_string())
        .replace("../../../shared/data/orion-maps/maps_GT", &maps.join("maps_GT").display().to_string());
    assert!(!tiny.contains("shared/"), "{tiny}");
    let tiny_path = tmp("unwritable").join("tiny.toml");
    std::fs::write(&tiny_path, tiny).unwrap();
    let t0 = std::time::Instant::now();
    expect_input_error(
        bin()
            .args(["eval", "--agents", "3", "--planner", "greedy", "--maps", "img_0", "--json", "/proc/none/e.json"])
            .arg("--prior-dir")
            .arg(maps.join("maps_priori_test_new_3"))
            .arg("--truth-dir")
            .arg(maps.join("maps_GT_test_new_3")),
        &["/proc/none/e.json", "cannot write"],
    );
    expect_input_error(
        bin().args(["run", "scenarios/office_rehearsal.toml", "--json", "/proc/none/r.json"]),
        &["/proc/none/r.json"],
    );
    expect_input_error(
        bin().arg("train").arg(&tiny_path).args(["--out", "/proc/none/run"]),
        &["/proc/none/run", "cannot create the run folder"],
    );
    assert!(t0.elapsed().as_secs() < 30, "refused before any episode ran");
}

fn office_scenario() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/office_rehearsal.toml")
}

#[test]
fn record_into_a_folder_of_other_files_is_refused_before_the_run() {
    // A folder like `scenarios/`: files that are not a recording.
    let d = tmp("record-foreign");
    std::fs::write(d.join("warehouse.toml"), "name = \"w\"\n").unwrap();
    std::fs::create_dir_all(d.join("suites")).unwrap();
    let before: Vec<_> = std::fs::read_dir(&d).unwrap().map(|e| e.unwrap().file_name()).collect();
    expect_input_error(
        bin().arg("run").arg(office_scenario()).args(["--time-limit", "0.5", "--record"]).arg(&d),
        &["record-foreign", "not part of a recording"],
    );
    let after: Vec<_> = std::fs::read_dir(&d).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(before.len(), after.len(), "nothing is written into the folder");
    // A plain file without .mcap is not a bag folder either.
    let f = d.join("warehouse.toml");
    expect_input_error(
        bin().arg("run").arg(office_scenario()).args(["--time-limit", "0.5", "--record"]).arg(&f),
        &["warehouse.toml", "not a bag folder"],
    );
}

#[test]
fn record_into_an_empty_folder_a_new_path_or_an_earlier_recording_works() {
    let d = tmp("record-ok");
    let empty = d.join("empty");
    let _ = std::fs::remove_dir_all(&empty);
    std::fs::create_dir_all(&empty).unwrap();
    let new = d.join("new_bag");
    let _ = std::fs::remove_dir_all(&new);
    // The empty folder twice: the second time it holds the first recording.
    for target in [&empty, &new, &empty] {
        let out = bin()
            .arg("run")
            .arg(office_scenario())
            .args(["--time-limit", "0.5", "--record"])
            .arg(target)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        assert!(target.join("metadata.yaml").is_file());
        let name = target.file_name().unwrap().to_string_lossy().into_owned();
        assert!(target.join(format!("{name}_0.mcap")).is_file());
    }
}

/// Team-level traffic on a world whose lane lattice and distance fields would not fit is
/// refused before anything runs: exit 2, naming the scenario and `flow`.
#[test]
fn flow_on_a_huge_world_is_refused() {
    let d = tmp("huge-flow");
    std::fs::write(
        d.join("world.toml"),
        "name = \"huge\"\nwalls = true\n[bounds]\nmin = [0.0, 0.0]\nmax = [20000.0, 20000.0]\n",
    )
    .unwrap();
    let urdf = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/amr.urdf");
    let mut sc = String::from(
        "name = \"huge_flow\"\nworld = \"world.toml\"\nseed = 1\ntime_limit = 10.0\nmap_resolution = 10.0\nwaypoint_tolerance = 5.0\nflow = true\n[planner]\nname = \"greedy\"\n",
    );
    for y in [100.0, 300.0, 500.0] {
        sc += &format!("[[robots]]\nurdf = \"{}\"\nstart = [100.0, {y}, 0.0]\ntarget = [200.0, {y}]\n", urdf.display());
    }
    let path = d.join("s.toml");
    std::fs::write(&path, sc).unwrap();
    let out = bin().arg("run").arg(&path).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    let last = err.trim().lines().last().unwrap();
    assert!(last.contains("s.toml") && last.contains("flow:") && last.contains("lane nodes"), "{err}");
}
