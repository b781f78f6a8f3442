//! The trainable PolicyNet: the same parameters (names, shapes) and the same computation as
//! the inference network in `nn::policy`, built from differentiable candle ops and
//! [`super::csr_attn`], over a batch of observations at once.
//!
//! A batch is one block-diagonal graph: the samples' nodes are stacked and every attention
//! pattern only lists keys of the query's own sample, so a batch of B is exactly B separate
//! forwards (tested), with B× larger GEMMs.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

use candle_core::{DType, Device, Result, Tensor, Var, D};
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, StandardNormal};

use super::csr_attn::{csr_attention, AttnPattern};
use crate::error::{InputError, InputResult};
use crate::nn::{CompressedGraph, PolicyNet, StateDict, TensorSpec, EMBED, ENCODER_LAYERS, HEADS, MASK_FILL};
use crate::observe::{Observation, FEATURE_DIM};

/// Pointer slots per sample (the reference's K_SIZE: 24 neighbours plus the node itself).
pub const SLOTS: usize = 25;

/// Every tensor of the PolicyNet state_dict, including the unused option-selector head.
pub fn policy_specs() -> Vec<TensorSpec> {
    let mut s = PolicyNet::specs();
    s.push(TensorSpec::new("option_selector.0.weight", &[64, EMBED]));
    s.push(TensorSpec::new("option_selector.0.bias", &[64]));
    s.push(TensorSpec::new("option_selector.2.weight", &[2, 64]));
    s.push(TensorSpec::new("option_selector.2.bias", &[2]));
    s
}

/// Named trainable parameters (sorted by name, so iteration order is fixed).
#[derive(Clone, Debug)]
pub struct Params {
    pub vars: BTreeMap<String, Var>,
}

impl Params {
    /// Fresh parameters, drawn from a seeded stream: U(±1/√fan_in) for linear weights and
    /// U(±1/√last_dim) for attention matrices (PyTorch's and the reference's bounds), with the
    /// last matrix of every residual branch (attention `w_out`, `feedForward.2`) scaled by
    /// 1/√12; biases 0; option embeddings N(0, 0.02²); LayerNorm 1 and 0.
    ///
    /// Why not PyTorch's defaults (random biases, N(0, 1) embeddings): they give every node's
    /// embedding a large common part, the pointer's keys are then nearly parallel, and the
    /// first Adam steps push all 10·tanh scores into saturation together, a uniform policy
    /// with zero gradient from which training never recovers (seen at lr 1e-5 to 1e-3).
    pub fn init(seed: u64) -> Result<Params> {
        Params::init_specs(seed, &policy_specs())
    }

