//! MovingAI warehouse benchmark: lower bounds, EECBS and LNS2 against the reference costs.
//!
//! Data: `tests/data/movingai` (the map, scenarios 1–15, reference costs). Full sweeps over
//! scenarios 1–15 at k = 10, 50, 100 run by default; the k = 200 sweep for EECBS/LNS2 is
//! `#[ignore]`d: `cargo test --release --test mapf_movingai -- --ignored`.

use std::path::PathBuf;
use std::time::Duration;

use orion_sim::mapf::*;

fn data_dir() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/movingai"))
}

struct Reference {
    rows: Vec<std::collections::HashMap<String, String>>,
}

impl Reference {
    fn load() -> Self {
        let text = std::fs::read_to_string(data_dir().join("reference-costs.csv")).expect("reference-costs.csv");
        let mut lines = text.lines();
        let header: Vec<String> = lines.next().unwrap().split(',').map(str::to_string).collect();
        let rows = lines
            .filter(|l| !l.trim().is_empty())
            .map(|l| header.iter().cloned().zip(l.split(',').map(str::to_string)).collect())
            .collect();
        Reference { rows }
    }
    fn get(&self, scen: usize, col: &str) -> Option<u64> {
        let row = self.rows.iter().find(|r| r["scen"] == scen.to_string()).expect("scenario row");
        row.get(col).and_then(|v| v.trim().parse().ok())
    }
}

struct Bench {
    map: MovingAiMap,
    graph: Graph,
}

impl Bench {
    fn load() -> Self {
        let map = MovingAiMap::load(data_dir().join("warehouse-10-20-10-2-1.map")).expect("map");
        let graph = map.to_graph();
        Bench { map, graph }
    }
    fn instance(&self, scen: usize, k: usize) -> (Vec<usize>, Vec<usize>) {
        let s = Scenario::load(data_dir().join(format!("warehouse-10-20-10-2-1-random-{scen}.scen"))).expect("scen");
        s.instance(&self.map, &self.graph, k).expect("instance")
    }
    fn solve(&self, scen: usize, k: usize, solver: Solver) -> (Solution, Vec<usize>, Vec<usize>) {
        let (starts, goals) = self.instance(scen, k);
        let opts = SolveOptions { solver, time_limit: Some(Duration::from_secs(60)), ..SolveOptions::default() };
        let sol = solve(&self.graph, &starts, &goals, &opts).unwrap_or_else(|e| panic!("scen {scen} k {k}: {e}"));
        // Independent re-check (solve() validates too; this guards the returned numbers).
        let stats = validate(&self.graph, &starts, &goals, &sol.paths, true).expect("valid");
        assert_eq!(stats.soc, sol.soc);
        assert_eq!(stats.makespan, sol.makespan);
        (sol, starts, goals)
    }
}

const SCENS: std::ops::RangeInclusive<usize> = 1..=15;

#[test]
fn lower_bound_matches_reference() {
    let b = Bench::load();
    let r = Reference::load();
    for k in [10, 50, 100] {
        for s in SCENS {
            let (starts, goals) = b.instance(s, k);
            let inst = Instance::new(&b.graph, &starts, &goals, true).unwrap();
            assert_eq!(Some(inst.lower_bound()), r.get(s, &format!("k{k}_lb")), "scen {s} k {k}");
        }
    }
}

fn check_eecbs(k: usize) {
    let b = Bench::load();
    let r = Reference::load();
    for s in SCENS {
        let (sol, _, _) = b.solve(s, k, Solver::Eecbs);
        let lb = sol.solver_lower_bound.expect("EECBS reports its lower bound");
        assert!(lb >= sol.lower_bound, "scen {s} k {k}: EECBS bound {lb} below the BFS bound {}", sol.lower_bound);
        assert!(sol.soc as f64 <= 1.2 * lb as f64, "scen {s} k {k}: soc {} > 1.2 x {lb}", sol.soc);
        if let Some(opt) = r.get(s, &format!("k{k}_opt")) {
            assert!(sol.soc >= opt, "scen {s} k {k}: soc {} below the optimum {opt}", sol.soc);
            assert!(lb <= opt, "scen {s} k {k}: lower bound {lb} above the optimum {opt}");
            if k == 10 {
                assert_eq!(sol.soc, opt, "scen {s} k 10: EECBS should be optimal");
            }
        }
    }
}

