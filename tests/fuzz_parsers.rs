//! Property tests that fuzz every input parser with mutations of real files.
//!
//! Each parser starts from a seed corpus in `tests/data/fuzz/<parser>/` (small shipped
//! examples and hand-written files). A case copies the corpus folder to a temporary folder
//! (so that references to sibling files resolve), mutates one file of it (byte flips, bytes
//! set, truncation, byte runs inserted or deleted, lines deleted, duplicated or moved, numbers
//! replaced by extreme values, structural tokens inserted) and calls the library loader. The
//! property: the loader returns `Ok` or an `Err` whose message is one line naming a file of
//! the case; it never panics, finishes within [`CASE_TIME_LIMIT`] and never asks for an
//! allocation above [`MAX_ALLOCATION`] (the inputs are a few KiB: a huge allocation means a
//! missing size check).
//!
//! The runs are deterministic: every parser has its own fixed ChaCha seed and no failure
//! persistence. Cases per parser (26,600 in all, about 90 s for the whole file in a debug build
//! on 2 cores): scenario 1500, world 2500, SDF world 1500, URDF 2500, TurtleBot3 URDF + SDF
//! 1500, xacro 2500, map_server 3000, ORION PNG 1000, MovingAI 4000, training config 3000,
//! suite 600, checkpoints 3000. `ORION_FUZZ_SCALE=N` multiplies the counts and
//! `ORION_FUZZ_SEED=S` draws another sequence, for longer local runs (seed 99 found the PGM
//! pixel overflow in tests/fuzz_regressions.rs); `ORION_FUZZ_VERBOSE=1` prints every error.

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestError, TestRng, TestRunner};

/// One case must finish within this (debug build).
const CASE_TIME_LIMIT: Duration = Duration::from_secs(5);

/// Largest single allocation a loader may ask for on these small inputs.
const MAX_ALLOCATION: usize = 1 << 30;

/// The system allocator, refusing (null: the process aborts with the size in the message)
/// any single allocation above [`MAX_ALLOCATION`].
struct Capped;