    /// Fresh parameters of any layout (the critic's too), with [`Params::init`]'s rules.
    pub fn init_specs(seed: u64, specs: &[TensorSpec]) -> Result<Params> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut vars = BTreeMap::new();
        for spec in specs {
            let n: usize = spec.shape.iter().product();
            let name = &spec.name;
            let data: Vec<f32> = if name.contains("normalizer.weight") {
                vec![1.0; n]
            } else if name.contains("normalizer.bias") {
                vec![0.0; n]
            } else if name.starts_with("option_embedding") {
                (0..n)
                    .map(|_| {
                        let z: f32 = StandardNormal.sample(&mut rng);
                        z * 0.02
                    })
                    .collect()
            } else {
                let bound = if name.ends_with(".bias") {
                    0.0
                } else if name.ends_with(".weight") {
                    1.0 / (spec.shape[1] as f32).sqrt()
                } else {
                    1.0 / (*spec.shape.last().unwrap() as f32).sqrt()
                };
                // Residual branches end small (1/√(2·layers)), so that the stream's
                // node-independent part does not swamp the differences between nodes.
                let residual_out = name.ends_with("w_out") || name.ends_with("feedForward.2.weight");
                let bound = if residual_out { bound / (2.0 * ENCODER_LAYERS as f32).sqrt() } else { bound };
                if bound == 0.0 {
                    vec![0.0; n]
                } else {
                    (0..n).map(|_| rng.random_range(-bound..bound)).collect()
                }
            };
            let t = Tensor::from_vec(data, spec.shape.as_slice(), &Device::Cpu)?;
            vars.insert(name.clone(), Var::from_tensor(&t)?);
        }
        Ok(Params { vars })
    }

    /// Parameters from a state_dict (checked against the full layout first).
    pub fn from_state_dict(sd: &StateDict, path: &Path) -> InputResult<Params> {
        Params::from_state_dict_specs(
            sd,
            path,
            &policy_specs(),
            "PolicyNet(9,128) state_dict with the option_selector head",
        )
    }

    /// Parameters of the layout `specs` (`what` names it in errors).
    pub fn from_state_dict_specs(sd: &StateDict, path: &Path, specs: &[TensorSpec], what: &str) -> InputResult<Params> {
        sd.check(specs, &[]).map_err(|m| InputError::new(path, format!("not a {what}: {m}")))?;
        let mut vars = BTreeMap::new();
        for spec in specs.iter().cloned() {
            let t = sd
                .f32(&spec.name)
                .and_then(|t| t.copy())
                .and_then(|t| Var::from_tensor(&t))
                .map_err(|e| InputError::new(path, format!("tensor {}: {e}", spec.name)))?;
            vars.insert(spec.name, t);
        }
        Ok(Params { vars })
    }

    /// A deep copy of the current values as a state_dict (for the inference network).
    pub fn state_dict(&self) -> Result<StateDict> {
        let mut tensors = std::collections::HashMap::new();
        for (k, v) in &self.vars {
            tensors.insert(k.clone(), v.as_tensor().copy()?);
        }
        Ok(StateDict { tensors, entry: None, format: crate::nn::CheckpointFormat::Safetensors })
    }

    /// The inference network with the current values.
    pub fn inference_net(&self) -> Result<PolicyNet> {
        let sd = self.state_dict()?;
        PolicyNet::from_state_dict(&sd, Path::new("<training parameters>"))
            .map_err(|e| candle_core::Error::Msg(e.to_string()))
    }

    pub(crate) fn get(&self, name: &str) -> Result<&Tensor> {
        self.vars
            .get(name)
            .map(|v| v.as_tensor())
            .ok_or_else(|| candle_core::Error::Msg(format!("parameter {name} missing")))
    }

    /// Writes every parameter as a checkpoint entry `{prefix}.<name>`.
    pub fn export(&self, prefix: &str, t: &mut std::collections::HashMap<String, Tensor>) -> Result<()> {
        for (k, v) in &self.vars {
            t.insert(format!("{prefix}.{k}"), v.as_tensor().copy()?);
        }
        Ok(())
    }

    /// Copies of every parameter in float64: the same network evaluated in double precision.
    pub fn to_f64(&self) -> Result<Params> {
        let mut vars = BTreeMap::new();
        for (k, v) in &self.vars {
            vars.insert(k.clone(), Var::from_tensor(&v.as_tensor().to_dtype(DType::F64)?)?);
        }
        Ok(Params { vars })
    }

    /// Independent copies of every parameter.
    pub fn deep_copy(&self) -> Result<Params> {
        let mut vars = BTreeMap::new();
        for (k, v) in &self.vars {
            vars.insert(k.clone(), Var::from_tensor(&v.as_tensor().copy()?)?);
        }
        Ok(Params { vars })
    }

    /// Moves every parameter towards `other`'s: `self ← decay·self + (1 − decay)·other`.
    pub fn blend(&self, other: &Params, decay: f64) -> Result<()> {
        for (k, v) in &self.vars {
            let o = other.get(k)?;
            v.set(&((v.as_tensor().detach() * decay)? + (o.detach() * (1.0 - decay))?)?)?;
        }
        Ok(())
    }

    /// Sets both option embeddings to 0 (the w/o-option ablation keeps them there).
    pub fn zero_options(&self) -> Result<()> {
        for k in ["option_embedding1.weight", "option_embedding2.weight"] {
            if let Some(v) = self.vars.get(k) {
                v.set(&v.as_tensor().zeros_like()?)?;
            }
        }
        Ok(())
    }

    pub fn parameter_count(&self) -> usize {
        self.vars.values().map(|v| v.elem_count()).sum()
    }
}

