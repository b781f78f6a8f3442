//! Solver core on small graphs: validator, failures, goal blocking, metric lattices, determinism.

use std::time::Duration;

use orion_sim::mapf::*;

const ALL: [Solver; 6] = [Solver::Astar, Solver::Sipp, Solver::Pp, Solver::Pibt, Solver::Eecbs, Solver::Lns2];

fn opts(solver: Solver) -> SolveOptions {
    SolveOptions { solver, time_limit: Some(Duration::from_secs(10)), ..SolveOptions::default() }
}

/// A path graph 0 - 1 - ... - (n-1).
fn line(n: usize) -> Graph {
    let edges: Vec<(usize, usize)> = (0..n - 1).map(|i| (i, i + 1)).collect();
    Graph::unit(n, &edges)
}

fn open_grid(h: usize, w: usize) -> Graph {
    Graph::grid4(h, w, |_, _| true)
}

#[test]
fn validator_catches_every_violation() {
    let g = line(4);
    let (s, t) = ([0, 3], [2, 1]);
    let ok = vec![vec![0, 1, 2], vec![3]];
    assert!(validate(&g, &s, &[2, 3], &ok, true).is_ok());
    let swap = vec![vec![0, 1, 2], vec![3, 2, 1]];
    assert!(matches!(validate(&g, &s, &t, &swap, true), Err(ValidationError::Swap { .. })));
    let vertex = vec![vec![0, 1, 2], vec![3, 3, 2]];
    assert!(matches!(validate(&g, &[0, 3], &[2, 2], &vertex, false), Err(ValidationError::Vertex { v: 2, t: 2, .. })));
    // Without goal blocking an agent that has left does not conflict.
    let gone = vec![vec![0, 1], vec![3, 2, 1]];
    assert!(validate(&g, &[0, 3], &[1, 1], &gone, false).is_ok());
    assert!(validate(&g, &[0, 3], &[1, 1], &gone, true).is_err());
    let jump = vec![vec![0, 2], vec![3]];
    assert!(matches!(validate(&g, &[0, 3], &[2, 3], &jump, true), Err(ValidationError::Move { .. })));
    let start = vec![vec![1, 2], vec![3]];
    assert!(matches!(validate(&g, &[0, 3], &[2, 3], &start, true), Err(ValidationError::Start { .. })));
    let goal = vec![vec![0, 1], vec![3]];
    assert!(matches!(validate(&g, &[0, 3], &[2, 3], &goal, true), Err(ValidationError::Goal { .. })));
    assert!(matches!(validate(&g, &[0, 3], &[2, 3], &[vec![0, 1, 2]], true), Err(ValidationError::PathCount { .. })));
}

#[test]
fn validator_costs_end_at_last_arrival() {
    let g = line(4);
    // Agent 0 reaches 2 at t=2, waits; agent 1 waits once then reaches... its goal is its start.
    let paths = vec![vec![0, 1, 2, 2, 2], vec![3]];
    let st = validate(&g, &[0, 3], &[2, 3], &paths, true).unwrap();
    assert_eq!(st.costs, vec![2, 0]);
    assert_eq!((st.soc, st.makespan), (2, 2));
    // Leaving the goal and coming back counts until the last arrival.
    let paths = vec![vec![0, 1, 2, 1, 2], vec![3]];
    let st = validate(&g, &[0, 3], &[2, 3], &paths, true).unwrap();
    assert_eq!((st.soc, st.makespan), (4, 4));
    // Goal blocking: agent 1 sitting at 3 blocks agent 0 from passing it.
    let paths = vec![vec![0, 1, 2, 3, 2], vec![3, 3]];
    assert!(validate(&g, &[0, 3], &[2, 3], &paths, true).is_err());
}

#[test]
fn every_solver_solves_a_crossing() {
    // Four agents crossing a 5x5 open grid: every solver must return a valid solution.
    let g = open_grid(5, 5);
    let id = |r, c| g.vertex_at_cell(r, c).unwrap();
    let starts = [id(0, 2), id(4, 2), id(2, 0), id(2, 4)];
    let goals = [id(4, 2), id(0, 2), id(2, 4), id(2, 0)];
    for solver in ALL {
        let sol = solve(&g, &starts, &goals, &opts(solver)).unwrap_or_else(|e| panic!("{solver:?}: {e}"));
        let st = validate(&g, &starts, &goals, &sol.paths, true).unwrap();
        assert_eq!(st.soc, sol.soc);
        assert_eq!(sol.lower_bound, 16);
        assert!(sol.soc >= 16, "{solver:?}");
    }
    let e = solve(&g, &starts, &goals, &opts(Solver::Eecbs)).unwrap();
    assert!(e.soc as f64 <= 1.2 * e.solver_lower_bound.unwrap() as f64);
}

