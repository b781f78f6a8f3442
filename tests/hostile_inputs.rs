//! Hostile input through the real CLI: absurd sizes, rates and counts, NaNs, overlapping or
//! enclosed placements, unwritable outputs, bad names. Each case runs the release or debug
//! binary under an 8 GiB address-space limit (`ulimit -v`) and a 30 s bound, and must give
//! exit code 2 and one line naming the file or flag and the field — or, where the input is
//! legal, run and end by itself.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const ADDRESS_SPACE_KIB: u64 = 8 * 1024 * 1024;
const BOUND: Duration = Duration::from_secs(30);

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("orion-sim-hostile-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

struct Outcome {
    code: Option<i32>,
    stderr: String,
    elapsed: Duration,
}

/// Runs `orion-sim ARGS` under the address-space limit; kills it past [`BOUND`].
fn run(args: &[&str]) -> Outcome {
    let script = format!("ulimit -v {ADDRESS_SPACE_KIB} && exec \"$0\" \"$@\"");
    let started = Instant::now();
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(script)
        .arg(env!("CARGO_BIN_EXE_orion-sim"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn sh");
    let mut stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = stderr.read_to_string(&mut s);
        s
    });
    let code = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status.code();
        }
        if started.elapsed() > BOUND {
            let _ = child.kill();
            let _ = child.wait();
            panic!("orion-sim {args:?} ran past {BOUND:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    Outcome { code, stderr: reader.join().unwrap(), elapsed: started.elapsed() }
}

/// Exit 2, one line of stderr (after the per-robot provenance lines), every needle in it.
fn refused(args: &[&str], needles: &[&str]) {
    let o = run(args);
    let lines: Vec<&str> = o.stderr.lines().filter(|l| !l.contains("defaults used")).collect();
    assert_eq!(o.code, Some(2), "{args:?}: exit {:?}, stderr:\n{}", o.code, o.stderr);
    assert_eq!(lines.len(), 1, "{args:?}: one line expected:\n{}", o.stderr);
    for n in needles {
        assert!(lines[0].contains(n), "{args:?}: `{n}` missing in: {}", lines[0]);
    }
    assert!(lines[0].len() < 600, "{args:?}: an overlong line: {}", lines[0]);
    assert!(o.elapsed < Duration::from_secs(10), "{args:?}: took {:?}", o.elapsed);
}

/// The shipped 3-robot warehouse scenario with its paths made absolute and `edits` applied
/// (each `from` must occur).
fn scenario(dir: &Path, name: &str, edits: &[(&str, &str)]) -> PathBuf {
    let mut s = std::fs::read_to_string(root().join("scenarios/warehouse_3robots.toml"))
        .unwrap()
        .replace("../", &format!("{}/", root().display()));
    for (from, to) in edits {
        assert!(s.contains(from), "`{from}` not in the scenario");
        s = s.replacen(from, to, 1);
    }
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, s).unwrap();
    p
}

/// The shipped warehouse world with `edits`, and a scenario that uses it.
fn world_scenario(dir: &Path, name: &str, edits: &[(&str, &str)], extra: &str) -> PathBuf {
    let mut w = std::fs::read_to_string(root().join("worlds/warehouse_70x60.toml")).unwrap();
    for (from, to) in edits {
        assert!(w.contains(from), "`{from}` not in the world");
        w = w.replacen(from, to, 1);
    }
    w.push_str(extra);
    let wp = dir.join(format!("{name}.world.toml"));
    std::fs::write(&wp, w).unwrap();
    let world = format!("{}/worlds/warehouse_70x60.toml", root().display());
    scenario(dir, name, &[(world.as_str(), wp.to_str().unwrap())])
}

/// The shipped AMR URDF with `edits`, and a scenario whose robots use it.
fn urdf_scenario(dir: &Path, name: &str, edits: &[(&str, &str)]) -> PathBuf {
    let mut u = std::fs::read_to_string(root().join("robots/amr.urdf")).unwrap();
    for (from, to) in edits {
        assert!(u.contains(from), "`{from}` not in the URDF");
        u = u.replacen(from, to, 1);
    }
    let up = dir.join(format!("{name}.urdf"));
    std::fs::write(&up, u).unwrap();
    let text = std::fs::read_to_string(scenario(dir, name, &[])).unwrap();
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text.replace(&format!("{}/robots/amr.urdf", root().display()), up.to_str().unwrap())).unwrap();
    p
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn absurd_scenario_numbers_are_refused_with_their_limit() {
    let d = tmp("numbers");
    let cases: &[(&str, &str, &str, &[&str])] = &[
        ("res_tiny", "map_resolution = 0.4", "map_resolution = 1e-6", &["map_resolution", "0.02"]),
        ("res_small", "map_resolution = 0.4", "map_resolution = 0.001", &["map_resolution", "0.02"]),
        ("samples", "range_max = 20.0", "range_max = 20.0\nsamples = 10000000", &["lidar.samples", "100000"]),
        ("physics_hz", "physics_hz = 50.0", "physics_hz = 1e9", &["rates.physics_hz", "10000"]),
        ("lidar_hz", "lidar_hz = 10.0", "lidar_hz = 1e-300", &["rates.lidar_hz", "1e-300"]),
        ("tolerance", "waypoint_tolerance = 0.5", "waypoint_tolerance = 1000", &["waypoint_tolerance", "5"]),
        ("yaw", "start = [7.0, 4.0, 1.5708]", "start = [7.0, 4.0, 1e300]", &["robots[0].start", "yaw"]),
        ("time_limit", "time_limit = 900.0", "time_limit = 1e9", &["time_limit", "1000000"]),
        ("sigma", "dropout = 0.005", "dropout = 0.005\ngaussian_sigma = 1e300", &["gaussian_sigma", "100"]),
        ("angle_nan", "range_max = 20.0", "range_max = 20.0\nangle_min = nan", &["lidar.angle_min", "NaN"]),
        ("angle_inf", "range_max = 20.0", "range_max = 20.0\nangle_max = inf", &["lidar.angle_max"]),
        ("planner", "name = \"greedy\"", "name = \"prioritized\"", &["planner.name", "prioritized"]),
        ("robot_name", "[[robots]]\n", "[[robots]]\nname = \"my robot!\"\n", &["robots[0].name", "ROS name"]),
    ];
    for (name, from, to, needles) in cases {
        let p = scenario(&d, name, &[(from, to)]);
        let mut n = needles.to_vec();
        n.push(s(&p));
        refused(&["run", s(&p)], &n);
    }
}

#[test]
fn placements_that_cannot_work_are_refused() {
    let d = tmp("placement");
    let cases: &[(&str, &str, &str, &[&str])] = &[
        // Overlapping footprints (0.5 m apart, 0.52 m wide bodies).
        ("overlap", "start = [35.0, 4.0, 1.5708]", "start = [7.5, 4.0, 1.5708]", &["robots[1].start", "overlaps"]),
        // Two robots with one target.
        ("same_target", "target = [35.0, 57.0]", "target = [60.0, 57.0]", &["robots[1].target"]),
        // A target 1 cm from the north wall.
        ("wall", "target = [35.0, 57.0]", "target = [35.0, 59.99]", &["robots[1].target", "obstacle"]),
        // A target inside a shelf.
        ("in_shelf", "target = [35.0, 57.0]", "target = [8.0, 12.0]", &["robots[1].target"]),
        // A start whose rectangle (0.62 m × 0.52 m, yawed along x) has a corner in a shelf unit
        // (units span x 6.1–7.9, y 10–12): the centre is 0.35 m from the shelf's south face.
        ("corner", "start = [7.0, 4.0, 1.5708]", "start = [8.2, 9.7, 0.6]", &["robots[0].start"]),
    ];
    for (name, from, to, needles) in cases {
        let p = scenario(&d, name, &[(from, to)]);
        refused(&["run", s(&p)], needles);
    }
    // A target inside a closed box of obstacles: unreachable in the ground truth.
    let boxed = "\n[[obstacles]]\ncenter = [35.0, 52.0]\nsize = [4.2, 0.2]\n[[obstacles]]\ncenter = [35.0, 48.0]\nsize = [4.2, 0.2]\n[[obstacles]]\ncenter = [33.0, 50.0]\nsize = [0.2, 4.2]\n[[obstacles]]\ncenter = [37.0, 50.0]\nsize = [0.2, 4.2]\n";
    let p = world_scenario(&d, "boxed", &[("[prior]", "[prior_unused]")], "");
    let text = std::fs::read_to_string(&p).unwrap().replacen("target = [35.0, 57.0]", "target = [35.0, 50.0]", 1);
    std::fs::write(&p, text).unwrap();
    let wp = d.join("boxed.world.toml");
    let w = std::fs::read_to_string(&wp).unwrap();
    let cut = w.find("[prior_unused]").unwrap();
    std::fs::write(&wp, format!("{}{boxed}", &w[..cut])).unwrap();
    refused(&["run", s(&p)], &["robots[1].target", "cannot be reached", "allow_unreachable"]);
    // With `allow_unreachable`, the run ends by itself long before its 900 s limit: the robot
    // gives up, the others arrive, and --require-arrival turns that into exit 1.
    let text = std::fs::read_to_string(&p).unwrap().replacen("seed = 1", "seed = 1\nallow_unreachable = true", 1);
    std::fs::write(&p, text).unwrap();
    let json = d.join("boxed.json");
    let o = run(&["run", s(&p), "--json", s(&json), "--require-arrival"]);
    assert_eq!(o.code, Some(1), "{}", o.stderr);
    assert!(o.stderr.contains("robot_1") && o.stderr.contains("did not arrive"), "{}", o.stderr);
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert!(v["sim_time"].as_f64().unwrap() < 200.0, "ran {} s", v["sim_time"]);
    let robots = v["robots"].as_array().unwrap();
    assert!(robots[0]["success"].as_bool().unwrap() && robots[2]["success"].as_bool().unwrap());
    let why = robots[1]["given_up"].as_str().unwrap();
    assert!(why == "proved unreachable" || why == "stalled", "{why}");
}

#[test]
fn absurd_worlds_and_robots_are_refused() {
    let d = tmp("worlds");
    let p = world_scenario(&d, "count", &[("count = 8", "count = 1000000000")], "");
    refused(&["run", s(&p)], &["shelf_rows[0].count", "100000"]);
    let p = world_scenario(&d, "bounds", &[("max = [70.0, 60.0]", "max = [1e7, 1e7]")], "");
    refused(&["run", s(&p)], &["map_resolution", "limit"]);
    let p = world_scenario(&d, "added", &[("added = 6", "added = 1000000000")], "");
    refused(&["run", s(&p)], &["prior.added", "1000"]);
    let p = world_scenario(
        &d,
        "prior_outside",
        &[
            ("mode = \"derive\"", "mode = \"list\""),
            ("seed = 2601\nmoved = 8\nadded = 6\nremoved = 10\nmax_shift = 3.0\nmin_gap = 0.2", ""),
        ],
        "[[prior.shelves]]\ncenter = [100.0, 100.0]\nsize = [1.0, 1.0]\n",
    );
    refused(&["run", s(&p)], &["prior.shelves[0]", "outside the bounds"]);
    let p = urdf_scenario(&d, "wheel_zero", &[("velocity=\"20.0\"", "velocity=\"0\"")]);
    refused(&["run", s(&p)], &["wheel_zero.urdf", "limit/velocity", "positive"]);
    let p = urdf_scenario(&d, "wheel_neg", &[("velocity=\"20.0\"", "velocity=\"-3\"")]);
    refused(&["run", s(&p)], &["wheel_neg.urdf", "limit/velocity"]);
    let p = urdf_scenario(&d, "mass_nan", &[("mass value=\"40.0\"", "mass value=\"nan\"")]);
    refused(&["run", s(&p)], &["mass_nan.urdf", "mass"]);
    // 100,000 nested elements: refused by depth, no stack overflow.
    let deep =
        format!("<robot name=\"deep\">{}{}</robot>", "<link name=\"a\">".repeat(100_000), "</link>".repeat(100_000));
    let up = d.join("deep.urdf");
    std::fs::write(&up, deep).unwrap();
    let p = d.join("deep.toml");
    let text = std::fs::read_to_string(scenario(&d, "deep_base", &[])).unwrap();
    std::fs::write(&p, text.replace(&format!("{}/robots/amr.urdf", root().display()), s(&up))).unwrap();
    refused(&["run", s(&p)], &["deep.urdf", "256"]);
}

#[test]
fn absurd_map_files_and_solver_flags_are_refused() {
    let d = tmp("maps");
    let yaml = d.join("m.yaml");
    std::fs::write(&yaml, "image: m.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n").unwrap();
    for header in ["P5\n4294967296 4294967296\n255\n", "P2\n316228 316228\n255\n0 0 0\n"] {
        std::fs::write(d.join("m.pgm"), header).unwrap();
        refused(&["map", s(&yaml)], &["m.pgm", "100000000"]);
    }
    std::fs::write(d.join("m.pgm"), b"P5\n2 2\n255\n\x00\xff\xff\x00").unwrap();
    std::fs::write(&yaml, "image: m.pgm\nresolution: 0.05\norigin: [nan, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n").unwrap();
    refused(&["map", s(&yaml)], &["m.yaml", "origin"]);
    // MovingAI: a 4e9 × 4e9 header; a time limit of 1e300 s.
    let map = d.join("huge.map");
    std::fs::write(&map, "type octile\nheight 4000000000\nwidth 4000000000\nmap\n....\n").unwrap();
    let data = root().join("tests/data/movingai");
    let real_map = data.join("warehouse-10-20-10-2-1.map");
    let scen = data.join("warehouse-10-20-10-2-1-random-1.scen");
    refused(&["mapf", "--map", s(&map), "--scen", s(&scen), "--agents", "2"], &["huge.map", "100000000"]);
    refused(
        &["mapf", "--map", s(&real_map), "--scen", s(&scen), "--agents", "2", "--time-limit", "1e300"],
        &["--time-limit"],
    );
    // The shipped weights with every value NaN.
    let shipped =
        candle_core::safetensors::load(root().join("weights/orion.safetensors"), &candle_core::Device::Cpu).unwrap();
    let t: std::collections::HashMap<String, candle_core::Tensor> =
        shipped.into_iter().map(|(k, v)| (k, (v * f64::NAN).unwrap())).collect();
    let w = d.join("nan.safetensors");
    candle_core::safetensors::save(&t, &w).unwrap();
    let pd = root().join("worlds/orion/maps_priori_test_new_3");
    let td = root().join("worlds/orion/maps_GT_test_new_3");
    refused(
        &[
            "eval",
            "--prior-dir",
            s(&pd),
            "--truth-dir",
            s(&td),
            "--agents",
            "3",
            "--planner",
            "orion",
            "--weights",
            s(&w),
        ],
        &["nan.safetensors"],
    );
}

#[test]
fn unwritable_outputs_are_refused_before_anything_runs() {
    let d = tmp("outputs");
    let p = scenario(&d, "plain", &[]);
    refused(&["run", s(&p), "--json", "/nonexistent/dir/r.json"], &["/nonexistent/dir/r.json"]);
    refused(&["run", s(&p), "--plot", "/nonexistent/dir/r.png"], &["/nonexistent/dir/r.png"]);
    let busy = d.join("busy");
    std::fs::create_dir_all(&busy).unwrap();
    std::fs::write(busy.join("notes.txt"), "mine").unwrap();
    refused(&["run", s(&p), "--record", s(&busy)], &["busy"]);
    let pd = root().join("worlds/orion/maps_priori_test_new_3");
    let td = root().join("worlds/orion/maps_GT_test_new_3");
    refused(
        &["eval", "--prior-dir", s(&pd), "--truth-dir", s(&td), "--agents", "3", "--json", "/nonexistent/e.json"],
        &["/nonexistent/e.json"],
    );
    let data = root().join("tests/data/movingai");
    let map = data.join("warehouse-10-20-10-2-1.map");
    let scen = data.join("warehouse-10-20-10-2-1-random-1.scen");
    refused(
        &["mapf", "--map", s(&map), "--scen", s(&scen), "--agents", "2", "--paths", "/nonexistent/p.txt"],
        &["/nonexistent/p.txt"],
    );
    let maps = root().join("tests/data/orion-maps");
    let cfg = d.join("tiny.toml");
    std::fs::write(
        &cfg,
        format!(
            "prior_dir = \"{}\"\ntruth_dir = \"{}\"\nheld_out = 2\n",
            maps.join("maps_priori").display(),
            maps.join("maps_GT").display()
        ),
    )
    .unwrap();
    refused(&["train", s(&cfg), "--out", "/proc/nope"], &["/proc/nope"]);
}

/// More than 64 robots with the ORION planner: no 64-bit mask overflows. A 70-robot team in
/// the shipped warehouse (two rows in the south docks, targets in the north staging area)
/// loads and runs its first seconds.
#[test]
fn seventy_robots_with_the_orion_planner_run() {
    let d = tmp("seventy");
    let mut sc = format!(
        "name = \"seventy\"\nworld = \"{}/worlds/warehouse_70x60.toml\"\nseed = 1\ntime_limit = 2.0\nmap_resolution = 0.4\n[planner]\nname = \"orion\"\n",
        root().display()
    );
    for i in 0..70 {
        let (x, row) = (2.5 + 1.8 * (i % 35) as f64, i / 35);
        let (y, ty) = (3.0 + 3.0 * row as f64, 53.0 + 3.0 * row as f64);
        sc.push_str(&format!(
            "[[robots]]\nurdf = \"{}/robots/amr.urdf\"\nstart = [{x}, {y}, 1.5708]\ntarget = [{x}, {ty}]\n",
            root().display()
        ));
    }
    let p = d.join("seventy.toml");
    std::fs::write(&p, sc).unwrap();
    let o = run(&["run", s(&p)]);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
}

/// The README's limits table is what `orion-sim limits` prints.
#[test]
fn readme_holds_the_limits_table() {
    let o = Command::new(env!("CARGO_BIN_EXE_orion-sim")).arg("limits").output().unwrap();
    assert!(o.status.success());
    let table = String::from_utf8(o.stdout).unwrap();
    assert_eq!(table, orion_sim::limits::markdown());
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    assert!(readme.contains(&table), "README.md lacks the current `orion-sim limits` table:\n{table}");
}
