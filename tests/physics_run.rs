//! Physics-mode runs end to end: LiDAR → evidence mapping → shared belief → planner → tracker.

use orion_sim::episode::PhysicsEpisode;
use orion_sim::map::codes;
use orion_sim::planner::GreedyPlanner;
use orion_sim::scenario::Scenario;
use std::path::Path;

/// `f` on a pool of `threads` threads.
fn on_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(f)
}

/// `warehouse_10robots` cut to `secs`, with or without `flow`, on a pool of `threads`: the
/// result as JSON, the scans mapped and the final current map.
fn ten_robots_on(threads: usize, secs: f64, flow: bool) -> (String, usize, Vec<u8>) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/warehouse_10robots.toml");
    on_threads(threads, || {
        let mut loaded = Scenario::load_all(&path).unwrap();
        loaded.scenario.time_limit = secs;
        loaded.scenario.flow = flow;
        let mut ep = PhysicsEpisode::new(loaded).unwrap();
        let r = ep.run(&mut GreedyPlanner, |_| Ok(())).unwrap();
        (serde_json::to_string(&r).unwrap(), ep.mapped_scans, ep.belief.maps.current.data.clone())
    })
}

fn run(seed: u64, secs: f64) -> (String, PhysicsEpisode) {
    run_with(seed, secs, false)
}

fn run_with(seed: u64, secs: f64, exact: bool) -> (String, PhysicsEpisode) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/office_rehearsal.toml");
    let mut loaded = Scenario::load_all(&path).unwrap();
    loaded.scenario.time_limit = secs;
    loaded.scenario.seed = seed;
    let mut ep = PhysicsEpisode::new(loaded).unwrap();
    if exact {
        for r in &mut ep.robots {
            r.lidar.noise = orion_sim::sensor::LidarNoise::none();
        }
    }
    let r = ep.run(&mut GreedyPlanner, |_| Ok(())).unwrap();
    (serde_json::to_string(&r).unwrap(), ep)
}

#[test]
fn same_seed_same_run_other_seed_other_noise() {
    let (a, ep) = run(7, 30.0);
    let (b, _) = run(7, 30.0);
    assert_eq!(a, b, "a rerun with the same seed must give identical metrics");
    let (c, _) = run(8, 30.0);
    assert_ne!(a, c, "another seed draws other LiDAR noise");
    // The robots mapped something, and moved.
    assert!(ep.belief.maps.current.count(codes::FREE) > 1000);
    let r: serde_json::Value = serde_json::from_str(&a).unwrap();
    assert!(r["robots"][0]["odometry_distance"].as_f64().unwrap() > 1.0);
    assert!(r["robots"][0]["decisions"].as_u64().unwrap() >= 1);
}

#[test]
fn noise_free_scan_mapping_matches_the_world_where_observed() {
    let (_, ep) = run_with(7, 20.0, true);
    let m = &ep.belief.maps;
    let truth = m.privileged_truth();
    let (mut agree, mut observed) = (0usize, 0usize);
    for (i, &c) in m.current.data.iter().enumerate() {
        if c == codes::UNKNOWN {
            continue;
        }
        observed += 1;
        // The truth grid is the rasterised world at the same resolution; allow the one-cell
        // boundary band where a wall's face cell may fall on either side.
        let (w, h) = (m.width() as i64, m.height() as i64);
        let (col, row) = (i as i64 % w, i as i64 / w);
        let near = (-1..=1).any(|dc| {
            (-1..=1).any(|dr| {
                let (cc, rr) = (col + dc, row + dr);
                cc >= 0 && rr >= 0 && cc < w && rr < h && truth.data[(rr * w + cc) as usize] == c
            })
        });
        if near {
            agree += 1;
        } else if std::env::var("DIAG").is_ok() {
            eprintln!("cell ({col},{row}) current {c} truth {}", truth.data[i]);
        }
    }
    assert!(observed > 500, "observed {observed} cells");
    let ratio = agree as f64 / observed as f64;
    assert!(ratio > 0.99, "only {:.3} of {observed} observed cells agree with the world", ratio);
}

#[test]
fn recording_a_run_twice_gives_identical_files() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/office_rehearsal.toml");
    let base = std::env::temp_dir().join(format!("orion_sim_rec_twice_{}", std::process::id()));
    let mut bytes = Vec::new();
    for k in 0..2 {
        let dir = base.join(k.to_string());
        std::fs::create_dir_all(&dir).unwrap();
        let mut loaded = Scenario::load_all(&path).unwrap();
        loaded.scenario.time_limit = 10.0;
        let mut ep = PhysicsEpisode::new(loaded).unwrap();
        let file = dir.join("run.mcap");
        let mut rec = orion_sim::record::PhysicsRecorder::create(&file, &ep, "office".into()).unwrap();
        ep.run(&mut GreedyPlanner, |v| rec.record(v)).unwrap();
        rec.finish().unwrap();
        bytes.push(std::fs::read(&file).unwrap());
    }
    assert!(bytes[0].len() > 100_000);
    assert!(bytes[0] == bytes[1], "two recordings of the same run differ");
    let _ = std::fs::remove_dir_all(&base);
}

