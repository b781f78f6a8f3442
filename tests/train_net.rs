//! The trainable PolicyNet against the inference network, its gradients, and learning.

mod nn_common;
use nn_common::fixtures;

use orion_sim::nn::{read_state_dict, AttentionMode, PolicyNet};
use orion_sim::observe::Observation;
use orion_sim::train::{forward, imitation_loss, rows, Adam, Batch, Params, Sample};

fn observations() -> Vec<(String, Observation)> {
    let mut v = Vec::new();
    for e in std::fs::read_dir(fixtures()).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        if name.contains("_agent") && name.ends_with(".json") {
            let o: Observation = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
            v.push((name, o));
        }
    }
    v.sort_by(|a, b| a.0.cmp(&b.0));
    assert!(v.len() >= 9, "expected the fixture observations");
    v
}

fn fixture_params() -> Params {
    let path = nn_common::policy_safetensors();
    Params::from_state_dict(&read_state_dict(&path, None).unwrap(), &path).unwrap()
}

/// Same weights, same observations: the trainable forward (all fixtures in one batch) gives
/// the inference network's log-probabilities and termination logits.
#[test]
fn trainable_forward_equals_inference_forward() {
    let obs = observations();
    let params = fixture_params();
    let net = PolicyNet::load(nn_common::policy_safetensors()).unwrap();
    let dense = net.clone().with_mode(AttentionMode::Dense);
    let outs: Vec<_> = obs.iter().map(|(_, o)| net.forward(o)).collect();
    let douts: Vec<_> = obs.iter().map(|(_, o)| dense.forward(o)).collect();
    let refs: Vec<&Observation> = obs.iter().map(|(_, o)| o).collect();
    let options: Vec<u8> = outs.iter().map(|o| o.option).collect();
    let batch = Batch::new(&refs, &options, None).unwrap();
    let f = forward(&params, &batch).unwrap();
    let logp = rows(&f.logp, &batch.slot_counts).unwrap();
    let term = f.term_logit.flatten_all().unwrap().to_vec1::<f32>().unwrap();
    let (mut worst_sparse, mut worst_dense) = (0f32, 0f32);
    for (i, (name, o)) in obs.iter().enumerate() {
        for (k, (&a, (&b, &c))) in logp[i].iter().zip(outs[i].logp.iter().zip(&douts[i].logp)).enumerate() {
            if o.edge_padding_mask[k] != 0 {
                assert!(a < -1e7 && b < -1e7, "{name}: masked slot {k}: {a} vs {b}");
                continue;
            }
            worst_sparse = worst_sparse.max((a - b).abs());
            worst_dense = worst_dense.max((a - c).abs());
        }
        worst_sparse = worst_sparse.max((term[i] - outs[i].termination_logit).abs());
        worst_dense = worst_dense.max((term[i] - douts[i].termination_logit).abs());
    }
    println!("trainable vs inference: sparse {worst_sparse:.2e}, dense {worst_dense:.2e}");
    // The two inference formulations differ from each other by ~2e-5 end to end (float32
    // summation order over 14 attention layers); the trainable path sits within that noise.
    assert!(worst_sparse <= 5e-5, "trainable vs sparse inference: {worst_sparse:e}");
    assert!(worst_dense <= 5e-5, "trainable vs dense inference: {worst_dense:e}");
}

/// The trainable and the inference forwards are one function: with the same weights, both
/// evaluated in float64 — the inference network in the reference's dense formulation (n×n
/// scores, −1e8 fill, every UNKNOWN node its own key), the trainable one on CSR patterns with
/// masked keys excluded and identical nodes merged — give the same log-probabilities and
/// termination logits within 1e-5 on every fixture observation (measured about 1e-13). In
/// float32 each formulation carries its own summation-order noise (the test above, and
/// `both_float32_networks_are_within_float32_noise_of_the_exact_forward`); float64 takes that
/// noise away, so a difference in the formulas themselves would show here.
#[test]
fn trainable_forward_equals_inference_forward_in_float64() {
    let obs = observations();
    let params = fixture_params().to_f64().unwrap();
    let net = PolicyNet::load(nn_common::policy_safetensors()).unwrap().exact().unwrap();
    assert!(net.is_exact());
    let (mut worst, mut worst_term, mut scale) = (0f64, 0f64, 0f64);
    for (name, o) in &obs {
        let out = net.try_forward_wide(o).unwrap();
        let b = Batch::new(&[o], &[out.option], None).unwrap();
        let f = forward(&params, &b).unwrap();
        assert_eq!(f.logp.dtype(), candle_core::DType::F64, "trainable evaluated in double precision");
        let lp = f.logp.to_vec2::<f64>().unwrap();
        let t = f.term_logit.flatten_all().unwrap().to_vec1::<f64>().unwrap()[0];
        for k in 0..o.current_edge.len() {
            if o.edge_padding_mask[k] != 0 {
                assert!(lp[0][k] < -1e7 && out.logp[k] < -1e7, "{name}: masked slot {k}");
                continue;
            }
            worst = worst.max((lp[0][k] - out.logp[k]).abs());
            scale = scale.max(out.logp[k].abs());
        }
        worst_term = worst_term.max((t - out.termination_logit).abs());
    }
    println!("float64 trainable vs float64 inference: logp {worst:.2e} (|logp| up to {scale:.1}), termination {worst_term:.2e}");
    assert!(scale > 1.0, "log-probabilities spread (not all uniform)");
    assert!(worst <= 1e-5, "log-probabilities: {worst:e}");
    assert!(worst_term <= 1e-5, "termination logits: {worst_term:e}");
}