/// One training sample's network input and labels.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Sample {
    pub obs: Observation,
    /// Expert's slot index into `obs.current_edge`.
    pub action: usize,
    /// Expert's option (teacher-forced into the decoder).
    pub option: u8,
}

/// A batch laid out for the trainable forward.
pub struct Batch {
    pub size: usize,
    x: Tensor,
    xn: Tensor,
    enc: Arc<AttnPattern>,
    navi: Arc<AttnPattern>,
    fuse: Arc<AttnPattern>,
    dec: Arc<AttnPattern>,
    cur: Tensor,
    slots: Tensor,
    /// (B, 25) u8, 1 = masked (own node or padding).
    slot_mask: Tensor,
    prev: Tensor,
    option: Tensor,
    /// (B, 25) one-hot of the expert slot.
    pub action_onehot: Tensor,
    /// (B, 1): the expert terminates (its option differs from prev_option).
    pub term_target: Tensor,
    /// Number of listed slots per sample.
    pub slot_counts: Vec<usize>,
}

impl Batch {
    /// Lays out observations with the options to feed the decoder (`options[b]`; for
    /// inference equivalence pass the network's own) and optional expert slots.
    pub fn new(obs: &[&Observation], options: &[u8], actions: Option<&[usize]>) -> Result<Batch> {
        let dev = Device::Cpu;
        let b = obs.len();
        let n_tot: usize = obs.iter().map(|o| o.node_inputs.len()).sum();
        let comps: Vec<CompressedGraph> =
            obs.iter().map(|o| CompressedGraph::build(&o.navi_node_inputs, &o.navi_adj)).collect();
        let m_tot: usize = comps.iter().map(|c| c.rows()).sum();
        let mut x: Vec<f32> = Vec::with_capacity(n_tot * FEATURE_DIM);
        let mut xn: Vec<f32> = Vec::with_capacity(m_tot * FEATURE_DIM);
        let mut enc = AttnPattern::new(n_tot);
        let mut navi = AttnPattern::new(m_tot);
        let mut fuse = AttnPattern::new(m_tot);
        let mut dec = AttnPattern::new(n_tot);
        let mut cur = Vec::with_capacity(b);
        let mut slots = Vec::with_capacity(b * SLOTS);
        let mut slot_mask = Vec::with_capacity(b * SLOTS);
        let mut onehot = vec![0f32; b * SLOTS];
        let mut term = Vec::with_capacity(b);
        let mut slot_counts = Vec::with_capacity(b);
        let (mut no, mut mo) = (0u32, 0u32);
        for (s, (o, c)) in obs.iter().zip(&comps).enumerate() {
            let n = o.node_inputs.len();
            let m = c.rows();
            if o.current_edge.len() > SLOTS {
                candle_core::bail!("observation {s} has {} current_edge slots (max {SLOTS})", o.current_edge.len());
            }
            x.extend(o.node_inputs.iter().flatten());
            for &r in &c.reps {
                xn.extend(o.navi_node_inputs[r].iter());
            }
            for i in 0..n {
                let l = &o.edge_adj[i];
                if l.is_empty() {
                    enc.push_row((0..n as u32).map(|j| (no + j, 0.0)), false);
                } else {
                    enc.push_row(l.iter().map(|&j| (no + j, 0.0)), true);
                }
            }
            // ln of the multiplicities in f64, so that a float64 evaluation is exact too.
            let ln_counts: Vec<f64> = c.counts.iter().map(|&w| f64::from(w).ln()).collect();
            for r in 0..m {
                let l = c.adj.row(r);
                if l.is_empty() {
                    navi.push_row((0..m as u32).map(|j| (mo + j, ln_counts[j as usize])), false);
                } else {
                    navi.push_row(l.iter().map(|&j| (mo + j, 0.0)), true);
                }
            }
            for _ in 0..n {
                fuse.push_row((0..m as u32).map(|j| (mo + j, ln_counts[j as usize])), true);
            }
            dec.push_row((0..n as u32).map(|j| (no + j, 0.0)), true);
            cur.push(no + o.current_index as u32);
            for k in 0..SLOTS {
                match o.current_edge.get(k) {
                    Some(&j) => {
                        slots.push(no + j as u32);
                        slot_mask.push(o.edge_padding_mask[k]);
                    }
                    None => {
                        slots.push(no);
                        slot_mask.push(1u8);
                    }
                }
            }
            slot_counts.push(o.current_edge.len());
            if let Some(a) = actions {
                onehot[s * SLOTS + a[s]] = 1.0;
            }
            term.push(if options[s] != o.prev_option { 1f32 } else { 0.0 });
            no += n as u32;
            mo += m as u32;
        }
        Ok(Batch {
            size: b,
            x: Tensor::from_vec(x, (n_tot, FEATURE_DIM), &dev)?,
            xn: Tensor::from_vec(xn, (m_tot, FEATURE_DIM), &dev)?,
            enc: Arc::new(enc),
            navi: Arc::new(navi),
            fuse: Arc::new(fuse),
            dec: Arc::new(dec),
            cur: Tensor::from_vec(cur, b, &dev)?,
            slots: Tensor::from_vec(slots, b * SLOTS, &dev)?,
            slot_mask: Tensor::from_vec(slot_mask, (b, SLOTS), &dev)?,
            prev: Tensor::from_vec(obs.iter().map(|o| o.prev_option as u32).collect::<Vec<_>>(), b, &dev)?,
            option: Tensor::from_vec(options.iter().map(|&o| o as u32).collect::<Vec<_>>(), b, &dev)?,
            action_onehot: Tensor::from_vec(onehot, (b, SLOTS), &dev)?,
            term_target: Tensor::from_vec(term, (b, 1), &dev)?,
            slot_counts,
        })
    }