/// Runs a shipped scenario to the end with the greedy planner.
fn run_scenario(file: &str) -> orion_sim::episode::PhysicsResult {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios").join(file);
    let mut ep = PhysicsEpisode::new(Scenario::load_all(&path).unwrap()).unwrap();
    ep.run(&mut GreedyPlanner, |_| Ok(())).unwrap()
}

#[test]
fn shipped_warehouse_scenario_reaches_every_target_without_contact() {
    let r = run_scenario("warehouse_3robots.toml");
    for rb in &r.robots {
        assert!(rb.success, "{} did not arrive: {:?}", rb.name, r.contacts);
        assert_eq!(rb.shelf_contacts, 0, "{}: {:?}", rb.name, r.contacts);
        assert_eq!(rb.robot_contacts, 0, "{}: {:?}", rb.name, r.contacts);
        assert!(rb.min_clearance > 0.2, "{} came within {} m", rb.name, rb.min_clearance);
    }
    assert!(r.contacts.is_empty());
    // Three robots cross 60-100 m of warehouse at up to 2 m/s.
    let makespan = r.makespan.unwrap();
    assert!(makespan > 30.0 && makespan < 120.0, "makespan {makespan}");
}

#[test]
fn ten_robots_share_the_aisles_without_contact() {
    let r = run_scenario("warehouse_10robots.toml");
    assert!(r.success, "{:?}", r.robots.iter().map(|b| (b.name.clone(), b.success)).collect::<Vec<_>>());
    assert!(r.contacts.is_empty(), "{:?}", r.contacts);
}

/// Sweeps and scan conversion run in parallel over robots: a ten-robot run gives the same
/// result, bit for bit, on pools of one, two and three threads.
#[test]
fn physics_runs_are_identical_at_any_thread_count() {
    let once = |threads: usize| ten_robots_on(threads, 12.0, false);
    let one = once(1);
    assert!(one.1 > 100, "the robots mapped their scans ({})", one.1);
    for threads in [2, 3] {
        let other = once(threads);
        assert_eq!(one.0, other.0, "result on {threads} threads");
        assert!(one.1 == other.1 && one.2 == other.2, "map on {threads} threads");
    }
}

/// Team-level traffic (`flow`): every PIBT step grants each robot its own node or a lane
/// neighbour, never one node to two robots, never a swap, never a node a robot on the move
/// holds, and leaves robots on the move with the node they head for; random still/moving teams on the lane lattice of the shipped
/// warehouse's belief. The lattice holds two lanes in the 4 m aisles.
#[test]
fn flow_steps_grant_distinct_adjacent_nodes_without_swaps() {
    use orion_sim::episode::{flow_step, lane_pos, FlowAgent, FlowGraph};
    use rand::{RngExt, SeedableRng};
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/warehouse_10robots.toml");
    let ep = PhysicsEpisode::new(Scenario::load_all(&path).unwrap()).unwrap();
    let mut flow = FlowGraph::lanes(&ep.belief.maps, ep.belief.combined.clearance());
    let nodes = flow.nodes().to_vec();
    // The aisle centred on y = 24 between the shelf blocks holds lanes at y = 23 and y = 25
    // (lane rows j = 11, 12), not on the shelves' rows beside it (y = 21, 27).
    let lane = |x: f64, y: f64| nodes.iter().any(|&k| lane_pos(k) == (x, y));
    assert!(lane(33.0, 23.0) && lane(33.0, 25.0), "two lanes in the aisle");
    assert!(!lane(33.0, 21.0) && !lane(33.0, 27.0), "no lane on the shelves");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let mut moved = 0;
    for trial in 0..40 {
        let k = 5 + trial * 5;
        let mut free = nodes.clone();
        let mut agents = Vec::new();
        for _ in 0..k {
            let j = rng.random_range(0..free.len());
            let node = free.swap_remove(j);
            let still = rng.random_range(0.0..1.0) < 0.7;
            let heading = if still {
                node
            } else {
                let n: Vec<_> = flow.neighbours(node).into_iter().filter(|n| free.contains(n)).collect();
                if n.is_empty() {
                    node
                } else {
                    let h = n[rng.random_range(0..n.len())];
                    free.retain(|&f| f != h);
                    h
                }
            };
            let target = nodes[rng.random_range(0..nodes.len())];
            // Some robots on the move keep others off nodes around them (a robot between its
            // target's node and the target).
            let holds = if !still && heading == node && rng.random_range(0.0..1.0) < 0.5 {
                flow.neighbours(node)
            } else {
                Vec::new()
            };
            agents.push(FlowAgent { node, heading, still, target, priority: rng.random_range(0.0..10.0), holds });
        }
        let next = flow_step(&mut flow, &agents);
        let mut seen = std::collections::HashSet::new();
        for (i, a) in agents.iter().enumerate() {
            assert!(seen.insert(next[i]), "trial {trial}: node {:?} granted twice", next[i]);
            if a.still {
                if next[i] != a.node {
                    assert!(flow.neighbours(a.node).contains(&next[i]), "trial {trial}: {:?} → {:?}", a.node, next[i]);
                    let held = agents.iter().any(|b| b.holds.contains(&next[i]));
                    assert!(!held, "trial {trial}: robot {i} granted {:?}, which a robot holds", next[i]);
                    moved += 1;
                }
            } else {
                assert_eq!(next[i], a.heading, "trial {trial}: robot {i} on the move keeps its heading");
            }
            for (j, b) in agents.iter().enumerate() {
                assert!(!(i != j && next[i] == b.node && next[j] == a.node), "trial {trial}: {i} and {j} swap");
            }
        }
    }
    assert!(moved > 100, "still robots moved towards their targets ({moved})");
}

