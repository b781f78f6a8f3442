//! Observations of the graph-mode environment against the reference fixtures
//! (tests/data/orion-reference): the reset states, and step 3 of img_0 reached by
//! driving the episode with the ORION planner and the fixtures' seeded random weights; the
//! 5-agent reset of test map img_7 (maps_*_test_new_5), whose navigation guidepost of agent 4
//! depends on the reference's tie order between two equally distant beacons.

use orion_sim::episode::{ConflictRules, EpisodeConfig, GraphEpisode};
use orion_sim::map::{load_orion_pair, read_grey_png};
use orion_sim::observe::Observation;
use serde_json::Value;
use std::collections::HashMap;

mod nn_common;

fn fixture(name: &str) -> Value {
    let p = nn_common::fixtures().join(name);
    serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap()
}

fn episode_for(case: &Value) -> GraphEpisode {
    let maps = nn_common::orion_maps();
    let prior = maps.join(case["prior_map"].as_str().unwrap());
    let truth = maps.join(case["ground_truth_map"].as_str().unwrap());
    let n = case["n_agents"].as_u64().unwrap() as usize;
    let pair = load_orion_pair(&prior, &truth, n).unwrap();
    let cfg = EpisodeConfig { conflicts: ConflictRules::reference(), ..EpisodeConfig::default() };
    GraphEpisode::new(&pair, n, cfg).unwrap()
}

type Key = (i64, i64);
fn key(p: &[f64]) -> Key {
    ((p[0] * 10.0).round() as i64, (p[1] * 10.0).round() as i64)
}

/// Compares one observation; returns the mismatch messages. The guidepost columns (7, 8) are
/// compared like the others: the reference's tie order among equally distant beacons is emulated.
fn compare(ours: &Observation, refj: &Value) -> Vec<String> {
    let mut errs = Vec::new();
    let ref_nodes: Vec<Key> = refj["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| key(&serde_json::from_value::<Vec<f64>>(v.clone()).unwrap()))
        .collect();
    let our_nodes: Vec<Key> = ours.nodes.iter().map(|p| key(p)).collect();
    let mut a = ref_nodes.clone();
    a.sort();
    let mut b = our_nodes.clone();
    b.sort();
    if a != b {
        errs.push(format!("node sets differ: ref {} ours {}", a.len(), b.len()));
        return errs;
    }
    let our_idx: HashMap<Key, usize> = our_nodes.iter().enumerate().map(|(i, &k)| (k, i)).collect();
    let map_ref = |i: usize| our_idx[&ref_nodes[i]];
    let ni: Vec<Vec<f64>> = serde_json::from_value(refj["node_inputs"].clone()).unwrap();
    let nni: Vec<Vec<f64>> = serde_json::from_value(refj["navi_node_inputs"].clone()).unwrap();
    for (ri, (rf, rn)) in ni.iter().zip(&nni).enumerate() {
        let oi = map_ref(ri);
        for c in 0..9 {
            for (name, refv, ourv) in [
                ("node_inputs", rf[c], ours.node_inputs[oi][c]),
                ("navi_node_inputs", rn[c], ours.navi_node_inputs[oi][c]),
            ] {
                if (refv - ourv as f64).abs() > 1e-6 {
                    errs.push(format!("{name}[{:?}][{c}]: ref {refv} ours {ourv}", ref_nodes[ri]));
                }
            }
        }
    }
    for (field, ours_adj) in [("edge_adj", &ours.edge_adj), ("navi_adj", &ours.navi_adj)] {
        let r: Vec<Vec<usize>> = serde_json::from_value(refj[field].clone()).unwrap();
        for (ri, list) in r.iter().enumerate() {
            let mut want: Vec<Key> = list.iter().map(|&j| ref_nodes[j]).collect();
            want.sort();
            let mut got: Vec<Key> = ours_adj[map_ref(ri)].iter().map(|&j| our_nodes[j as usize]).collect();
            got.sort();
            if want != got {
                errs.push(format!("{field}[{:?}]: ref {want:?} ours {got:?}", ref_nodes[ri]));
            }
        }
    }
    let rc = refj["current_index"].as_u64().unwrap() as usize;
    if ref_nodes[rc] != our_nodes[ours.current_index] {
        errs.push("current_index differs".into());
    }
    let rce: Vec<Key> =
        refj["current_edge"].as_array().unwrap().iter().map(|j| ref_nodes[j.as_u64().unwrap() as usize]).collect();
    let oce: Vec<Key> = ours.current_edge.iter().map(|&j| our_nodes[j]).collect();
    let (mut s1, mut s2) = (rce.clone(), oce.clone());
    s1.sort();
    s2.sort();
    if s1 != s2 {
        errs.push(format!("current_edge: ref {rce:?} ours {oce:?}"));
    }
    let rpm: Vec<u8> = serde_json::from_value(refj["edge_padding_mask"].clone()).unwrap();
    let rpad: Vec<Key> = rce.iter().zip(&rpm).filter(|(_, &m)| m == 1).map(|(k, _)| *k).collect();
    let opad: Vec<Key> = oce.iter().zip(&ours.edge_padding_mask).filter(|(_, &m)| m == 1).map(|(k, _)| *k).collect();
    if rpad != opad {
        errs.push("edge_padding_mask differs".into());
    }
    errs
}

fn check_case(case: &str) {
    let maps_j = fixture(&format!("{case}_maps.json"));
    let a0 = fixture(&format!("{case}_agent0.json"));
    let mut ep = episode_for(&a0);
    let steps = a0["step"].as_u64().unwrap() as usize;
    if steps > 0 {
        let w = nn_common::policy_safetensors();
        let mut planner = orion_sim::planner::planner_by_name("orion", Some(&w)).unwrap();
        for _ in 0..steps {
            ep.step(planner.as_mut()).unwrap();
        }
    }
    // Maps cell for cell.
    let dir = nn_common::fixtures();
    for (png, grid) in [
        (format!("{case}_current.png"), &ep.belief.maps.current),
        (format!("{case}_combined.png"), &ep.belief.maps.combined),
    ] {
        let (w, h, px) = read_grey_png(&dir.join(&png)).unwrap();
        assert_eq!((w, h), (grid.width, grid.height), "{png} shape");
        let diff = px.iter().zip(&grid.data).filter(|(a, b)| a != b).count();
        assert_eq!(diff, 0, "{png}: {diff} cells differ");
    }
    assert_eq!(ep.belief.combined.len() as u64, maps_j["n_nodes"].as_u64().unwrap(), "combined node count");
    let mut all_errs = Vec::new();
    for agent in 0..a0["n_agents"].as_u64().unwrap() as usize {
        let refj = fixture(&format!("{case}_agent{agent}.json"));
        let ours = ep.observe(agent).obs;
        let errs = compare(&ours, &refj);
        all_errs.extend(errs.into_iter().map(|e| format!("agent {agent}: {e}")));
    }
    assert!(
        all_errs.is_empty(),
        "{} mismatches:\n{}",
        all_errs.len(),
        all_errs.iter().take(40).cloned().collect::<Vec<_>>().join("\n")
    );
}

#[test]
fn test_map_img_0_reset_matches_reference() {
    check_case("img_0_3agents_step0");
}

#[test]
fn training_map_img_1_reset_matches_reference() {
    check_case("train_img_1_3agents_step0");
}

#[test]
fn test_map_img_0_step3_matches_reference() {
    check_case("img_0_3agents_step3");
}

#[test]
fn test_map_img_7_5agents_reset_matches_reference() {
    check_case("img_7_5agents_step0");
}