    pub fn from_samples(samples: &[&Sample]) -> Result<Batch> {
        let obs: Vec<&Observation> = samples.iter().map(|s| &s.obs).collect();
        let opts: Vec<u8> = samples.iter().map(|s| s.option).collect();
        let acts: Vec<usize> = samples.iter().map(|s| s.action).collect();
        Batch::new(&obs, &opts, Some(&acts))
    }
}

/// Outputs of the trainable forward.
pub struct Forward {
    /// (B, 25) log-probabilities (masked and padded slots ≈ −1e8).
    pub logp: Tensor,
    /// (B, 1) termination logits for each sample's prev_option.
    pub term_logit: Tensor,
}

pub(crate) fn linear(p: &Params, name: &str, x: &Tensor) -> Result<Tensor> {
    let w = p.get(&format!("{name}.weight"))?;
    x.matmul(&w.t()?)?.broadcast_add(p.get(&format!("{name}.bias"))?)
}

pub(crate) fn layer_norm(p: &Params, name: &str, x: &Tensor) -> Result<Tensor> {
    let mean = x.mean_keepdim(D::Minus1)?;
    let xc = x.broadcast_sub(&mean)?;
    let var = xc.sqr()?.mean_keepdim(D::Minus1)?;
    let y = xc.broadcast_div(&(var + crate::nn::LayerNorm::EPS as f64)?.sqrt()?)?;
    y.broadcast_mul(p.get(&format!("{name}.weight"))?)?.broadcast_add(p.get(&format!("{name}.bias"))?)
}