/// A batch is the same as its samples one by one (block-diagonal patterns).
#[test]
fn batching_does_not_mix_samples() {
    let obs = observations();
    let params = fixture_params();
    let refs: Vec<&Observation> = obs.iter().take(4).map(|(_, o)| o).collect();
    let opts = vec![0u8; refs.len()];
    let all = forward(&params, &Batch::new(&refs, &opts, None).unwrap()).unwrap();
    let all = all.logp.to_vec2::<f32>().unwrap();
    for (i, o) in refs.iter().enumerate() {
        let one = forward(&params, &Batch::new(&[o], &[0], None).unwrap()).unwrap();
        let one = one.logp.to_vec2::<f32>().unwrap();
        for (a, b) in all[i].iter().zip(&one[0]) {
            assert!((a - b).abs() <= 1e-5, "sample {i}: {a} vs {b}");
        }
    }
}

/// Every parameter that forward uses gets a gradient (fused no-backward ops would silently
/// drop some), and Adam on a tiny dataset drives the imitation loss down.
#[test]
fn imitation_loss_decreases_on_a_tiny_dataset() {
    let obs = observations();
    let params = Params::init(7).unwrap();
    let samples: Vec<Sample> = obs
        .iter()
        .take(3)
        .enumerate()
        .map(|(i, (_, o))| {
            let free: Vec<usize> = (0..o.current_edge.len()).filter(|&k| o.edge_padding_mask[k] == 0).collect();
            Sample { obs: o.clone(), action: free[i % free.len()], option: (i % 2) as u8 }
        })
        .collect();
    let refs: Vec<&Sample> = samples.iter().collect();
    let batch = Batch::from_samples(&refs).unwrap();
    let mut adam = Adam::new(1e-4, &params.vars).unwrap();
    let mut losses = Vec::new();
    for step in 0..12 {
        let f = forward(&params, &batch).unwrap();
        let (ce, bce) = imitation_loss(&f, &batch).unwrap();
        let loss = (&ce + &bce).unwrap();
        let grads = loss.backward().unwrap();
        if step == 0 {
            let missing: Vec<&String> = params
                .vars
                .iter()
                .filter(|(k, v)| !k.starts_with("option_selector") && grads.get(v.as_tensor()).is_none())
                .map(|(k, _)| k)
                .collect();
            assert!(missing.is_empty(), "parameters without a gradient: {missing:?}");
        }
        adam.step(&params.vars, &grads, Some(100.0)).unwrap();
        losses.push(loss.to_scalar::<f32>().unwrap());
    }
    println!("losses {losses:?}");
    // The optimiser state must not hold on to the backward graphs (that chains every step's
    // graph and grows memory without bound).
    for (k, (m, v)) in &adam.moments {
        assert!(!m.track_op() && !v.track_op(), "{k}: optimiser moments track their ops");
    }
    let last = *losses.last().unwrap();
    assert!(last < 0.3 * losses[0], "loss {} → {last}", losses[0]);
}

/// Against exact arithmetic: the trainable network evaluated in float64 (the same code on
/// f64 tensors) stands for the exact result. Both float32 networks, trainable and inference,
/// are within 2e-5 of it on every fixture observation, and no closer to each other than that
/// float32 noise allows (measured: inference 1.5e-5, trainable 1.5e-5, dense inference 3.7e-5).
#[test]
fn both_float32_networks_are_within_float32_noise_of_the_exact_forward() {
    let obs = observations();
    let params = fixture_params();
    let exact = params.to_f64().unwrap();
    let net = PolicyNet::load(nn_common::policy_safetensors()).unwrap();
    let (mut worst_inf, mut worst_train, mut worst_term) = (0f64, 0f64, 0f64);
    for (name, o) in &obs {
        let out = net.forward(o);
        let b = Batch::new(&[o], &[out.option], None).unwrap();
        let f64_fwd = forward(&exact, &b).unwrap();
        assert_eq!(f64_fwd.logp.dtype(), candle_core::DType::F64, "evaluated in double precision");
        let lp64 = f64_fwd.logp.to_vec2::<f64>().unwrap();
        let t64 = f64_fwd.term_logit.flatten_all().unwrap().to_vec1::<f64>().unwrap()[0];
        let f32_fwd = forward(&params, &b).unwrap();
        let lp32 = f32_fwd.logp.to_vec2::<f32>().unwrap();
        let t32 = f32_fwd.term_logit.flatten_all().unwrap().to_vec1::<f32>().unwrap()[0];
        for k in 0..o.current_edge.len() {
            if o.edge_padding_mask[k] != 0 {
                continue;
            }
            worst_inf = worst_inf.max((lp64[0][k] - out.logp[k] as f64).abs());
            worst_train = worst_train.max((lp64[0][k] - lp32[0][k] as f64).abs());
        }
        worst_term = worst_term.max((t64 - out.termination_logit as f64).abs()).max((t64 - t32 as f64).abs());
        assert!(lp64[0].iter().all(|v| v.is_finite()), "{name}");
    }
    println!("against float64: inference {worst_inf:.2e}, trainable {worst_train:.2e}, termination {worst_term:.2e}");
    assert!(worst_inf <= 2e-5 && worst_train <= 2e-5, "inference {worst_inf:e}, trainable {worst_train:e}");
    assert!(worst_term <= 2e-6, "termination {worst_term:e}");
}