static REFUSED: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Capped {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if layout.size() > MAX_ALLOCATION {
            REFUSED.store(layout.size(), Ordering::SeqCst);
            return std::ptr::null_mut();
        }
        System.alloc(layout)
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if layout.size() > MAX_ALLOCATION {
            REFUSED.store(layout.size(), Ordering::SeqCst);
            return std::ptr::null_mut();
        }
        System.alloc_zeroed(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size > MAX_ALLOCATION {
            REFUSED.store(new_size, Ordering::SeqCst);
            return std::ptr::null_mut();
        }
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static ALLOCATOR: Capped = Capped;

/// Values a number in an input is replaced by.
const EXTREMES: &[&str] =
    &["0", "-1", "1e300", "-1e300", "NaN", "nan", "inf", "-inf", "4294967296", "1e-300", "-0", "18446744073709551616"];

/// Fragments that change a file's structure.
const TOKENS: &[&str] = &[
    "\n",
    "\"",
    "'",
    "=",
    "[",
    "]",
    "{",
    "}",
    ",",
    ":",
    "<",
    ">",
    "/>",
    "</",
    "<!--",
    "-->",
    "&",
    "&amp;",
    "${",
    "}",
    "$(",
    "[[robots]]\n",
    "[lidar]\n",
    "- ",
    "~",
    "\t",
    "\u{0}",
    "\u{feff}",
    "é",
    "<link name=\"x\"/>",
    "<include><uri>model://crate</uri></include>",
    "<xacro:include filename=\"robot.urdf.xacro\"/>",
    "${1/0}",
    "${a}",
    "$(arg none)",
    "<model name=\"m\"/>",
    "<!DOCTYPE a [<!ENTITY e \"eeeeeeeeee\">]>",
];

#[derive(Clone, Debug)]
enum Mutation {
    FlipBit(Index, u8),
    SetByte(Index, u8),
    Truncate(Index),
    Insert(Index, Vec<u8>),
    Delete(Index, usize),
    DeleteLine(Index),
    DuplicateLines(Index, usize),
    MoveLine(Index, Index),
    Number(Index, usize),
    Token(Index, usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        2 => (any::<Index>(), 0u8..7).prop_map(|(i, b)| Mutation::FlipBit(i, b)),
        1 => (any::<Index>(), any::<u8>()).prop_map(|(i, b)| Mutation::SetByte(i, b)),
        1 => any::<Index>().prop_map(Mutation::Truncate),
        1 => (any::<Index>(), prop::collection::vec(any::<u8>(), 1..8)).prop_map(|(i, v)| Mutation::Insert(i, v)),
        1 => (any::<Index>(), 1usize..32).prop_map(|(i, n)| Mutation::Delete(i, n)),
        2 => any::<Index>().prop_map(Mutation::DeleteLine),
        2 => (any::<Index>(), 1usize..12).prop_map(|(i, n)| Mutation::DuplicateLines(i, n)),
        1 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Mutation::MoveLine(a, b)),
        4 => (any::<Index>(), 0..EXTREMES.len()).prop_map(|(i, k)| Mutation::Number(i, k)),
        2 => (any::<Index>(), 0..TOKENS.len()).prop_map(|(i, k)| Mutation::Token(i, k)),
    ]
}

/// Byte ranges of the lines (each with its `\n`).
fn lines(b: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = 0;
    for (i, &c) in b.iter().enumerate() {
        if c == b'\n' {
            out.push((start, i + 1));
            start = i + 1;
        }
    }
    if start < b.len() {
        out.push((start, b.len()));
    }
    out
}

/// Byte ranges of the numbers (`-12`, `0.5`, `1e-4`, `3.`).
fn numbers(b: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let prev_ok = i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_' || b[i - 1] == b'.');
        if b[i].is_ascii_digit() && prev_ok {
            let mut s = i;
            if s > 0 && (b[s - 1] == b'-' || b[s - 1] == b'+') {
                s -= 1;
            }
            let mut e = i;
            while e < b.len() && (b[e].is_ascii_digit() || b[e] == b'.') {
                e += 1;
            }
            if e + 1 < b.len() && (b[e] == b'e' || b[e] == b'E') {
                let mut f = e + 1;
                if b[f] == b'-' || b[f] == b'+' {
                    f += 1;
                }
                if f < b.len() && b[f].is_ascii_digit() {
                    e = f;
                    while e < b.len() && b[e].is_ascii_digit() {
                        e += 1;
                    }
                }
            }
            out.push((s, e));
            i = e;
        } else {
            i += 1;
        }
    }
    out
}

fn apply(mut b: Vec<u8>, muts: &[Mutation]) -> Vec<u8> {
    for m in muts {
        let n = b.len();
        match m {
            Mutation::FlipBit(i, bit) if n > 0 => b[i.index(n)] ^= 1 << bit,
            Mutation::SetByte(i, v) if n > 0 => b[i.index(n)] = *v,
            Mutation::Truncate(i) => b.truncate(i.index(n + 1)),
            Mutation::Insert(i, v) => {
                let at = i.index(n + 1);
                b.splice(at..at, v.iter().copied());
            }
            Mutation::Delete(i, len) if n > 0 => {
                let at = i.index(n);
                b.drain(at..(at + len).min(n));
            }
            Mutation::DeleteLine(i) => {
                let ls = lines(&b);
                if !ls.is_empty() {
                    let (s, e) = ls[i.index(ls.len())];
                    b.drain(s..e);
                }
            }
            Mutation::DuplicateLines(i, count) => {
                let ls = lines(&b);
                if !ls.is_empty() {
                    let first = i.index(ls.len());
                    let last = (first + count - 1).min(ls.len() - 1);
                    let (s, e) = (ls[first].0, ls[last].1);
                    let mut block = b[s..e].to_vec();
                    if block.last() != Some(&b'\n') {
                        block.push(b'\n');
                    }
                    b.splice(e..e, block);
                }
            }
            Mutation::MoveLine(from, to) => {
                let ls = lines(&b);
                if !ls.is_empty() {
                    let (s, e) = ls[from.index(ls.len())];
                    let line: Vec<u8> = b.drain(s..e).collect();
                    let ls = lines(&b);
                    let at = if ls.is_empty() { 0 } else { ls[to.index(ls.len())].0 };
                    b.splice(at..at, line);
                }
            }
            Mutation::Number(i, k) => {
                let ns = numbers(&b);
                if !ns.is_empty() {
                    let (s, e) = ns[i.index(ns.len())];
                    b.splice(s..e, EXTREMES[*k].bytes());
                }
            }
            Mutation::Token(i, k) => {
                let at = i.index(n + 1);
                b.splice(at..at, TOKENS[*k].bytes());
            }
            _ => {}
        }
    }
    b
}

