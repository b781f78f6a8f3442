//! The sparse (gathered) attention equals the dense −1e8-fill formulation.

use std::sync::OnceLock;

use candle_core::{Device, Tensor};
use orion_sim::nn::{sparse_attention, AttentionMode, Csr, PolicyNet, MASK_FILL};
use orion_sim::observe::Observation;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

mod nn_common;
use nn_common::fixtures;

#[allow(clippy::too_many_arguments)]
/// Dense reference: per head, scores = q·kᵀ·scale, masked → −1e8, softmax over all keys.
fn dense_reference(
    q: &[f32],
    k: &[f32],
    v: &[f32],
    mask: &[u8],
    nq: usize,
    nk: usize,
    heads: usize,
    scale: f32,
) -> Vec<f32> {
    let d = q.len() / nq;
    let hd = d / heads;
    let dev = Device::Cpu;
    let qh = Tensor::from_slice(q, (nq, heads, hd), &dev).unwrap().transpose(0, 1).unwrap().contiguous().unwrap();
    let kt = Tensor::from_slice(k, (nk, heads, hd), &dev).unwrap().permute((1, 2, 0)).unwrap().contiguous().unwrap();
    let vh = Tensor::from_slice(v, (nk, heads, hd), &dev).unwrap().transpose(0, 1).unwrap().contiguous().unwrap();
    let s = (qh.matmul(&kt).unwrap() * scale as f64).unwrap();
    let m =
        Tensor::from_slice(mask, (nq, nk), &dev).unwrap().unsqueeze(0).unwrap().broadcast_as((heads, nq, nk)).unwrap();
    let fill = Tensor::full(MASK_FILL, (heads, nq, nk), &dev).unwrap();
    let s = m.where_cond(&fill, &s).unwrap();
    let a = candle_nn::ops::softmax_last_dim(&s).unwrap();
    a.matmul(&vh).unwrap().transpose(0, 1).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap()
}

/// Exact reference in f64: masked scores → −1e8, softmax over all keys.
fn f64_reference(q: &[f32], k: &[f32], v: &[f32], lists: &[Vec<u32>], n: usize, heads: usize, scale: f64) -> Vec<f64> {
    let d = q.len() / n;
    let hd = d / heads;
    let mut out = vec![0f64; n * d];
    let mut s = vec![0f64; n];
    for i in 0..n {
        let allowed: std::collections::HashSet<u32> = lists[i].iter().copied().collect();
        for h in 0..heads {
            for j in 0..n {
                s[j] = if allowed.contains(&(j as u32)) {
                    (0..hd).map(|t| q[i * d + h * hd + t] as f64 * k[j * d + h * hd + t] as f64).sum::<f64>() * scale
                } else {
                    MASK_FILL as f64
                };
            }
            let m = s.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let z: f64 = s.iter().map(|x| (x - m).exp()).sum();
            for j in 0..n {
                let w = (s[j] - m).exp() / z;
                for t in 0..hd {
                    out[i * d + h * hd + t] += w * v[j * d + h * hd + t] as f64;
                }
            }
        }
    }
    out
}

fn max_diff(a: &[f32], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(&x, &y)| (x as f64 - y).abs()).fold(0.0, f64::max)
}

/// A graph shaped like a current-graph mask: lattice-like rows, fully masked (UNKNOWN) rows,
/// and a few long rows (target links).
fn random_graph(rng: &mut ChaCha8Rng, n: usize) -> Vec<Vec<u32>> {
    let mut lists = vec![Vec::new(); n];
    for (i, l) in lists.iter_mut().enumerate() {
        if i % 3 == 1 {
            continue; // fully masked row: must become uniform over all keys
        }
        let lo = i.saturating_sub(12);
        for j in lo..(i + 13).min(n) {
            if j == i || rng.random_range(0.0..1.0) < 0.6 {
                l.push(j as u32);
            }
        }
    }
    lists[5] = (0..n as u32).filter(|j| j % 2 == 0).collect();
    lists[n - 2] = (0..n as u32).filter(|j| j % 5 != 1).collect();
    lists
}

