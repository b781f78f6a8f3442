//! QNet (orion-reference.md §8): the SAC critic over the ground-truth graph, inference only.

use std::path::Path;

use candle_core::{Device, Tensor};

use super::attention::KeyMask;
use super::decoder::DecoderLayer;
use super::encoder::Encoder;
use super::error::NnError;
use super::layers::Linear;
use super::policy::{AttentionMode, EMBED, ENCODER_LAYERS, FF_HIDDEN, HEADS};
use super::sparse::Csr;
use super::weights::{attention_layer_specs, build_error, linear_specs, read_state_dict, StateDict, TensorSpec};
use crate::error::{InputError, InputResult};
use crate::observe::FEATURE_DIM;

/// The critic's input: the privileged ground-truth graph state plus every agent's move.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct QNetInput {
    /// n×9 ground-truth graph features.
    pub node_inputs: Vec<[f32; FEATURE_DIM]>,
    /// For each node, ascending neighbours with mask value 0 (contains the node itself).
    pub adj: Vec<Vec<u32>>,
    /// This agent's node.
    pub current_index: usize,
    /// The neighbour slots to score (the reference pads them to 25).
    pub current_edge: Vec<usize>,
    /// Option (0/1) this agent held.
    pub prev_option: u8,
    /// Every agent's current node (this agent included).
    pub agent_indices: Vec<usize>,
    /// Every agent's chosen next node, same order.
    pub next_indices: Vec<usize>,
}

/// QNet(9, 128): 6-layer encoder, decoder, agent decoder, Q head (103 tensors).
#[derive(Clone, Debug)]
pub struct QNet {
    initial_embedding: Linear,
    encoder: Encoder,
    decoder: DecoderLayer,
    agent_decoder: DecoderLayer,
    all_agent_embedding: Linear,
    option_embedding: [Tensor; 2],
    q_values_layer: Linear,
    mode: AttentionMode,
}

impl QNet {
    /// The exact state_dict layout.
    pub fn specs() -> Vec<TensorSpec> {
        let mut s = Vec::new();
        for i in 0..ENCODER_LAYERS {
            s.extend(attention_layer_specs(&format!("update_graph_encoder.layers.{i}"), EMBED, HEADS, FF_HIDDEN));
        }
        s.extend(attention_layer_specs("decoder.layers.0", EMBED, HEADS, FF_HIDDEN));
        s.extend(attention_layer_specs("agent_decoder.layers.0", EMBED, HEADS, FF_HIDDEN));
        s.extend(linear_specs("initial_embedding", FEATURE_DIM, EMBED));
        s.extend(linear_specs("all_agent_embedding", 2 * EMBED, EMBED));
        s.push(TensorSpec::new("option_embedding.weight", &[2, EMBED]));
        s.extend(linear_specs("q_values_layer", 4 * EMBED, 1));
        s
    }

    /// Load `entry` (`q_net1_model` or `q_net2_model`) of a reference checkpoint, or a bare
    /// QNet state_dict (.pth or .safetensors). Strict name/shape checks as for the policy.
    pub fn load(path: impl AsRef<Path>, entry: &str) -> InputResult<QNet> {
        let path = path.as_ref();
        let sd = read_state_dict(path, Some(entry))?;
        Self::from_state_dict(&sd, path)
    }

    pub fn from_state_dict(sd: &StateDict, path: &Path) -> InputResult<QNet> {
        sd.check(&Self::specs(), &[]).map_err(|m| {
            let note = sd.entry.as_ref().map(|e| format!(" (entry `{e}`)")).unwrap_or_default();
            InputError::new(path, format!("not a QNet(9,128) state_dict{note}: {m}"))
        })?;
        Self::build(sd).map_err(|e| build_error(path, e))
    }

    fn build(sd: &StateDict) -> candle_core::Result<QNet> {
        let row = |i: usize| sd.f32("option_embedding.weight")?.narrow(0, i, 1)?.contiguous();
        Ok(QNet {
            initial_embedding: Linear::load(sd, "initial_embedding")?,
            encoder: Encoder::load(sd, "update_graph_encoder", ENCODER_LAYERS)?,
            decoder: DecoderLayer::load(sd, "decoder.layers.0")?,
            agent_decoder: DecoderLayer::load(sd, "agent_decoder.layers.0")?,
            all_agent_embedding: Linear::load(sd, "all_agent_embedding")?,
            option_embedding: [row(0)?, row(1)?],
            q_values_layer: Linear::load(sd, "q_values_layer")?,
            mode: AttentionMode::Sparse,
        })
    }

