//! MovingAI parser errors: malformed files give an InputError naming the file (and line).

use std::path::Path;

use orion_sim::error::InputError;
use orion_sim::mapf::{MovingAiMap, Scenario};

const GOOD_MAP: &str = "type octile\nheight 2\nwidth 3\nmap\n..T\n...\n";

fn map_err(text: &str) -> InputError {
    MovingAiMap::parse(Path::new("bad.map"), text).expect_err("should fail")
}

fn scen_err(text: &str) -> InputError {
    Scenario::parse(Path::new("bad.scen"), text).expect_err("should fail")
}

#[test]
fn good_map_parses() {
    let m = MovingAiMap::parse(Path::new("ok.map"), GOOD_MAP).unwrap();
    assert_eq!((m.height, m.width), (2, 3));
    assert!(m.is_free(0, 0) && !m.is_free(0, 2) && m.is_free(1, 2));
    let g = m.to_graph();
    assert_eq!(g.num_vertices(), 5);
    assert_eq!(g.num_directed_edges(), 2 * 5);
}

#[test]
fn malformed_maps_name_file_and_line() {
    for (text, needle) in [
        ("type octile\nheight 2\nwidth 3\nmap\n..T\n..\n", "line 6"),
        ("type octile\nheight 2\nwidth 3\nmap\n..X\n...\n", "unknown terrain"),
        ("type octile\nheight two\nwidth 3\nmap\n", "height"),
        ("type octile\nwidth 3\nmap\n...\n", "height"),
        ("type octile\nheight 3\nwidth 3\nmap\n...\n...\n", "3"),
        ("type octile\nheight 1\nwidth 3\n", "map"),
        ("type octile\nheight 1\nwidth 3\nmap\n...\n...\n", "more than"),
    ] {
        let e = map_err(text);
        assert_eq!(e.path, Path::new("bad.map"));
        let msg = e.to_string();
        assert!(msg.starts_with("bad.map: "), "{msg}");
        assert!(msg.contains(needle), "`{msg}` should mention `{needle}`");
    }
}

#[test]
fn missing_map_file_is_input_error() {
    let e = MovingAiMap::load("/nonexistent/x.map").unwrap_err();
    assert!(e.to_string().contains("/nonexistent/x.map"));
}

#[test]
fn malformed_scens_name_file_and_line() {
    let ok = "version 1\n0\tm.map\t3\t2\t0\t0\t2\t1\t3.0\n";
    let s = Scenario::parse(Path::new("ok.scen"), ok).unwrap();
    assert_eq!(s.agents.len(), 1);
    assert_eq!((s.agents[0].start_col, s.agents[0].goal_row), (0, 1));
    for (text, needle) in [
        ("version 1\n0\tm.map\t3\t2\t0\t0\t2\n", "line 2: expected 9 fields"),
        ("version 1\n0\tm.map\t3\t2\tx\t0\t2\t1\t3.0\n", "start x"),
        ("version 1\n0\tm.map\t3\t2\t0\t0\t2\t1\tlong\n", "optimal length"),
        ("version 1\n0\tm.map\t3\t2\t0\t-1\t2\t1\t3.0\n", "start y"),
    ] {
        let e = scen_err(text);
        assert_eq!(e.path, Path::new("bad.scen"));
        assert!(e.to_string().contains(needle), "`{e}` should mention `{needle}`");
    }
}

#[test]
fn scenario_cells_checked_against_map() {
    let m = MovingAiMap::parse(Path::new("ok.map"), GOOD_MAP).unwrap();
    let g = m.to_graph();
    // Goal (x=2, y=0) is an obstacle.
    let s = Scenario::parse(Path::new("s.scen"), "version 1\n0\tm\t3\t2\t0\t0\t2\t0\t2\n").unwrap();
    let e = s.instance(&m, &g, 1).unwrap_err();
    assert!(e.to_string().contains("s.scen: line 2: goal"), "{e}");
    // Too many agents requested.
    let s = Scenario::parse(Path::new("s.scen"), "version 1\n0\tm\t3\t2\t0\t0\t2\t1\t2\n").unwrap();
    let e = s.instance(&m, &g, 2).unwrap_err();
    assert!(e.to_string().contains("only 1 rows"), "{e}");
    // Outside the map.
    let s = Scenario::parse(Path::new("s.scen"), "version 1\n0\tm\t3\t2\t7\t0\t2\t1\t2\n").unwrap();
    assert!(s.instance(&m, &g, 1).unwrap_err().to_string().contains("start"));
}