/// (heads, d, hd) → (d, heads·hd) with column h·hd + t = w[h, :, t].
fn fused(w: &Tensor) -> Result<Tensor> {
    let (h, d, hd) = w.dims3()?;
    w.permute((1, 0, 2))?.contiguous()?.reshape((d, h * hd))
}

pub(crate) fn mha(p: &Params, prefix: &str, q_in: &Tensor, kv_in: &Tensor, pat: &Arc<AttnPattern>) -> Result<Tensor> {
    let g = |s: &str| p.get(&format!("{prefix}.multiHeadAttention.{s}"));
    let q = q_in.matmul(&fused(g("w_query")?)?)?;
    let k = kv_in.matmul(&fused(g("w_key")?)?)?;
    let v = kv_in.matmul(&fused(g("w_value")?)?)?;
    let o = csr_attention(&q, &k, &v, pat, HEADS)?;
    o.matmul(&g("w_out")?.reshape((EMBED, EMBED))?)
}

pub(crate) fn feed_forward(p: &Params, prefix: &str, x: &Tensor) -> Result<Tensor> {
    let h = linear(p, &format!("{prefix}.feedForward.0"), x)?.relu()?;
    linear(p, &format!("{prefix}.feedForward.2"), &h)
}

pub(crate) fn encoder_layer(p: &Params, prefix: &str, x: &Tensor, pat: &Arc<AttnPattern>) -> Result<Tensor> {
    let n1 = layer_norm(p, &format!("{prefix}.normalization1.normalizer"), x)?;
    let h = (x + mha(p, prefix, &n1, &n1, pat)?)?;
    let n2 = layer_norm(p, &format!("{prefix}.normalization2.normalizer"), &h)?;
    &h + feed_forward(p, prefix, &n2)?
}

pub(crate) fn decoder_layer(
    p: &Params,
    prefix: &str,
    tgt: &Tensor,
    mem: &Tensor,
    pat: &Arc<AttnPattern>,
) -> Result<Tensor> {
    let norm1 = format!("{prefix}.normalization1.normalizer");
    let q = layer_norm(p, &norm1, tgt)?;
    let m = layer_norm(p, &norm1, mem)?;
    let h = (tgt + mha(p, prefix, &q, &m, pat)?)?;
    let n2 = layer_norm(p, &format!("{prefix}.normalization2.normalizer"), &h)?;
    &h + feed_forward(p, prefix, &n2)?
}

/// log_softmax over the last dimension, differentiable (the max is a constant shift).
pub fn log_softmax(x: &Tensor) -> Result<Tensor> {
    let m = x.max_keepdim(D::Minus1)?.detach();
    let xs = x.broadcast_sub(&m)?;
    let lse = xs.exp()?.sum_keepdim(D::Minus1)?.log()?;
    xs.broadcast_sub(&lse)
}

/// The PolicyNet forward on a batch; the decoder is fed `batch.option` (teacher forcing in
/// training, the network's own option for equivalence checks).
pub fn forward(p: &Params, batch: &Batch) -> Result<Forward> {
    forward_with(p, batch, false)
}

/// The PolicyNet forward on a batch with the network's own option, as at inference: the
/// option flips where the termination logit is > 0 (the choice itself carries no gradient).
/// Returns the forward and the options it used.
pub fn forward_own_option(p: &Params, batch: &Batch) -> Result<(Forward, Vec<u8>)> {
    let f = forward_with(p, batch, true)?;
    let opts = own_options(&f.term_logit, batch)?;
    Ok((f, opts))
}

fn own_options(term_logit: &Tensor, batch: &Batch) -> Result<Vec<u8>> {
    let l = term_logit.flatten_all()?.to_dtype(DType::F32)?.to_vec1::<f32>()?;
    let prev = batch.prev.to_vec1::<u32>()?;
    Ok(l.iter().zip(&prev).map(|(&l, &p)| if l > 0.0 { 1 - p as u8 } else { p as u8 }).collect())
}