    pub fn with_mode(mut self, mode: AttentionMode) -> Self {
        self.mode = mode;
        self
    }

    /// One Q value per `current_edge` slot.
    pub fn forward(&self, input: &QNetInput) -> Result<Vec<f32>, NnError> {
        let adj = validate(input)?;
        Ok(self.run(input, &adj)?)
    }

    fn run(&self, inp: &QNetInput, adj: &Csr) -> candle_core::Result<Vec<f32>> {
        let n = inp.node_inputs.len();
        let dev = Device::Cpu;
        let x =
            Tensor::from_vec(inp.node_inputs.iter().flatten().copied().collect::<Vec<f32>>(), (n, FEATURE_DIM), &dev)?;
        let e = self.initial_embedding.forward(&x)?;
        let h = match self.mode {
            AttentionMode::Sparse => self.encoder.forward(&e, KeyMask::Sparse(adj))?,
            AttentionMode::Dense => {
                let m = Tensor::from_vec(adj.dense_mask(), (n, n), &dev)?;
                self.encoder.forward(&e, KeyMask::Dense(&m))?
            }
        };
        let gather = |idx: &[usize]| -> candle_core::Result<Tensor> {
            let v: Vec<u32> = idx.iter().map(|&i| i as u32).collect();
            h.index_select(&Tensor::from_vec(v, idx.len(), &dev)?, 0)
        };
        let c = (h.narrow(0, inp.current_index, 1)? + &self.option_embedding[inp.prev_option as usize])?;
        let ctx = self.decoder.forward(&c, &h, KeyMask::All)?;
        let tokens = Tensor::cat(&[gather(&inp.agent_indices)?, gather(&inp.next_indices)?], 1)?;
        let tokens = self.all_agent_embedding.forward(&tokens)?;
        let self_mask: Vec<u8> = inp.agent_indices.iter().map(|&j| u8::from(j == inp.current_index)).collect();
        let na = self_mask.len();
        let self_mask = Tensor::from_vec(self_mask, (1, na), &dev)?;
        let a = self.agent_decoder.forward(&c, &tokens, KeyMask::Dense(&self_mask))?;
        let k = inp.current_edge.len();
        let head = Tensor::cat(&[&c, &ctx, &a], 1)?.broadcast_as((k, 3 * EMBED))?;
        let q_in = Tensor::cat(&[&head, &gather(&inp.current_edge)?], 1)?;
        self.q_values_layer.forward(&q_in)?.flatten_all()?.to_vec1::<f32>()
    }
}

fn validate(inp: &QNetInput) -> Result<Csr, NnError> {
    let bad = |m: String| NnError::InvalidInput(m);
    let n = inp.node_inputs.len();
    if n == 0 || inp.adj.len() != n {
        return Err(bad(format!("node_inputs has {n} rows and adj {}", inp.adj.len())));
    }
    let out_of_range = |name: &str, v: &[usize]| -> Result<(), NnError> {
        match v.iter().find(|&&j| j >= n) {
            Some(j) => Err(bad(format!("{name} lists node {j}, n = {n}"))),
            None => Ok(()),
        }
    };
    out_of_range("current_index", &[inp.current_index])?;
    out_of_range("current_edge", &inp.current_edge)?;
    out_of_range("agent_indices", &inp.agent_indices)?;
    out_of_range("next_indices", &inp.next_indices)?;
    if inp.current_edge.is_empty() {
        return Err(bad("current_edge is empty".into()));
    }
    if inp.agent_indices.is_empty() || inp.agent_indices.len() != inp.next_indices.len() {
        return Err(bad(format!(
            "agent_indices ({}) and next_indices ({}) must be non-empty and equally long",
            inp.agent_indices.len(),
            inp.next_indices.len()
        )));
    }
    if inp.prev_option > 1 {
        return Err(bad(format!("prev_option is {}, expected 0 or 1", inp.prev_option)));
    }
    Csr::from_lists(&inp.adj, n).map_err(|m| bad(format!("adj: {m}")))
}