#[test]
fn cli_reports_bad_input_with_exit_code_2() {
    let dir = std::env::temp_dir().join(format!("orion-mapf-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let map = dir.join("m.map");
    let scen = dir.join("m.scen");
    std::fs::write(&map, "type octile\nheight 2\nwidth 3\nmap\n..T\n..\n").unwrap();
    std::fs::write(&scen, "version 1\n0\tm\t3\t2\t0\t0\t2\t1\t3\n").unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_orion-sim"))
        .args(["mapf", "--map", map.to_str().unwrap(), "--scen", scen.to_str().unwrap(), "-k", "1"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("m.map") && err.contains("line 6"), "{err}");

    // A good instance: stats printed, paths written in `Agent i: (row,col)->...` form.
    std::fs::write(&map, GOOD_MAP).unwrap();
    let paths = dir.join("paths.txt");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_orion-sim"))
        .args(["mapf", "--map", map.to_str().unwrap(), "--scen", scen.to_str().unwrap(), "-k", "1"])
        .args(["--solver", "lns2", "--paths", paths.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("soc: 3") && stdout.contains("lower_bound: 3") && stdout.contains("makespan: 3"),
        "{stdout}"
    );
    let written = std::fs::read_to_string(&paths).unwrap();
    let line = written.trim();
    assert!(line.starts_with("Agent 0: (0,0)->") && line.ends_with("->(1,2)->"), "{line}");
    assert_eq!(line.matches("->").count(), 4, "{line}");

    // An absurd time limit is bad input, not a panic.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_orion-sim"))
        .args(["mapf", "--map", map.to_str().unwrap(), "--scen", scen.to_str().unwrap(), "-k", "1"])
        .args(["--time-limit", "1e300"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--time-limit: 1e300 s is too long"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_huge_map_header_is_refused_before_allocating() {
    let e = map_err("type octile\nheight 4000000000\nwidth 4000000000\nmap\n...\n");
    assert!(e.message.contains("above the limit of 100000000 cells"), "{}", e.message);
}

/// A 3 × 5 map whose wall (column 2) cuts the west side off the east side.
const SPLIT_MAP: &str = "type octile\nheight 3\nwidth 5\nmap\n..@..\n..@..\n..@..\n";

#[test]
fn shared_starts_and_unreachable_goals_name_the_scenario_line() {
    let m = MovingAiMap::parse(Path::new("split.map"), SPLIT_MAP).unwrap();
    let g = m.to_graph();
    // Lines 2 and 3 both start at (x=0, y=0).
    let s = Scenario::parse(Path::new("s.scen"), "version 1\n0\tm\t5\t3\t0\t0\t1\t0\t1\n0\tm\t5\t3\t0\t0\t0\t2\t2\n")
        .unwrap();
    let e = s.instance(&m, &g, 2).unwrap_err().to_string();
    assert!(e.contains("s.scen: line 3: start (x=0, y=0) is also the start of line 2"), "{e}");
    assert!(s.instance(&m, &g, 1).is_ok());
    // Line 3's goal (x=4, y=1) lies behind the wall.
    let s = Scenario::parse(Path::new("s.scen"), "version 1\n0\tm\t5\t3\t0\t0\t1\t0\t1\n0\tm\t5\t3\t1\t1\t4\t1\t3\n")
        .unwrap();
    let e = s.instance(&m, &g, 2).unwrap_err().to_string();
    assert!(e.contains("s.scen: line 3: goal (x=4, y=1) cannot be reached from start (x=1, y=1) on split.map"), "{e}");
    // A shared goal is refused only while goals block.
    let s = Scenario::parse(Path::new("s.scen"), "version 1\n0\tm\t5\t3\t0\t0\t1\t2\t3\n0\tm\t5\t3\t0\t2\t1\t2\t1\n")
        .unwrap();
    assert!(s.instance(&m, &g, 2).is_ok());
    let e = s.check_goals_apart(2).unwrap_err().to_string();
    assert!(e.contains("s.scen: line 3: goal (x=1, y=2) is also the goal of line 2"), "{e}");
}

#[test]
fn cli_refuses_shared_starts_unreachable_and_shared_goals_with_exit_code_2() {
    let dir = std::env::temp_dir().join(format!("orion-mapf-cli-bad-instance-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let map = dir.join("split.map");
    let scen = dir.join("bad.scen");
    std::fs::write(&map, SPLIT_MAP).unwrap();
    let mapf = |extra: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_orion-sim"))
            .args(["mapf", "--map", map.to_str().unwrap(), "--scen", scen.to_str().unwrap(), "-k", "2"])
            .args(extra)
            .output()
            .unwrap()
    };
    for (text, needles) in [
        ("version 1\n0\tm\t5\t3\t0\t0\t1\t0\t1\n0\tm\t5\t3\t0\t0\t0\t2\t2\n", ["line 3", "also the start of line 2"]),
        ("version 1\n0\tm\t5\t3\t4\t0\t0\t0\t4\n0\tm\t5\t3\t0\t1\t1\t1\t1\n", ["line 2", "cannot be reached"]),
        ("version 1\n0\tm\t5\t3\t0\t0\t1\t2\t3\n0\tm\t5\t3\t0\t2\t1\t2\t1\n", ["line 3", "also the goal of line 2"]),
    ] {
        std::fs::write(&scen, text).unwrap();
        let out = mapf(&[]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert_eq!(err.trim().lines().count(), 1, "one line expected: {err}");
        assert!(err.contains("bad.scen"), "{err}");
        for n in needles {
            assert!(err.contains(n), "`{n}` missing in: {err}");
        }
    }
    // Agents that leave the graph at their goals may share one.
    let out = mapf(&["--no-goal-blocking"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}
