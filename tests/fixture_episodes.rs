//! Full test episodes of the reference driven by the seeded random policy
//! (tests/data/orion-reference/episode_img_*_3agents.json): per-step positions of every
//! agent identical, every decision's termination logit within 1e-4 and option equal, final
//! metrics equal within 1e-6; and the first five steps of the 5-agent test map img_7
//! (trajectory_img_7_5agents_steps0-5.json).
//!
//! The default suite replays img_0 and the 5-agent trajectory; the other episodes (img_1–4,
//! img_6, img_7) are ignored by default because each is 384 network forwards (about a minute in
//! release): `.ci/run` replays them with
//! `cargo test --release --test fixture_episodes -- --ignored`.

use orion_sim::episode::{ConflictRules, EpisodeConfig, GraphEpisode};
use orion_sim::map::{load_orion_pair, OrionPair};
use orion_sim::planner::planner_by_name;
use serde_json::Value;

mod nn_common;

fn fixture(name: &str) -> Value {
    let f = nn_common::fixtures().join(name);
    serde_json::from_str(&std::fs::read_to_string(&f).unwrap()).unwrap()
}

fn pair_of(refj: &Value) -> OrionPair {
    let maps = nn_common::orion_maps();
    load_orion_pair(
        &maps.join(refj["prior_map"].as_str().unwrap()),
        &maps.join(refj["ground_truth_map"].as_str().unwrap()),
        refj["n_agents"].as_u64().unwrap() as usize,
    )
    .unwrap()
}

fn replay(m: usize) {
    let refj = fixture(&format!("episode_img_{m}_3agents.json"));
    let pair = pair_of(&refj);
    let w = nn_common::policy_safetensors();
    let mut planner = planner_by_name("orion", Some(&w)).unwrap();
    let cfg = EpisodeConfig { conflicts: ConflictRules::reference(), ..EpisodeConfig::default() };
    let mut ep = GraphEpisode::new(&pair, 3, cfg).unwrap();
    let r = ep.run(planner.as_mut()).unwrap();
    let positions: Vec<Vec<[f64; 2]>> = serde_json::from_value(refj["positions"].clone()).unwrap();
    assert_eq!(r.trajectory.len(), positions.len(), "img_{m}: number of recorded positions");
    for (k, (ours, theirs)) in r.trajectory.iter().zip(&positions).enumerate() {
        assert_eq!(ours, theirs, "img_{m}: positions after {k} steps");
    }
    let met = &refj["metrics"];
    for (name, ours) in [
        ("max_dist", r.max_dist),
        ("mean_dist", r.mean_dist),
        ("min_dist", r.min_dist),
        ("explored_rate", r.explored_rate),
    ] {
        let want = met[name].as_f64().unwrap();
        assert!((ours - want).abs() < 1e-6, "img_{m}: {name} ours {ours} reference {want}");
    }
    assert_eq!(r.steps as u64, met["total_step"].as_u64().unwrap(), "img_{m}: total_step");
    assert_eq!(r.success, met["success"].as_bool().unwrap(), "img_{m}: success");
    // The options and termination logits of every decision. Ties between equally distant
    // guidepost beacons are broken in the reference's set order (emulated), so every
    // observation, not only every move, has to agree.
    let steps = refj["steps"].as_array().unwrap();
    for (k, rec) in ep.records.iter().enumerate() {
        let Some(dec) = steps[k].get("decisions").and_then(|d| d.as_object()) else {
            continue;
        };
        for (a, d) in dec {
            let a: usize = a.parse().unwrap();
            let want = d["termination_logit"].as_f64().unwrap();
            let got = rec.termination_logit[a].expect("network decision") as f64;
            assert!((got - want).abs() < 1e-4, "img_{m} step {k} agent {a}: termination logit {got} vs {want}");
            assert_eq!(rec.option[a] as u64, d["option"].as_u64().unwrap(), "img_{m} step {k} agent {a}: option");
        }
    }
}

#[test]
fn episode_img_0_is_reproduced() {
    replay(0);
}

#[test]
#[ignore = "heavy: run in release with --ignored (.ci/run does)"]
fn episode_img_1_is_reproduced() {
    replay(1);
}

#[test]
#[ignore = "heavy: run in release with --ignored (.ci/run does)"]
fn episode_img_2_is_reproduced() {
    replay(2);
}