#[test]
fn swap_in_a_corridor_fails_cleanly() {
    // Two agents swapping ends of a corridor: unsolvable. Nobody may hang or return paths.
    let g = line(3);
    let (starts, goals) = ([0, 2], [2, 0]);
    for solver in ALL {
        let o = SolveOptions { time_limit: Some(Duration::from_millis(300)), ..opts(solver) };
        match solve(&g, &starts, &goals, &o) {
            Err(MapfError::Failed { .. }) | Err(MapfError::TimeLimit { .. }) => {}
            other => panic!("{solver:?}: expected a failure, got {other:?}"),
        }
    }
}

#[test]
fn unreachable_goals_are_named() {
    // Two components: {0,1} and {2,3}.
    let g = Graph::unit(4, &[(0, 1), (2, 3)]);
    let e = solve(&g, &[0, 2], &[1, 0], &opts(Solver::Eecbs)).unwrap_err();
    assert_eq!(e, MapfError::Unreachable { agents: vec![1] });
    let e = solve(&g, &[0, 0], &[1, 1], &opts(Solver::Lns2)).unwrap_err();
    assert!(matches!(e, MapfError::InvalidInstance(_)));
    let e = solve(&g, &[0, 2], &[1, 1], &opts(Solver::Lns2)).unwrap_err();
    assert!(matches!(e, MapfError::InvalidInstance(_) | MapfError::Unreachable { .. }));
    let e = solve(&g, &[0, 9], &[1, 1], &opts(Solver::Lns2)).unwrap_err();
    assert!(matches!(e, MapfError::InvalidInstance(_)));
}

#[test]
fn goal_blocking_switch() {
    // Corridor 0-1-2: agent 0 goes 0 -> 1, agent 1 goes 2 -> 0 through 1.
    // With blocking, agent 0 sits on 1 forever: unsolvable. Without, it leaves at its goal.
    let g = line(3);
    let (starts, goals) = ([0, 2], [1, 0]);
    for solver in [Solver::Astar, Solver::Sipp, Solver::Eecbs, Solver::Lns2] {
        let free = SolveOptions { goal_blocking: false, ..opts(solver) };
        let sol = solve(&g, &starts, &goals, &free).unwrap_or_else(|e| panic!("{solver:?}: {e}"));
        assert!(validate(&g, &starts, &goals, &sol.paths, false).is_ok());
        assert!(validate(&g, &starts, &goals, &sol.paths, true).is_err(), "{solver:?} needs the switch");
        let blocked = SolveOptions { time_limit: Some(Duration::from_millis(300)), ..opts(solver) };
        assert!(solve(&g, &starts, &goals, &blocked).is_err(), "{solver:?}");
    }
}

/// A small ORION-style lattice: nodes every 4 m, edges to the 5x5 neighbourhood (24 offsets)
/// between free nodes (obstacles are removed nodes; no line-of-sight test in this fixture).
fn lattice(nx: usize, ny: usize, blocked: impl Fn(usize, usize) -> bool) -> (Graph, Vec<(usize, usize)>) {
    let mut ids = vec![usize::MAX; nx * ny];
    let mut cells = Vec::new();
    let mut pos = Vec::new();
    for y in 0..ny {
        for x in 0..nx {
            if !blocked(x, y) {
                ids[y * nx + x] = cells.len();
                cells.push((x, y));
                pos.push([4.0 * x as f64, 4.0 * y as f64]);
            }
        }
    }
    let mut edges = Vec::new();
    for (i, &(x, y)) in cells.iter().enumerate() {
        for dy in -2i64..=2 {
            for dx in -2i64..=2 {
                let (nx2, ny2) = (x as i64 + dx, y as i64 + dy);
                if (dx, dy) == (0, 0) || nx2 < 0 || ny2 < 0 || nx2 >= nx as i64 || ny2 >= ny as i64 {
                    continue;
                }
                let j = ids[ny2 as usize * nx + nx2 as usize];
                if j != usize::MAX && j > i {
                    edges.push((i, j));
                }
            }
        }
    }
    (Graph::metric(pos, &edges, None), cells)
}