fn corpus(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/fuzz").join(name)
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let dst = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &dst);
        } else {
            std::fs::copy(e.path(), dst).unwrap();
        }
    }
}

/// What a loader gave: the error messages of its calls (empty when every call succeeded).
type Outcome = Vec<String>;

fn err_of<T, E: std::fmt::Display>(r: Result<T, E>, out: &mut Outcome) -> Option<T> {
    match r {
        Ok(v) => Some(v),
        Err(e) => {
            out.push(e.to_string());
            None
        }
    }
}

/// One parser under test: its corpus folder, the files mutated (one per case) and the loader
/// called on the case's folder.
struct Target {
    corpus: &'static str,
    files: &'static [&'static str],
    cases: u32,
    seed: u8,
    load: fn(&Path) -> Outcome,
}

static CASE: AtomicUsize = AtomicUsize::new(0);

/// Cases a loader accepted and refused, per target (printed with `--nocapture`).
struct Tally {
    accepted: AtomicUsize,
    refused: AtomicUsize,
}

/// Runs one case: copies the corpus, writes the mutated file, calls the loader in a thread
/// with a time limit and checks the property.
fn check_case(t: &Target, tally: &Tally, file: usize, muts: &[Mutation]) -> Result<(), TestCaseError> {
    let dir = std::env::temp_dir().join(format!(
        "orion-fuzz-{}-{}-{}",
        std::process::id(),
        t.corpus,
        CASE.fetch_add(1, Ordering::Relaxed)
    ));
    let _ = std::fs::remove_dir_all(&dir);
    copy_dir(&corpus(t.corpus), &dir);
    let target = dir.join(t.files[file]);
    let mutated = apply(std::fs::read(&target).unwrap(), muts);
    std::fs::write(&target, &mutated).unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    let load = t.load;
    let case_dir = dir.clone();
    std::thread::spawn(move || {
        let r = std::panic::catch_unwind(move || load(&case_dir));
        let _ = tx.send(r);
    });
    let show = || format!("{} mutated by {muts:?}: {:?}", t.files[file], String::from_utf8_lossy(&mutated));
    let result = match rx.recv_timeout(CASE_TIME_LIMIT) {
        Err(_) => Err(TestCaseError::fail(format!("took longer than {CASE_TIME_LIMIT:?}: {}", show()))),
        Ok(Err(p)) => {
            let msg = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            Err(TestCaseError::fail(format!("panicked ({msg}): {}", show())))
        }
        Ok(Ok(errors)) => {
            let counter = if errors.is_empty() { &tally.accepted } else { &tally.refused };
            if std::env::var_os("ORION_FUZZ_VERBOSE").is_some() {
                eprintln!("{}: {errors:?}", t.files[file]);
            }
            counter.fetch_add(1, Ordering::Relaxed);
            let dir_s = dir.display().to_string();
            match errors.iter().find(|e| e.contains('\n') || !e.contains(&dir_s)) {
                Some(e) => Err(TestCaseError::fail(format!(
                    "error is not one line naming a file of the case: {e:?}: {}",
                    show()
                ))),
                None => Ok(()),
            }
        }
    };
    if result.is_ok() {
        let _ = std::fs::remove_dir_all(&dir);
    }
    result
}

