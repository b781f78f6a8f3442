//! Dense fleets under team-level traffic (`flow`): 100 robots in the shipped 70 m × 60 m
//! warehouse, started and sent to free lattice points as `orion-sim bench loop --robots 100`
//! places them, must all arrive within the scenario's 300 s with no contact. Minutes in a debug
//! build, so left out of the default run; `.ci/run` runs it as
//! `cargo test --release --test crowd_flow -- --ignored`.

use orion_sim::cli::bench_loop::scenario_with;
use orion_sim::episode::PhysicsEpisode;
use orion_sim::planner::GreedyPlanner;
use orion_sim::scenario::Scenario;
use std::path::Path;

fn crowd(seed: u64) -> orion_sim::episode::PhysicsResult {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/warehouse_10robots.toml");
    let base = Scenario::load_all(&path).unwrap();
    let loaded = scenario_with(&base, 100, seed, false).unwrap();
    assert_eq!(loaded.scenario.robots.len(), 100);
    let mut ep = PhysicsEpisode::new(loaded).unwrap();
    ep.check_flow_size().unwrap();
    ep.set_flow(true);
    ep.run(&mut GreedyPlanner, |_| Ok(())).unwrap()
}

#[test]
#[ignore = "minutes in a debug build; .ci/run runs it in release"]
fn a_hundred_robots_all_arrive_without_contact() {
    for seed in [1, 2] {
        let r = crowd(seed);
        let arrived = r.robots.iter().filter(|r| r.success).count();
        assert_eq!(arrived, 100, "seed {seed}: {arrived} of 100 arrived");
        assert!(r.contacts.is_empty(), "seed {seed}: contacts {:?}", r.contacts);
        let makespan = r.makespan.expect("all arrived");
        assert!(makespan < 300.0, "seed {seed}: makespan {makespan}");
    }
}