/// Under `flow`, results stay identical at any thread count, and robots arrive.
#[test]
fn flow_runs_are_identical_at_any_thread_count() {
    let once = |threads: usize| ten_robots_on(threads, 30.0, true).0;
    let one = once(1);
    assert_eq!(one, once(2), "flow result on 2 threads");
    let r: serde_json::Value = serde_json::from_str(&one).unwrap();
    assert!(r["contacts"].as_array().unwrap().is_empty(), "no contacts: {}", r["contacts"]);
    // The lane moves drove the team: every robot left its dock.
    for robot in r["robots"].as_array().unwrap() {
        assert!(robot["odometry_distance"].as_f64().unwrap() > 10.0, "{robot}");
    }
}

/// The lane lattice fits aisles off the 4 m lattice: in a generated rack warehouse whose
/// picking aisles (3.2 m wide) are centred at all sorts of offsets, including ones no lane
/// cell centre fits (a centre 1 m from every odd coordinate), every aisle holds a lane along
/// its length, its nodes inside the aisle with the clearance all round.
#[test]
fn flow_lanes_fit_aisles_off_the_lattice() {
    use orion_sim::episode::FlowGraph;
    use orion_sim::world::generate::{aisle_centres, command_line, warehouse_layout, warehouse_toml, WarehouseParams};
    let dir = std::env::temp_dir().join(format!("orion_flow_lanes_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let odd_gap = |c: f64| ((c - 1.0) / 2.0 - ((c - 1.0) / 2.0).round()).abs() * 2.0;
    let mut off = 0;
    for dock_depth in [5.0, 5.5, 6.0, 6.5] {
        let p = WarehouseParams {
            width: 60.0,
            height: 40.0,
            dock_depth,
            moved: 0,
            added: 0,
            removed: 0,
            ..Default::default()
        };
        let layout = warehouse_layout(&p).unwrap();
        let file = dir.join(format!("w{dock_depth}.toml"));
        std::fs::write(&file, warehouse_toml(&layout, &command_line(&layout.params, "w.toml"))).unwrap();
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/rack_warehouse_4robots.toml");
        let mut loaded = Scenario::load_all(&path).unwrap();
        loaded.world = orion_sim::world::load_world(&file).unwrap();
        loaded.scenario.robots.truncate(1);
        loaded.models.truncate(1);
        loaded.scenario.robots[0].start = orion_sim::world::Pose2::new(3.0, 2.0, 0.0);
        loaded.scenario.robots[0].target = Some((3.0, 3.0));
        let ep = PhysicsEpisode::new(loaded).unwrap();
        let lanes = FlowGraph::lanes(&ep.belief.maps, ep.belief.combined.clearance());
        let length = layout.run_length;
        for c in aisle_centres(&layout) {
            off += (odd_gap(c) > 0.9) as usize;
            let inside: Vec<_> = lanes
                .nodes()
                .iter()
                .filter_map(|&k| lanes.pos(k))
                .filter(|q| {
                    (q.1 - c).abs() <= 1.6 - 0.7 && q.0 > layout.run_spans[0][0] && q.0 < layout.run_spans[0][1]
                })
                .collect();
            assert!(
                inside.len() as f64 >= length / 2.0 - 2.0,
                "dock depth {dock_depth}: aisle at y = {c} holds {} lane nodes along its first {length} m run",
                inside.len()
            );
        }
    }
    assert!(off > 0, "no aisle centred where no lane cell's centre fits");
    std::fs::remove_dir_all(&dir).ok();
}