fn scale() -> u32 {
    std::env::var("ORION_FUZZ_SCALE").ok().and_then(|s| s.parse().ok()).unwrap_or(1)
}

fn run(t: Target) {
    // The unmutated corpus loads.
    let pristine = (t.load)(&corpus(t.corpus));
    assert!(pristine.is_empty(), "{}: the seed corpus does not load: {pristine:?}", t.corpus);
    let cases = t.cases * scale();
    let mut seed = [t.seed; 32];
    if let Some(s) = std::env::var("ORION_FUZZ_SEED").ok().and_then(|s| s.parse::<u64>().ok()) {
        seed[..8].copy_from_slice(&s.to_le_bytes());
    }
    let config = Config {
        cases,
        failure_persistence: None,
        max_shrink_iters: 200,
        max_shrink_time: 60_000,
        max_global_rejects: 0,
        ..Config::default()
    };
    let mut runner = TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &seed));
    let strategy = (0..t.files.len(), prop::collection::vec(mutation(), 1..=3));
    let tally = Tally { accepted: AtomicUsize::new(0), refused: AtomicUsize::new(0) };
    let started = std::time::Instant::now();
    let result = runner.run(&strategy, |(file, muts)| check_case(&t, &tally, file, &muts));
    eprintln!(
        "{}: {cases} cases, {} accepted, {} refused, {:.1} s",
        t.corpus,
        tally.accepted.load(Ordering::Relaxed),
        tally.refused.load(Ordering::Relaxed),
        started.elapsed().as_secs_f64()
    );
    assert_eq!(REFUSED.load(Ordering::SeqCst), 0, "an allocation above the limit was asked for");
    if let Err(e) = result {
        match e {
            TestError::Fail(why, (file, muts)) => {
                panic!("{}: {why}\nminimal input: {} mutated by {muts:?}", t.corpus, t.files[file])
            }
            TestError::Abort(why) => panic!("{}: aborted: {why}", t.corpus),
        }
    }
}

#[test]
fn scenario_files() {
    run(Target {
        corpus: "scenario",
        files: &["scenario.toml", "scenario.toml", "world.toml", "robot.urdf"],
        cases: 1500,
        seed: 1,
        load: |d| {
            let mut out = Outcome::new();
            err_of(orion_sim::scenario::Scenario::load_all(&d.join("scenario.toml")), &mut out);
            out
        },
    });
}

#[test]
fn world_files() {
    run(Target {
        corpus: "world",
        files: &["world.toml"],
        cases: 2500,
        seed: 2,
        load: |d| {
            let mut out = Outcome::new();
            err_of(orion_sim::world::load_world(&d.join("world.toml")), &mut out);
            out
        },
    });
}

#[test]
fn sdf_worlds() {
    run(Target {
        corpus: "sdf_world",
        files: &[
            "small.world",
            "small.world",
            "world.toml",
            "models/crate/model.sdf",
            "models/crate/model.config",
            "models/crate/meshes/crate.stl",
        ],
        cases: 1500,
        seed: 3,
        load: |d| {
            let mut out = Outcome::new();
            err_of(orion_sim::world::load_world(&d.join("world.toml")), &mut out);
            err_of(orion_sim::world::sdf::load_sdf_world(&d.join("small.world"), &[d.join("models")]), &mut out);
            out
        },
    });
}

#[test]
fn urdf_files() {
    run(Target {
        corpus: "urdf",
        files: &["amr.urdf"],
        cases: 2500,
        seed: 4,
        load: |d| {
            let mut out = Outcome::new();
            err_of(orion_sim::robot::load_robot(&d.join("amr.urdf")), &mut out);
            out
        },
    });
}