#[test]
#[ignore = "heavy: run in release with --ignored (.ci/run does)"]
fn episode_img_3_is_reproduced() {
    replay(3);
}

#[test]
#[ignore = "heavy: run in release with --ignored (.ci/run does)"]
fn episode_img_4_is_reproduced() {
    replay(4);
}

#[test]
#[ignore = "heavy: run in release with --ignored (.ci/run does)"]
fn episode_img_6_is_reproduced() {
    // The step-3 decision of agent 1 hinges on which of two beacons at equal optimistic
    // distance the guidepost search settles first (the reference's set order).
    replay(6);
}

#[test]
#[ignore = "heavy: run in release with --ignored (.ci/run does)"]
fn episode_img_7_is_reproduced() {
    // Agent 0's navigation guidepost at step 11 hinges on the same kind of tie.
    replay(7);
}

/// The first five steps of the 5-agent test map img_7 (trajectory_img_7_5agents_steps0-5.json):
/// positions, requests after conflict resolution, execution order, node count, explored rate,
/// travelled distance and every network decision (logit, option, logp, action).
#[test]
fn trajectory_img_7_5agents_is_reproduced() {
    let refj = fixture("trajectory_img_7_5agents_steps0-5.json");
    let pair = pair_of(&refj);
    let n = refj["n_agents"].as_u64().unwrap() as usize;
    let w = nn_common::policy_safetensors();
    let mut planner = planner_by_name("orion", Some(&w)).unwrap();
    let cfg = EpisodeConfig { conflicts: ConflictRules::reference(), ..EpisodeConfig::default() };
    let mut ep = GraphEpisode::new(&pair, n, cfg).unwrap();
    let positions: Vec<Vec<[f64; 2]>> = serde_json::from_value(refj["positions"].clone()).unwrap();
    let steps = refj["steps"].as_array().unwrap();
    let executed = refj["n_steps_executed"].as_u64().unwrap() as usize;
    assert_eq!(positions.len(), executed + 1);
    for k in 0..=executed {
        let s = &steps[k];
        assert_eq!(ep.position_coords(), positions[k], "positions after {k} steps");
        assert_eq!(ep.belief.combined.len() as u64, s["n_nodes"].as_u64().unwrap(), "step {k}: n_nodes");
        let er = s["explored_rate"].as_f64().unwrap();
        assert!((ep.explored_rate - er).abs() < 1e-9, "step {k}: explored rate {} vs {er}", ep.explored_rate);
        let td: Vec<f64> = serde_json::from_value(s["travel_dist"].clone()).unwrap();
        for (a, (&ours, want)) in ep.travel.iter().zip(&td).enumerate() {
            assert!((ours - want).abs() < 1e-9, "step {k} agent {a}: travel {ours} vs {want}");
        }
        if k == executed {
            break;
        }
        ep.step(planner.as_mut()).unwrap();
        let rec = ep.records.last().unwrap();
        let resolved: Vec<[f64; 2]> = serde_json::from_value(s["conflict_resolution"]["resolved"].clone()).unwrap();
        assert_eq!(rec.resolved, resolved, "step {k}: resolved requests");
        let order: Vec<usize> = serde_json::from_value(s["execution_order"].clone()).unwrap();
        assert_eq!(rec.execution_order, order, "step {k}: execution order");
        for (a, d) in s["decisions"].as_object().unwrap() {
            let a: usize = a.parse().unwrap();
            let want = d["termination_logit"].as_f64().unwrap();
            let got = rec.termination_logit[a].expect("network decision") as f64;
            assert!((got - want).abs() < 1e-4, "step {k} agent {a}: termination logit {got} vs {want}");
            assert_eq!(rec.option[a] as u64, d["option"].as_u64().unwrap(), "step {k} agent {a}: option");
            let logp: Vec<f64> = serde_json::from_value(d["logp"].clone()).unwrap();
            let ours = rec.logp[a].as_ref().expect("logp");
            assert_eq!(ours.len(), logp.len(), "step {k} agent {a}: number of neighbour slots");
            for (i, (&o, &r)) in ours.iter().zip(&logp).enumerate() {
                let ok = if r < -1e7 { (o as f64) < -1e7 } else { (o as f64 - r).abs() < 1e-4 };
                assert!(ok, "step {k} agent {a}: logp[{i}] {o} vs {r}");
            }
        }
    }
}