#[test]
fn sparse_kernel_equals_dense_on_random_graph_with_empty_rows() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (n, d, heads) = (650, 128, 8);
    let lists = random_graph(&mut rng, n);
    let adj = Csr::from_lists(&lists, n).unwrap();
    let mut r = |len: usize| (0..len).map(|_| rng.random_range(-3.0f32..3.0)).collect::<Vec<f32>>();
    let (q, k, v) = (r(n * d), r(n * d), r(n * d));
    let sparse = sparse_attention(&q, &k, &v, &adj, heads, 0.25);
    let generic = orion_sim::nn::sparse_generic(&q, &k, &v, &adj, heads, 0.25);
    assert_eq!(sparse, generic, "the specialised 8×16 kernel must equal the generic loop exactly");
    let dense = dense_reference(&q, &k, &v, &adj.dense_mask(), n, n, heads, 0.25);
    let exact = f64_reference(&q, &k, &v, &lists, n, heads, 0.25);
    let worst: f32 = sparse.iter().zip(&dense).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
    let (es, ed) = (max_diff(&sparse, &exact), max_diff(&dense, &exact));
    eprintln!("sparse vs dense {worst:.2e}; vs f64: sparse {es:.2e}, dense {ed:.2e}");
    assert!(worst <= 1e-5, "sparse vs dense max |diff| = {worst}");
    assert!(es <= 1e-5, "sparse vs f64 max |diff| = {es}");
    // the empty row 1 is the mean of v over all keys
    let mean0: f32 = (0..n).map(|j| v[j * d]).sum::<f32>() / n as f32;
    assert!((sparse[d] - mean0).abs() < 1e-4);
}

#[test]
/// End to end, the two formulations differ only by float32 summation order, amplified by 14
/// residual/LayerNorm layers (measured ≤ 5e-5 in logp, the same size as either one's
/// distance to the PyTorch reference), so the network-level check uses the parity tolerance.
fn sparse_and_dense_policy_agree() {
    static OBS: OnceLock<Observation> = OnceLock::new();
    let obs = OBS.get_or_init(|| {
        let p = fixtures().join("img_0_3agents_step3_agent1.json");
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    });
    let net = PolicyNet::load(nn_common::policy_safetensors()).unwrap();
    assert_eq!(net.mode(), AttentionMode::Sparse);
    let s = net.forward(obs);
    let d = net.with_mode(AttentionMode::Dense).forward(obs);
    assert!((s.termination_logit - d.termination_logit).abs() <= 1e-4);
    let mut worst = 0f32;
    for (i, (a, b)) in s.logp.iter().zip(&d.logp).enumerate() {
        if obs.edge_padding_mask[i] == 0 {
            worst = worst.max((a - b).abs());
        } else {
            assert!(*a <= -1e7 && *b <= -1e7);
        }
    }
    eprintln!("sparse vs dense policy: max |logp diff| {worst:.2e}");
    assert!(worst <= 1e-4, "sparse vs dense logp differ by {worst}");
    assert_eq!(s.action_index, d.action_index);
    assert_eq!(s.option, d.option);
}

#[test]
fn csr_rejects_out_of_range_indices() {
    let err = Csr::from_lists(&[vec![0, 3]], 2).unwrap_err();
    assert!(err.contains("node 3"), "{err}");
}

#[test]
fn full_attention_kernel_equals_dense_softmax() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (nq, nk, d, heads) = (37, 650, 128, 8);
    let mut r = |len: usize| (0..len).map(|_| rng.random_range(-3.0f32..3.0)).collect::<Vec<f32>>();
    let (q, k, v) = (r(nq * d), r(nk * d), r(nk * d));
    let fast = orion_sim::nn::full_attention(&q, &k, &v, nq, nk, heads, 0.25, None);
    let dense = dense_reference(&q, &k, &v, &vec![0u8; nq * nk], nq, nk, heads, 0.25);
    let worst: f32 = fast.iter().zip(&dense).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
    assert!(worst <= 1e-5, "full attention vs dense max |diff| = {worst}");
}

#[test]
fn fast_exp_is_accurate() {
    let mut worst = 0f64;
    let mut x = -87.0f32;
    while x < 88.0 {
        let a = orion_sim::nn::fast_exp(x) as f64;
        let b = (x as f64).exp();
        worst = worst.max(((a - b) / b).abs());
        x += 0.0137;
    }
    assert!(worst < 4e-7, "fast_exp max relative error {worst:e}");
    assert!(orion_sim::nn::fast_exp(-1e8) < 1e-37);
    assert_eq!(orion_sim::nn::fast_exp(0.0), 1.0);
}