#[test]
fn turtlebot3_urdf_and_sdf_model() {
    run(Target {
        corpus: "turtlebot3",
        files: &["turtlebot3_burger.urdf", "turtlebot3_burger.model.sdf", "common_properties.urdf"],
        cases: 1500,
        seed: 5,
        load: |d| {
            let (urdf, sdf) = (d.join("turtlebot3_burger.urdf"), d.join("turtlebot3_burger.model.sdf"));
            let mut out = Outcome::new();
            err_of(orion_sim::robot::load_urdf_with_model(&urdf, &sdf), &mut out);
            err_of(orion_sim::robot::load_sdf_robot(&sdf), &mut out);
            out
        },
    });
}

#[test]
fn xacro_files() {
    run(Target {
        corpus: "xacro",
        files: &["robot.urdf.xacro", "robot.urdf.xacro", "parts.xacro"],
        cases: 2500,
        seed: 6,
        load: |d| {
            let mut out = Outcome::new();
            err_of(orion_sim::robot::load_robot(&d.join("robot.urdf.xacro")), &mut out);
            out
        },
    });
}

#[test]
fn map_server_maps() {
    run(Target {
        corpus: "map_server",
        files: &["map.yaml", "map.pgm", "ascii.yaml", "ascii.pgm", "world.toml"],
        cases: 3000,
        seed: 7,
        load: |d| {
            let mut out = Outcome::new();
            err_of(orion_sim::map::load_map_server(&d.join("map.yaml")), &mut out);
            err_of(orion_sim::map::load_map_server(&d.join("ascii.yaml")), &mut out);
            err_of(orion_sim::world::load_world(&d.join("world.toml")), &mut out);
            out
        },
    });
}

#[test]
fn orion_png_pairs() {
    run(Target {
        corpus: "orion",
        files: &["prior.png", "truth.png", "world.toml"],
        cases: 1000,
        seed: 8,
        load: |d| {
            let mut out = Outcome::new();
            err_of(orion_sim::map::load_orion_pair(&d.join("prior.png"), &d.join("truth.png"), 1), &mut out);
            err_of(orion_sim::world::load_world(&d.join("world.toml")), &mut out);
            out
        },
    });
}

#[test]
fn movingai_maps_and_scenarios() {
    run(Target {
        corpus: "movingai",
        files: &["small.map", "small.scen"],
        cases: 4000,
        seed: 9,
        load: |d| {
            let mut out = Outcome::new();
            let map = err_of(orion_sim::mapf::MovingAiMap::load(d.join("small.map")), &mut out);
            let scen = err_of(orion_sim::mapf::Scenario::load(d.join("small.scen")), &mut out);
            if let (Some(map), Some(scen)) = (map, scen) {
                let graph = map.to_graph();
                err_of(scen.instance(&map, &graph, scen.agents.len()), &mut out);
            }
            out
        },
    });
}

#[test]
fn training_configs() {
    run(Target {
        corpus: "train",
        files: &["train.toml"],
        cases: 3000,
        seed: 10,
        load: |d| {
            let mut out = Outcome::new();
            err_of(orion_sim::train::TrainConfig::load(&d.join("train.toml")), &mut out);
            out
        },
    });
}

#[test]
fn suite_files() {
    run(Target {
        corpus: "suite",
        files: &["suite.toml", "suite.toml", "scenario.toml"],
        cases: 600,
        seed: 11,
        load: |d| {
            let mut out = Outcome::new();
            err_of(orion_sim::validate::load_suite(&d.join("suite.toml")), &mut out);
            out
        },
    });
}

#[test]
fn checkpoints() {
    run(Target {
        corpus: "weights",
        files: &["small.safetensors", "bare.pth"],
        cases: 3000,
        seed: 12,
        load: |d| {
            let mut out = Outcome::new();
            for f in ["small.safetensors", "bare.pth"] {
                err_of(orion_sim::nn::read_state_dict(&d.join(f), None), &mut out);
                err_of(orion_sim::nn::read_state_dict(&d.join(f), Some("policy_model")), &mut out);
            }
            out
        },
    });
}