#[test]
fn metric_lattice_costs_are_lengths() {
    let (g, cells) = lattice(8, 6, |x, y| x == 4 && y < 4);
    assert!(!g.is_unit());
    assert_eq!(g.wait_cost(), 4000, "waiting costs the shortest edge (4 m)");
    let find = |x, y| cells.iter().position(|&c| c == (x, y)).unwrap();
    // A diagonal 2x1 knight move is sqrt(8^2 + 4^2) m.
    assert_eq!(g.edge_cost(find(0, 0), find(2, 1)), Some(8944));
    let starts = [find(0, 0), find(7, 0), find(0, 5), find(7, 5)];
    let goals = [find(7, 1), find(0, 1), find(7, 4), find(0, 4)];
    for solver in ALL {
        let sol = solve(&g, &starts, &goals, &opts(solver)).unwrap_or_else(|e| panic!("{solver:?}: {e}"));
        let st = validate(&g, &starts, &goals, &sol.paths, true).unwrap();
        assert_eq!(st.soc, sol.soc);
        assert!(sol.soc >= sol.lower_bound);
        if solver == Solver::Eecbs {
            assert!(sol.soc as f64 <= 1.2 * sol.solver_lower_bound.unwrap() as f64);
        }
    }
    // The replanning wrapper executes the first waypoint of every path.
    let sol = solve(&g, &starts, &goals, &opts(Solver::Eecbs)).unwrap();
    let next = sol.next_vertices();
    for i in 0..starts.len() {
        assert!(next[i] == starts[i] || g.edge_cost(starts[i], next[i]).is_some());
    }
    // Single agent: metric shortest path equals Dijkstra distance.
    let sol = solve(&g, &starts[..1], &goals[..1], &opts(Solver::Astar)).unwrap();
    assert_eq!(sol.soc, g.distances_to(goals[0])[starts[0]]);
}

#[test]
fn seeded_solvers_are_deterministic() {
    let g = open_grid(6, 6);
    let starts: Vec<usize> = (0..6).map(|c| g.vertex_at_cell(0, c).unwrap()).collect();
    let goals: Vec<usize> = (0..6).map(|c| g.vertex_at_cell(5, 5 - c).unwrap()).collect();
    for solver in [Solver::Lns2, Solver::Pibt, Solver::Pp] {
        let a = solve(&g, &starts, &goals, &SolveOptions { seed: 7, ..opts(solver) }).unwrap();
        let b = solve(&g, &starts, &goals, &SolveOptions { seed: 7, ..opts(solver) }).unwrap();
        assert_eq!(a.paths, b.paths, "{solver:?}");
    }
}

#[test]
fn sipp_and_space_time_astar_agree_on_cost() {
    // Against the same reservations, both single-agent planners are optimal on unit graphs.
    let g = open_grid(7, 7);
    let mut table = PathTable::new(g.num_vertices(), 4, true);
    let id = |r, c| g.vertex_at_cell(r, c).unwrap();
    let wall: Vec<usize> = (0..7).map(|r| id(r, 3)).collect();
    table.insert(1, &wall); // sweeps down column 3, ends at (6,3)
    let col: Vec<usize> = (0..7).rev().map(|r| id(r, 4)).collect();
    table.insert(2, &col);
    let dl = Deadline::after(None);
    for (s, t) in [(id(3, 0), id(3, 6)), (id(0, 0), id(6, 6)), (id(6, 0), id(0, 5))] {
        let h = g.distances_to(t);
        let a = SpaceTimeAStar {
            graph: &g,
            h: &h,
            table: &table,
            agent: 0,
            constraints: None,
            avoid: Avoid::Hard,
            tie_avoid: None,
            deadline: &dl,
        }
        .search(s, t)
        .unwrap();
        let b = Sipp { graph: &g, h: &h, table: &table, agent: 0, deadline: &dl }.search(s, t).unwrap();
        assert_eq!(a.cost, b.cost, "{s} -> {t}");
        for p in [&a.path, &b.path] {
            let all = vec![p.clone(), table.path(1).to_vec(), table.path(2).to_vec()];
            let starts = [s, id(0, 3), id(6, 4)];
            let goals = [t, id(6, 3), id(0, 4)];
            validate(&g, &starts, &goals, &all, true).unwrap();
        }
    }
}

#[test]
fn per_step_replanning_reaches_goals_on_a_lattice() {
    // The partially-known-map deployment: plan, execute each agent's first waypoint, replan.
    let (g, cells) = lattice(9, 7, |x, y| (x == 3 || x == 5) && (1..6).contains(&y));
    let find = |x, y| cells.iter().position(|&c| c == (x, y)).unwrap();
    let goals = [find(8, 6), find(0, 0), find(8, 0), find(0, 6), find(4, 3)];
    for solver in [Solver::Eecbs, Solver::Lns2, Solver::Pibt] {
        let mut pos = vec![find(0, 0), find(8, 6), find(0, 6), find(8, 0), find(4, 0)];
        let mut steps = 0;
        while pos != goals {
            let sol = solve(&g, &pos, &goals, &opts(solver)).unwrap_or_else(|e| panic!("{solver:?} step {steps}: {e}"));
            let next = sol.next_vertices();
            // The executed step itself is conflict-free.
            let step: Vec<Vec<usize>> = pos.iter().zip(&next).map(|(&a, &b)| vec![a, b]).collect();
            validate(&g, &pos, &next, &step, true).unwrap();
            pos = next;
            steps += 1;
            assert!(steps < 40, "{solver:?} did not converge");
        }
    }
}
