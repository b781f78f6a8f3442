//! QNet: strict loading of `q_net1_model` and a forward on a synthetic critic input.

use orion_sim::nn::{AttentionMode, NnError, QNet, QNetInput};
use orion_sim::observe::Observation;

mod nn_common;
use nn_common::fixtures;

/// A critic input built from a real observation's graph (the combined graph stands in for
/// the ground-truth graph), with the reference's 25 padded neighbour slots.
fn input() -> QNetInput {
    let p = fixtures().join("train_img_1_3agents_step0_agent0.json");
    let obs: Observation = serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
    let mut current_edge = obs.current_edge.clone();
    current_edge.resize(25, 0);
    let others: Vec<usize> = [100, 200].into();
    QNetInput {
        node_inputs: obs.node_inputs.clone(),
        adj: obs.edge_adj.clone(),
        current_index: obs.current_index,
        current_edge,
        prev_option: 1,
        agent_indices: vec![obs.current_index, others[0], others[1]],
        next_indices: vec![obs.current_edge[1], others[0] + 1, others[1] + 1],
    }
}

#[test]
fn qnet_forward_shapes_and_determinism() {
    let q = QNet::load(fixtures().join("policy_random_seed1155.pth"), "q_net1_model").unwrap();
    let inp = input();
    let a = q.forward(&inp).unwrap();
    assert_eq!(a.len(), 25);
    assert!(a.iter().all(|v| v.is_finite()));
    // padded slots (index 0) repeat the value of the node-0 slot
    assert_eq!(a[24], a[23]);
    assert_eq!(q.forward(&inp).unwrap(), a, "deterministic");
    // the agent tokens matter: moving a teammate changes the values
    let mut moved = inp.clone();
    moved.next_indices[1] += 1;
    assert_ne!(q.forward(&moved).unwrap(), a);
    let dense = q.clone().with_mode(AttentionMode::Dense).forward(&inp).unwrap();
    for (x, y) in a.iter().zip(&dense) {
        assert!((x - y).abs() <= 1e-4, "sparse {x} vs dense {y}");
    }
    let q2 = QNet::load(fixtures().join("policy_random_seed1155.pth"), "q_net2_model").unwrap();
    assert_ne!(q2.forward(&inp).unwrap(), a, "the two critics have different weights");
}

#[test]
fn own_token_is_masked_in_the_agent_decoder() {
    let q = QNet::load(fixtures().join("policy_random_seed1155.pth"), "q_net1_model").unwrap();
    let inp = input();
    let a = q.forward(&inp).unwrap();
    let mut own = inp.clone();
    own.next_indices[0] = inp.current_edge[2];
    assert_eq!(q.forward(&own).unwrap(), a, "the agent's own token must not be attended");
    // a single agent masks its only token: uniform fallback, still finite
    let mut alone = inp.clone();
    alone.agent_indices.truncate(1);
    alone.next_indices.truncate(1);
    assert!(q.forward(&alone).unwrap().iter().all(|v| v.is_finite()));
}

#[test]
fn qnet_rejects_inconsistent_input() {
    let q = QNet::load(fixtures().join("policy_random_seed1155.pth"), "q_net1_model").unwrap();
    let mut inp = input();
    inp.next_indices.push(3);
    assert!(matches!(q.forward(&inp), Err(NnError::InvalidInput(m)) if m.contains("next_indices")));
    let mut inp = input();
    inp.current_edge[0] = 10_000;
    assert!(matches!(q.forward(&inp), Err(NnError::InvalidInput(m)) if m.contains("current_edge")));
}