#[test]
fn eecbs_k10_is_optimal() {
    check_eecbs(10);
}

#[test]
fn eecbs_k50_bounded() {
    check_eecbs(50);
}

#[test]
fn eecbs_k100_bounded() {
    check_eecbs(100);
}

fn check_lns2(k: usize) {
    let b = Bench::load();
    let r = Reference::load();
    let (mut ours, mut theirs) = (0.0, 0.0);
    for s in SCENS {
        let (sol, _, _) = b.solve(s, k, Solver::Lns2);
        let lb = r.get(s, &format!("k{k}_lb")).unwrap() as f64;
        ours += sol.soc as f64 / lb;
        theirs += r.get(s, &format!("k{k}_lns2")).unwrap() as f64 / lb;
        if let Some(opt) = r.get(s, &format!("k{k}_opt")) {
            assert!(sol.soc >= opt, "scen {s} k {k}: soc {} below the optimum {opt}", sol.soc);
        }
    }
    let n = SCENS.count() as f64;
    let (ours, theirs) = (ours / n, theirs / n);
    eprintln!("LNS2 k={k}: mean soc/lb {ours:.4}, reference {theirs:.4}");
    assert!((ours - theirs).abs() <= 0.02, "k {k}: mean soc/lb {ours:.4} vs reference {theirs:.4}");
}

#[test]
fn lns2_k10_matches_reference_distribution() {
    check_lns2(10);
}

#[test]
fn lns2_k50_matches_reference_distribution() {
    check_lns2(50);
}

#[test]
fn lns2_k100_matches_reference_distribution() {
    check_lns2(100);
}

#[test]
fn other_solvers_valid_at_k50() {
    let b = Bench::load();
    for s in [1, 7, 13] {
        for solver in [Solver::Astar, Solver::Sipp, Solver::Pp] {
            let (sol, _, _) = b.solve(s, 50, solver);
            assert!(sol.soc >= sol.lower_bound);
        }
        // PIBT is incomplete on this map: when it fails it must say so, not return bad paths.
        let (starts, goals) = b.instance(s, 50);
        let opts =
            SolveOptions { solver: Solver::Pibt, time_limit: Some(Duration::from_secs(20)), ..SolveOptions::default() };
        match solve(&b.graph, &starts, &goals, &opts) {
            Ok(sol) => assert!(validate(&b.graph, &starts, &goals, &sol.paths, true).is_ok()),
            Err(MapfError::Failed { .. }) | Err(MapfError::TimeLimit { .. }) => {}
            Err(e) => panic!("unexpected PIBT error {e}"),
        }
    }
}

/// EECBS and LNS2 on all 15 scenarios at k = 200 (about 6 s in release on 2 cores, longer in
/// the debug build), outside the default run. Run it with
/// `cargo test --release --test mapf_movingai -- --ignored`.
#[test]
#[ignore = "the k = 200 sweep: cargo test --release --test mapf_movingai -- --ignored"]
fn full_sweep_k200() {
    let b = Bench::load();
    for s in SCENS {
        for solver in [Solver::Eecbs, Solver::Lns2] {
            let (sol, _, _) = b.solve(s, 200, solver);
            if let Some(lb) = sol.solver_lower_bound {
                assert!(sol.soc as f64 <= 1.2 * lb as f64);
            }
        }
    }
}

#[test]
fn scenario_has_rows_for_scaling() {
    // The bench scales to k = 500 and 1000; the files must hold that many rows.
    let s = Scenario::load(data_dir().join("warehouse-10-20-10-2-1-random-1.scen")).unwrap();
    assert!(s.agents.len() >= 1000, "only {} rows", s.agents.len());
}

