//! PolicyNet parity with the reference outputs stored in the fixtures, for both checkpoint
//! formats and both attention formulations.

use std::sync::OnceLock;

mod nn_common;
use nn_common::fixtures;

use orion_sim::nn::{AttentionMode, PolicyNet, PolicyOutput};
use orion_sim::observe::Observation;
use serde::Deserialize;

#[derive(Deserialize)]
struct RefOutput {
    logp: Vec<f64>,
    termination_logit: f64,
    terminate: bool,
    option: u8,
    action_index: usize,
    next_node_index: usize,
}

#[derive(Deserialize)]
struct Fixture {
    #[serde(flatten)]
    obs: Observation,
    output: RefOutput,
}

fn cases() -> &'static Vec<(String, Fixture)> {
    static C: OnceLock<Vec<(String, Fixture)>> = OnceLock::new();
    C.get_or_init(|| {
        let mut v = Vec::new();
        for e in std::fs::read_dir(fixtures()).unwrap() {
            let p = e.unwrap().path();
            let name = p.file_name().unwrap().to_string_lossy().to_string();
            if name.contains("_agent") && name.ends_with(".json") {
                let f: Fixture = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
                v.push((name, f));
            }
        }
        v.sort_by(|a, b| a.0.cmp(&b.0));
        assert_eq!(
            v.len(),
            14,
            "expected 14 agent observation fixtures (3-agent img_0 steps 0 and 3, training img_1, 5-agent img_7)"
        );
        v
    })
}

fn pth() -> &'static PolicyNet {
    static N: OnceLock<PolicyNet> = OnceLock::new();
    N.get_or_init(|| PolicyNet::load(fixtures().join("policy_random_seed1155.pth")).unwrap())
}

fn safetensors() -> &'static PolicyNet {
    static N: OnceLock<PolicyNet> = OnceLock::new();
    N.get_or_init(|| PolicyNet::load(nn_common::policy_safetensors()).unwrap())
}

fn check(name: &str, out: &PolicyOutput, r: &RefOutput, masked: &[u8]) {
    assert_eq!(out.logp.len(), r.logp.len(), "{name}: logp length");
    let worst = out
        .logp
        .iter()
        .zip(&r.logp)
        .zip(masked)
        .filter(|(_, &m)| m == 0)
        .map(|((&a, &b), _)| (a as f64 - b).abs())
        .fold(0.0, f64::max);
    eprintln!(
        "{name}: max |logp - ref| {worst:.2e}, |logit - ref| {:.2e}",
        (out.termination_logit as f64 - r.termination_logit).abs()
    );
    for (i, (&a, &b)) in out.logp.iter().zip(&r.logp).enumerate() {
        if masked[i] != 0 {
            assert!(b <= -1e7, "{name}: reference masked slot {i} is {b}");
            assert!(a <= -1e7, "{name}: masked slot {i} is {a}, expected ≈ −1e8");
        } else {
            assert!((a as f64 - b).abs() <= 1e-4, "{name}: logp[{i}] = {a}, reference {b}");
        }
    }
    assert!(
        (out.termination_logit as f64 - r.termination_logit).abs() <= 1e-4,
        "{name}: termination logit {} vs {}",
        out.termination_logit,
        r.termination_logit
    );
    assert_eq!(out.terminate, r.terminate, "{name}: terminate");
    assert_eq!(out.option, r.option, "{name}: option");
    assert_eq!(out.action_index, r.action_index, "{name}: action_index");
    assert_eq!(out.next_node_index, r.next_node_index, "{name}: next_node_index");
}

#[test]
fn pth_matches_reference_outputs() {
    for (name, f) in cases() {
        check(name, &pth().forward(&f.obs), &f.output, &f.obs.edge_padding_mask);
    }
}

#[test]
fn safetensors_matches_reference_outputs() {
    for (name, f) in cases() {
        check(name, &safetensors().forward(&f.obs), &f.output, &f.obs.edge_padding_mask);
    }
}

#[test]
fn dense_attention_matches_reference_outputs() {
    let dense = pth().clone().with_mode(AttentionMode::Dense);
    // Two observations keep the dense path (n×n scores) cheap in the dev profile.
    for (name, f) in
        cases().iter().filter(|(n, _)| n.contains("step3_agent0") || n.contains("train_img_1_3agents_step0_agent2"))
    {
        check(name, &dense.forward(&f.obs), &f.output, &f.obs.edge_padding_mask);
    }
}

#[test]
fn forward_batch_equals_single_forwards() {
    let obs: Vec<&Observation> =
        cases().iter().filter(|(n, _)| n.starts_with("img_0_3agents_step3")).map(|(_, f)| &f.obs).collect();
    assert_eq!(obs.len(), 3);
    let batch = pth().forward_batch(&obs);
    for (o, b) in obs.iter().zip(&batch) {
        assert_eq!(&pth().forward(o), b, "batch and single forward differ");
    }
}

#[test]
fn policy_is_send_sync() {
    fn assert_send_sync<T: Send + Sync>() {}
    assert_send_sync::<PolicyNet>();
}

#[test]
fn inconsistent_observation_is_an_error_not_a_panic() {
    let mut obs = cases()[0].1.obs.clone();
    obs.current_index = obs.node_inputs.len();
    let e = pth().try_forward(&obs).unwrap_err().to_string();
    assert!(e.contains("current_index"), "{e}");
    let mut obs = cases()[0].1.obs.clone();
    obs.edge_padding_mask.pop();
    assert!(pth().try_forward(&obs).unwrap_err().to_string().contains("edge_padding_mask"));
    let mut obs = cases()[0].1.obs.clone();
    obs.navi_adj[3].push(100_000);
    assert!(pth().try_forward(&obs).unwrap_err().to_string().contains("navi_adj"));
}

#[test]
fn concurrent_forwards_from_several_threads_agree() {
    let net = pth();
    let obs: Vec<&Observation> = cases().iter().take(3).map(|(_, f)| &f.obs).collect();
    let expected: Vec<PolicyOutput> = obs.iter().map(|o| net.forward(o)).collect();
    std::thread::scope(|s| {
        let handles: Vec<_> = obs.iter().map(|o| s.spawn(move || net.forward(o))).collect();
        for (h, e) in handles.into_iter().zip(&expected) {
            assert_eq!(&h.join().unwrap(), e);
        }
    });
}
