//! Inputs found by the parser property tests (tests/fuzz_parsers.rs), kept as they were found
//! in `tests/data/fuzz/regressions/`: each once gave an error message over several lines.

use std::path::{Path, PathBuf};
use std::process::Command;

fn data(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/fuzz").join(rel)
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("orion-fuzz-regression-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &to.join(e.file_name()));
        } else {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

fn assert_one_line(msg: &str, needles: &[&str]) {
    assert!(!msg.contains('\n'), "one line expected: {msg:?}");
    for n in needles {
        assert!(msg.contains(n), "`{n}` missing in: {msg}");
    }
}

/// `bare.pth` with one of its byte "lines" moved: the pickle reader's error carried candle's
/// backtrace (with `RUST_BACKTRACE=1`) over dozens of lines.
#[test]
fn pth_with_a_moved_line_is_one_line_even_with_backtraces_on() {
    let out = Command::new(env!("CARGO_BIN_EXE_orion-sim"))
        .arg("inspect-weights")
        .arg(data("regressions/moved_line.pth"))
        .env("RUST_BACKTRACE", "1")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "one line expected: {err}");
    assert!(err.contains("moved_line.pth") && err.contains("unknown op-code"), "{err}");
    let e = orion_sim::nn::read_state_dict(&data("regressions/moved_line.pth"), None).unwrap_err();
    assert_one_line(&e.to_string(), &["moved_line.pth", "not a readable PyTorch checkpoint"]);
}

/// A line break inside a mesh `<uri>` was quoted into the message as is.
#[test]
fn mesh_uri_with_a_line_break_is_quoted_on_one_line() {
    let d = tmp("uri");
    copy_dir(&data("sdf_world"), &d);
    std::fs::copy(data("regressions/uri_line_break.model.sdf"), d.join("models/crate/model.sdf")).unwrap();
    let e = orion_sim::world::load_world(&d.join("world.toml")).unwrap_err();
    assert_one_line(&e.to_string(), &["model.sdf", "line 9 <uri>", r"[[robots]]\nmodel://crate"]);
}

/// `${` inserted after an element: the xacro error quoted the text after it, line break included.
#[test]
fn unclosed_xacro_expression_is_quoted_on_one_line() {
    let e = orion_sim::robot::load_robot(&data("regressions/unclosed_expression.urdf")).unwrap_err();
    assert_one_line(&e.to_string(), &["unclosed_expression.urdf", "unclosed ${", r"\n"]);
}

/// An ASCII PGM pixel of 8446744073709551616 (fits in 64 bits) overflowed the scaling to 0–255
/// (`ORION_FUZZ_SEED=99`).
#[test]
fn ascii_pgm_pixel_above_maxval_is_refused() {
    let d = tmp("pgm");
    std::fs::copy(data("regressions/huge_pixel.pgm"), d.join("ascii.pgm")).unwrap();
    std::fs::copy(data("map_server/ascii.yaml"), d.join("ascii.yaml")).unwrap();
    let e = orion_sim::map::load_map_server(&d.join("ascii.yaml")).unwrap_err();
    assert_one_line(
        &e.to_string(),
        &["ascii.pgm", "PGM pixel 0 (row 0, column 0): value 8446744073709551616 is above maxval 255"],
    );
}
