//! Graph-mode episode invariants: determinism, conflict rules, metrics definitions.

use orion_sim::episode::{ConflictRules, EpisodeConfig, GraphEpisode};
use orion_sim::graph::node_coords;
use orion_sim::map::load_orion_pair;
use orion_sim::planner::GreedyPlanner;
use std::path::PathBuf;

fn pair(i: usize) -> orion_sim::map::OrionPair {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("worlds/orion");
    load_orion_pair(
        &root.join(format!("maps_priori_test_new_3/img_{i}.png")),
        &root.join(format!("maps_GT_test_new_3/img_{i}.png")),
        3,
    )
    .unwrap()
}

#[test]
fn greedy_episode_is_deterministic_and_conflict_free() {
    let p = pair(1);
    let run = || {
        let mut ep = GraphEpisode::new(&p, 3, EpisodeConfig::default()).unwrap();
        let mut planner = GreedyPlanner;
        while !ep.is_finished() {
            let before = ep.positions.clone();
            ep.step(&mut planner).unwrap();
            // Vertex conflicts: no two unfinished agents share a node.
            for a in 0..3 {
                for b in a + 1..3 {
                    assert_ne!(ep.positions[a], ep.positions[b], "vertex conflict at step {}", ep.step_index);
                    // Swap conflicts are avoided by default.
                    assert!(
                        !(ep.positions[a] == before[b] && ep.positions[b] == before[a] && before[a] != before[b]),
                        "swap at step {}",
                        ep.step_index
                    );
                }
            }
            // Moves follow lattice edges of at most 8√2 m.
            for a in 0..3 {
                let (x0, y0) = node_coords(before[a]);
                let (x1, y1) = node_coords(ep.positions[a]);
                assert!(((x1 - x0).powi(2) + (y1 - y0).powi(2)).sqrt() <= 11.32);
            }
        }
        ep.result("greedy")
    };
    let r1 = run();
    let r2 = run();
    assert_eq!(serde_json::to_string(&r1).unwrap(), serde_json::to_string(&r2).unwrap());
    // Metric definitions.
    let sum: f64 = r1.dist.iter().sum();
    assert!((r1.mean_dist - sum / 3.0).abs() < 1e-9);
    assert_eq!(r1.max_dist, r1.dist.iter().cloned().fold(f64::MIN, f64::max));
    assert!(r1.trajectory.len() <= 129, "at most 128 steps plus the start");
    if r1.success {
        // Every agent ends on its target; steps is the 0-based index of the last step.
        assert_eq!(r1.trajectory.len(), r1.steps + 2);
    }
    // Travel distance equals the length of the recorded trajectory.
    for a in 0..3 {
        let len: f64 = r1
            .trajectory
            .windows(2)
            .map(|w| ((w[1][a][0] - w[0][a][0]).powi(2) + (w[1][a][1] - w[0][a][1]).powi(2)).sqrt())
            .sum();
        assert!((len - r1.dist[a]).abs() < 1e-9);
    }
}

#[test]
fn reference_conflict_rules_run() {
    let p = pair(2);
    let cfg = EpisodeConfig { conflicts: ConflictRules::reference(), max_steps: 20, ..Default::default() };
    let mut ep = GraphEpisode::new(&p, 3, cfg).unwrap();
    let r = ep.run(&mut GreedyPlanner).unwrap();
    assert!(r.trajectory.len() <= 21);
    assert!(r.explored_rate > 0.0 && r.explored_rate <= 1.0);
}
