//! Full test episodes of the reference driven by the seeded random policy
//! (../shared/fixtures/orion-reference/episode_img_*_3agents.json): per-step positions of every
//! agent identical, final metrics equal within 1e-6.
//!
//! The default suite replays img_0; the other four are ignored by default because each is 384
//! network forwards (about a minute in release): `.ci/run` replays them with
//! `cargo test --release --test fixture_episodes -- --ignored`.

use orion_sim::episode::{ConflictRules, EpisodeConfig, GraphEpisode};
use orion_sim::graph::TieBreak;
use orion_sim::map::load_orion_pair;
use orion_sim::nn::PolicyNet;
use orion_sim::planner::planner_by_name;
use serde_json::Value;
use std::path::PathBuf;

fn shared() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared")
}

fn replay(m: usize) {
    let f = shared().join(format!("fixtures/orion-reference/episode_img_{m}_3agents.json"));
    let refj: Value = serde_json::from_str(&std::fs::read_to_string(&f).unwrap()).unwrap();
    let maps = shared().join("data/orion-maps");
    let pair = load_orion_pair(
        &maps.join(refj["prior_map"].as_str().unwrap()),
        &maps.join(refj["ground_truth_map"].as_str().unwrap()),
        3,
    )
    .unwrap();
    let w = shared().join("fixtures/orion-reference/policy_random_seed1155.safetensors");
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
    // The options and termination logits of every decision. The reference breaks ties between
    // equal-distance guidepost candidates by Python set order, which is not reproduced; a
    // logit that differs must be explained by that: with the opposite tie order at that step
    // the observation gives the reference's logit.
    let steps = refj["steps"].as_array().unwrap();
    let mut ties = Vec::new();
    for (k, rec) in ep.records.iter().enumerate() {
        let Some(dec) = steps[k].get("decisions").and_then(|d| d.as_object()) else {
            continue;
        };
        for (a, d) in dec {
            let a: usize = a.parse().unwrap();
            let want = d["termination_logit"].as_f64().unwrap();
            let got = rec.termination_logit[a].expect("network decision") as f64;
            if (got - want).abs() >= 1e-4 {
                ties.push((k, a, want));
            }
            assert_eq!(rec.option[a] as u64, d["option"].as_u64().unwrap(), "img_{m} step {k} agent {a}: option");
        }
    }
    let net = PolicyNet::load(&w).unwrap();
    for &(k, a, want) in &ties {
        let mut ep2 = GraphEpisode::new(&pair, 3, cfg).unwrap();
        for _ in 0..k {
            ep2.step(planner.as_mut()).unwrap();
        }
        ep2.belief.ties = TieBreak::ReverseNodeOrder;
        let got = net.forward(&ep2.observe(a).obs).termination_logit as f64;
        assert!(
            (got - want).abs() < 1e-4,
            "img_{m} step {k} agent {a}: logit {want} is not explained by a guidepost tie ({got})"
        );
    }
    println!("img_{m}: decisions whose observation differs only by a guidepost tie-break: {ties:?}");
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
