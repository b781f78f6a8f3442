//! The optimistic (freespace-assumption) baseline on a real ORION test pair whose true route
//! runs through space the prior believes blocked.

use orion_sim::episode::{EpisodeConfig, GraphEpisode};
use orion_sim::graph::{node_coords, NodeKey};
use orion_sim::map::load_orion_pair;
use orion_sim::planner::{GreedyPlanner, OptimisticPlanner, Planner};
mod nn_common;

use std::path::PathBuf;

fn maps() -> PathBuf {
    nn_common::orion_maps()
}

fn edge_len(a: NodeKey, b: NodeKey) -> f64 {
    let (p, q) = (node_coords(a), node_coords(b));
    ((p.0 - q.0).powi(2) + (p.1 - q.1).powi(2)).sqrt()
}

fn episode(map: &str, planner: &mut dyn Planner) -> (bool, GraphEpisode) {
    let d = maps();
    let pair = load_orion_pair(
        &d.join(format!("maps_priori_test_new_3/{map}.png")),
        &d.join(format!("maps_GT_test_new_3/{map}.png")),
        3,
    )
    .unwrap();
    let mut ep = GraphEpisode::new(&pair, 3, EpisodeConfig::default()).unwrap();
    while !ep.is_finished() {
        let before = ep.positions.clone();
        ep.step(planner).unwrap();
        // Every move is along a belief edge of at most 8√2 m (or a wait).
        for (a, b) in before.iter().zip(&ep.positions) {
            assert!(edge_len(*a, *b) <= 11.32, "jump {a:?} → {b:?}");
        }
    }
    (ep.finished_at.is_some(), ep)
}

/// On img_45 the belief-only greedy planner never finds the way (its route through the prior's
/// blocked space is never observed), while the freespace assumption explores it and every
/// agent arrives.
#[test]
fn optimistic_solves_a_pair_that_greedy_cannot() {
    let (greedy_ok, _) = episode("img_45", &mut GreedyPlanner);
    assert!(!greedy_ok, "greedy was expected to fail on img_45");
    let (ok, ep) = episode("img_45", &mut OptimisticPlanner);
    assert!(ok, "optimistic failed on img_45: positions {:?}", ep.positions);
    assert!(ep.done.iter().all(|&d| d));
}