fn forward_with(p: &Params, batch: &Batch, own_option: bool) -> Result<Forward> {
    // The parameters' float type (f32; f64 for a double-precision evaluation).
    let dt = p.get("initial_embedding.weight")?.dtype();
    let e = linear(p, "initial_embedding", &batch.x.to_dtype(dt)?)?;
    let en = linear(p, "initial_embedding", &batch.xn.to_dtype(dt)?)?;
    let mut s = e;
    for i in 0..ENCODER_LAYERS {
        s = encoder_layer(p, &format!("encoder.layers.{i}"), &s, &batch.enc)?;
    }
    let mut sn = en;
    for i in 0..ENCODER_LAYERS {
        sn = encoder_layer(p, &format!("update_graph_encoder.layers.{i}"), &sn, &batch.navi)?;
    }
    let g = decoder_layer(p, "feature_combine.layers.0", &s, &sn, &batch.fuse)?;
    let cur = g.index_select(&batch.cur, 0)?;
    let t_in = (&cur + p.get("option_embedding1.weight")?.index_select(&batch.prev, 0)?)?;
    let t_h = linear(p, "termination_head.0", &t_in)?.relu()?;
    let term_logit = linear(p, "termination_head.2", &t_h)?;

    let option = if own_option {
        let o: Vec<u32> = own_options(&term_logit, batch)?.into_iter().map(u32::from).collect();
        Tensor::from_vec(o, batch.size, &Device::Cpu)?
    } else {
        batch.option.clone()
    };
    let h = (&cur + p.get("option_embedding2.weight")?.index_select(&option, 0)?)?;
    let d = decoder_layer(p, "decoder.layers.0", &h, &g, &batch.dec)?;
    let sq = linear(p, "current_embedding", &Tensor::cat(&[&d, &h], 1)?)?;
    let qq = sq.matmul(p.get("pointer.w_query")?)?;
    let nb = g.index_select(&batch.slots, 0)?;
    let kk = nb.matmul(p.get("pointer.w_key")?)?.reshape((batch.size, SLOTS, EMBED))?;
    let u = kk.broadcast_mul(&qq.unsqueeze(1)?)?.sum(D::Minus1)?;
    let u = ((u / (EMBED as f64).sqrt())?.tanh()? * crate::nn::Pointer::CLIP as f64)?;
    let fill = Tensor::full(MASK_FILL, (batch.size, SLOTS), &Device::Cpu)?.to_dtype(dt)?;
    let u = batch.slot_mask.where_cond(&fill, &u)?;
    Ok(Forward { logp: log_softmax(&u)?, term_logit })
}

/// Imitation losses of a batch: cross-entropy of the expert slot, and the binary
/// cross-entropy of the termination head against "the expert changes option".
pub fn imitation_loss(f: &Forward, batch: &Batch) -> Result<(Tensor, Tensor)> {
    let b = batch.size as f64;
    let ce = ((&f.logp * &batch.action_onehot)?.sum_all()? * (-1.0 / b))?;
    // BCE with logits: softplus(ℓ) − y·ℓ, softplus(ℓ) = relu(ℓ) + ln(1 + e^(−|ℓ|)).
    let l = &f.term_logit;
    let softplus = (l.relu()? + ((l.abs()?.neg()?.exp()? + 1.0)?.log()?))?;
    let bce = ((softplus - (l * &batch.term_target)?)?.sum_all()? * (1.0 / b))?;
    Ok((ce, bce))
}

/// Converts a (B, 25) tensor to per-sample rows trimmed to their listed slots.
pub fn rows(t: &Tensor, counts: &[usize]) -> Result<Vec<Vec<f32>>> {
    let v = t.to_dtype(DType::F32)?.to_vec2::<f32>()?;
    Ok(v.into_iter()
        .zip(counts)
        .map(|(mut r, &c)| {
            r.truncate(c);
            r
        })
        .collect())
}
