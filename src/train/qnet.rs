//! The trainable QNet: the same parameters (names, shapes) and computation as the inference
//! critic `nn::QNet`, batched over critic states like the trainable policy (one
//! block-diagonal graph), split into the encoder (shared by both options) and the head.

use std::sync::Arc;

use candle_core::{Device, Result, Tensor};

use super::critic::CriticState;
use super::csr_attn::AttnPattern;
use super::net::{decoder_layer, encoder_layer, linear, Params, SLOTS};
use crate::nn::{QNet, ENCODER_LAYERS};
use crate::observe::FEATURE_DIM;

/// A batch of critic states laid out for the trainable QNet.
pub struct QBatch {
    pub size: usize,
    x: Tensor,
    enc: Arc<AttnPattern>,
    dec: Arc<AttnPattern>,
    agents: Arc<AttnPattern>,
    cur: Tensor,
    tok_now: Tensor,
    tok_next: Tensor,
    slots: Tensor,
}

impl QBatch {
    pub fn new(states: &[&CriticState]) -> Result<QBatch> {
        let dev = Device::Cpu;
        let n_tot: usize = states.iter().map(|s| s.node_inputs.len()).sum();
        let t_tot: usize = states.iter().map(|s| s.agent_indices.len()).sum();
        let mut x: Vec<f32> = Vec::with_capacity(n_tot * FEATURE_DIM);
        let mut enc = AttnPattern::new(n_tot);
        let mut dec = AttnPattern::new(n_tot);
        let mut agents = AttnPattern::new(t_tot);
        let (mut cur, mut now, mut next, mut slots): (Vec<u32>, Vec<u32>, Vec<u32>, Vec<u32>) = Default::default();
        let (mut no, mut to) = (0u32, 0u32);
        for (b, s) in states.iter().enumerate() {
            let n = s.node_inputs.len();
            let t = s.agent_indices.len();
            if n == 0 || s.adj.len() != n || s.slots.len() != SLOTS || t == 0 || s.next_indices.len() != t {
                candle_core::bail!(
                    "critic state {b}: {n} nodes, {} adjacency rows, {} slots, {t} agents",
                    s.adj.len(),
                    s.slots.len()
                );
            }
            let bad = |v: usize| v >= n;
            if bad(s.current_index)
                || s.slots.iter().any(|&v| bad(v))
                || s.agent_indices.iter().chain(&s.next_indices).any(|&v| bad(v))
                || s.adj.iter().flatten().any(|&v| bad(v as usize))
            {
                candle_core::bail!("critic state {b}: an index is out of range (n = {n})");
            }
            x.extend(s.node_inputs.iter().flatten());
            for l in &s.adj {
                if l.is_empty() {
                    enc.push_row((0..n as u32).map(|j| (no + j, 0.0)), false);
                } else {
                    enc.push_row(l.iter().map(|&j| (no + j, 0.0)), true);
                }
            }
            dec.push_row((0..n as u32).map(|j| (no + j, 0.0)), true);
            let others: Vec<u32> = (0..t as u32).filter(|&j| s.agent_indices[j as usize] != s.current_index).collect();
            if others.is_empty() {
                agents.push_row((0..t as u32).map(|j| (to + j, 0.0)), false);
            } else {
                agents.push_row(others.iter().map(|&j| (to + j, 0.0)), true);
            }
            cur.push(no + s.current_index as u32);
            now.extend(s.agent_indices.iter().map(|&v| no + v as u32));
            next.extend(s.next_indices.iter().map(|&v| no + v as u32));
            slots.extend(s.slots.iter().map(|&v| no + v as u32));
            no += n as u32;
            to += t as u32;
        }
        let b = states.len();
        Ok(QBatch {
            size: b,
            x: Tensor::from_vec(x, (n_tot, FEATURE_DIM), &dev)?,
            enc: Arc::new(enc),
            dec: Arc::new(dec),
            agents: Arc::new(agents),
            cur: Tensor::from_vec(cur, b, &dev)?,
            tok_now: Tensor::from_vec(now, t_tot, &dev)?,
            tok_next: Tensor::from_vec(next, t_tot, &dev)?,
            slots: Tensor::from_vec(slots, b * SLOTS, &dev)?,
        })
    }
}

/// A fresh QNet parameter set (the inference critic's layout).
pub fn qnet_init(seed: u64) -> Result<Params> {
    Params::init_specs(seed, &QNet::specs())
}

/// The encoder: node embeddings H over the ground-truth graph.
pub fn q_encode(p: &Params, b: &QBatch) -> Result<Tensor> {
    let mut h = linear(p, "initial_embedding", &b.x)?;
    for i in 0..ENCODER_LAYERS {
        h = encoder_layer(p, &format!("update_graph_encoder.layers.{i}"), &h, &b.enc)?;
    }
    Ok(h)
}

/// The head: (B, 25) Q values per slot with `options[b]` as the held option.
pub fn q_head(p: &Params, b: &QBatch, h: &Tensor, options: &[u8]) -> Result<Tensor> {
    let dev = Device::Cpu;
    let opt = Tensor::from_vec(options.iter().map(|&o| o as u32).collect::<Vec<_>>(), b.size, &dev)?;
    let c = (h.index_select(&b.cur, 0)? + p.get("option_embedding.weight")?.index_select(&opt, 0)?)?;
    let ctx = decoder_layer(p, "decoder.layers.0", &c, h, &b.dec)?;
    let tokens = Tensor::cat(&[h.index_select(&b.tok_now, 0)?, h.index_select(&b.tok_next, 0)?], 1)?;
    let tokens = linear(p, "all_agent_embedding", &tokens)?;
    let a = decoder_layer(p, "agent_decoder.layers.0", &c, &tokens, &b.agents)?;
    let head = Tensor::cat(&[&c, &ctx, &a], 1)?;
    let width = head.dim(1)?;
    let head =
        head.unsqueeze(1)?.broadcast_as((b.size, SLOTS, width))?.contiguous()?.reshape((b.size * SLOTS, width))?;
    let q_in = Tensor::cat(&[&head, &h.index_select(&b.slots, 0)?], 1)?;
    linear(p, "q_values_layer", &q_in)?.reshape((b.size, SLOTS))
}