#[test]
fn lane_reductions() {
    let v: Vec<f32> = (0..37).map(|i| (i as f32 - 20.0) * 0.5).collect();
    assert_eq!(orion_sim::nn::lane_max(&v), 8.0);
    assert!((orion_sim::nn::lane_sum(&v) - v.iter().sum::<f32>()).abs() < 1e-5);
}

/// Merging the isolated identical navi nodes changes nothing: the 6-layer current-graph
/// encoder on the merged rows equals the encoder on all rows, node by node, and the fusion
/// layer over the weighted merged memory equals the one over the full memory.
#[test]
fn compressed_navi_graph_is_exact() {
    use orion_sim::nn::{read_state_dict, CompressedGraph, DecoderLayer, Encoder, KeyMask, Linear};
    let obs: Observation =
        serde_json::from_str(&std::fs::read_to_string(fixtures().join("img_0_3agents_step3_agent2.json")).unwrap())
            .unwrap();
    let n = obs.node_inputs.len();
    let comp = CompressedGraph::build(&obs.navi_node_inputs, &obs.navi_adj);
    assert!(comp.rows() < n / 5, "expected most UNKNOWN nodes to merge: {} rows", comp.rows());
    assert_eq!(comp.counts.iter().sum::<f32>() as usize, n);
    let sd = read_state_dict(&nn_common::policy_safetensors(), None).unwrap();
    let lin = Linear::load(&sd, "initial_embedding").unwrap();
    let enc = Encoder::load(&sd, "update_graph_encoder", 6).unwrap();
    let dev = Device::Cpu;
    let feats = |rows: &[[f32; 9]]| {
        let v: Vec<f32> = rows.iter().flatten().copied().collect();
        lin.forward(&Tensor::from_vec(v, (rows.len(), 9), &dev).unwrap()).unwrap()
    };
    let full_csr = Csr::from_lists(&obs.navi_adj, n).unwrap();
    let full = enc.forward(&feats(&obs.navi_node_inputs), KeyMask::Sparse(&full_csr)).unwrap();
    let reps: Vec<[f32; 9]> = comp.reps.iter().map(|&i| obs.navi_node_inputs[i]).collect();
    let small = enc.forward(&feats(&reps), KeyMask::Sparse(&comp.adj)).unwrap();
    let full_v = full.to_vec2::<f32>().unwrap();
    let small_v = small.to_vec2::<f32>().unwrap();
    let mut worst = 0f32;
    for i in 0..n {
        for (a, b) in full_v[i].iter().zip(&small_v[comp.class_of[i] as usize]) {
            worst = worst.max((a - b).abs());
        }
    }
    assert!(worst <= 1e-5, "merged vs full encoder: max |diff| {worst}");

    let fuse = DecoderLayer::load(&sd, "feature_combine.layers.0").unwrap();
    let tgt = feats(&obs.node_inputs);
    let a = fuse.forward(&tgt, &full, KeyMask::All).unwrap();
    let b = fuse.forward(&tgt, &small, KeyMask::Weighted(&comp.counts)).unwrap();
    let d = (a - b).unwrap().abs().unwrap().flatten_all().unwrap().max(0).unwrap();
    let d = d.to_scalar::<f32>().unwrap();
    assert!(d <= 1e-5, "weighted vs full fusion: max |diff| {d}");
}

#[test]
fn compression_keeps_connected_and_distinct_rows() {
    use orion_sim::nn::CompressedGraph;
    let f = |x: f32| [x, 0., 0., 0., 0., 0., 0., 0., 0.];
    let feats = vec![f(1.0), f(0.0), f(0.0), f(2.0), f(0.0), f(1.0)];
    let lists = vec![vec![0, 5], vec![], vec![], vec![], vec![], vec![0, 5]];
    let c = CompressedGraph::build(&feats, &lists);
    // rows: node0, {1,2,4} merged, node3 (distinct features), node5
    assert_eq!(c.reps, vec![0, 1, 3, 5]);
    assert_eq!(c.class_of, vec![0, 1, 1, 2, 1, 3]);
    assert_eq!(c.counts, vec![1.0, 3.0, 1.0, 1.0]);
    assert_eq!(c.adj.row(0), &[0, 3]);
    assert!(c.adj.row(1).is_empty());
}