#[test]
fn sipps_matches_collision_first_space_time_astar() {
    // Both minimise (collisions, cost) against the same table; they must agree on both numbers,
    // here along a sequential soft planning pass (the LNS2 initial solution) at k = 150.
    use rand::seq::SliceRandom;
    use rand::SeedableRng;
    let b = Bench::load();
    let k = 150;
    for s in [2, 9] {
        let (st, go) = b.instance(s, k);
        let inst = Instance::new(&b.graph, &st, &go, true).unwrap();
        let dl = Deadline::after(None);
        for hard in [false, true] {
            let mut table = PathTable::new(b.graph.num_vertices(), k, true);
            let mut order: Vec<usize> = (0..k).collect();
            order.shuffle(&mut rand_chacha::ChaCha8Rng::seed_from_u64(s as u64));
            for &a in &order {
                let avoid = if hard { Avoid::Hard } else { Avoid::SoftFirst };
                let x = SpaceTimeAStar {
                    graph: &b.graph,
                    h: &inst.h[a],
                    table: &table,
                    agent: a,
                    constraints: None,
                    avoid,
                    tie_avoid: None,
                    deadline: &dl,
                }
                .search(st[a], go[a]);
                let y = Sipps { graph: &b.graph, h: &inst.h[a], table: &table, agent: a, hard, deadline: &dl }
                    .search(st[a], go[a]);
                match (x, y) {
                    (Ok(x), Ok(y)) => {
                        assert_eq!((x.collisions, x.cost), (y.collisions, y.cost), "scen {s} agent {a} hard {hard}");
                        let mut c = Vec::new();
                        table.conflicts_of(a, &y.path, &mut c);
                        assert_eq!(c.len(), y.collisions, "reported collisions are real");
                        table.insert(a, &y.path);
                    }
                    (Err(_), Err(_)) => {}
                    (x, y) => panic!("scen {s} agent {a}: A* {:?} vs SIPPS {:?}", x.map(|p| p.cost), y.map(|p| p.cost)),
                }
            }
        }
    }
}

#[test]
fn lns2_anytime_improves_without_breaking_validity() {
    let b = Bench::load();
    let (starts, goals) = b.instance(4, 50);
    let first =
        solve(&b.graph, &starts, &goals, &SolveOptions { solver: Solver::Lns2, ..SolveOptions::default() }).unwrap();
    let opts = SolveOptions {
        solver: Solver::Lns2,
        anytime: true,
        time_limit: Some(Duration::from_millis(1500)),
        ..SolveOptions::default()
    };
    let better = solve(&b.graph, &starts, &goals, &opts).unwrap();
    validate(&b.graph, &starts, &goals, &better.paths, true).unwrap();
    eprintln!("LNS2 anytime: first {} -> {} (lb {})", first.soc, better.soc, first.lower_bound);
    assert!(better.soc < first.soc, "1.5 s of improvement should lower the cost ({} vs {})", better.soc, first.soc);
    assert!(better.soc >= Reference::load().get(4, "k50_opt").unwrap());
}

#[test]
fn time_limits_are_honoured() {
    // A short limit on a hard instance: a clear TimeLimit (or a solution), well within bounds.
    let b = Bench::load();
    let (starts, goals) = b.instance(3, 400);
    for solver in [Solver::Eecbs, Solver::Lns2, Solver::Pp, Solver::Pibt] {
        let opts = SolveOptions { solver, time_limit: Some(Duration::from_millis(200)), ..SolveOptions::default() };
        let t0 = std::time::Instant::now();
        let r = solve(&b.graph, &starts, &goals, &opts);
        let wall = t0.elapsed();
        match r {
            Ok(sol) => assert!(validate(&b.graph, &starts, &goals, &sol.paths, true).is_ok()),
            Err(MapfError::TimeLimit { .. }) | Err(MapfError::Failed { .. }) => {}
            Err(e) => panic!("{solver:?}: {e}"),
        }
        // Generous: the dev profile on a loaded CI machine, plus heuristic set-up and validation.
        assert!(wall < Duration::from_secs(5), "{solver:?} took {wall:?} with a 200 ms limit");
    }
}
