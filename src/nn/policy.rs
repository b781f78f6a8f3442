//! PolicyNet (orion-reference.md §8): the ORION actor, inference only.

use std::path::Path;

use candle_core::{DType, Device, Tensor};

use super::attention::{KeyMask, Pointer};
use super::compress::CompressedGraph;
use super::decoder::DecoderLayer;
use super::encoder::Encoder;
use super::error::NnError;
use super::layers::Linear;
use super::sparse::{sparse_attention_flops, Csr};
use super::weights::{attention_layer_specs, build_error, linear_specs, read_state_dict, StateDict, TensorSpec};
use crate::error::{InputError, InputResult};
use crate::observe::{Observation, FEATURE_DIM};

/// Embedding width of the reference network.
pub const EMBED: usize = 128;
/// Attention heads.
pub const HEADS: usize = 8;
/// Hidden width of the feed-forward blocks.
pub const FF_HIDDEN: usize = 512;
/// Layers per graph encoder.
pub const ENCODER_LAYERS: usize = 6;
/// Prefix of the unused option-selector head, accepted and ignored when loading.
pub const IGNORED_PREFIXES: &[&str] = &["option_selector."];

/// How the two graph encoders evaluate their masked attention. Both give the same result
/// (within float32 summation-order noise, tested); `Sparse` is much faster: it gathers the
/// listed neighbours only and, for the current graph, computes the isolated identical
/// (UNKNOWN) nodes once ([`super::CompressedGraph`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AttentionMode {
    /// Gathered attention over the adjacency lists.
    #[default]
    Sparse,
    /// The reference formulation: n×n scores with −1e8 fill.
    Dense,
}

/// One decision of the policy for one observation (`T = f64`: before rounding to float32,
/// see [`PolicyNet::try_forward_wide`]).
#[derive(Clone, Debug, PartialEq)]
pub struct PolicyOutput<T = f32> {
    /// Log-probabilities over the `current_edge` slots (the masked own slot is ≈ −1e8).
    pub logp: Vec<T>,
    /// Termination-head logit for `prev_option`.
    pub termination_logit: T,
    /// sigmoid(logit) > 0.5.
    pub terminate: bool,
    /// The new option: flipped when `terminate`, else `prev_option`.
    pub option: u8,
    /// Argmax slot of `logp` (first maximum).
    pub action_index: usize,
    /// `current_edge[action_index]`: the node to move to.
    pub next_node_index: usize,
}

impl PolicyOutput<f64> {
    /// Rounded to float32 (exact for a float32 network's widened outputs).
    pub fn narrow(self) -> PolicyOutput {
        PolicyOutput {
            logp: self.logp.iter().map(|&v| v as f32).collect(),
            termination_logit: self.termination_logit as f32,
            terminate: self.terminate,
            option: self.option,
            action_index: self.action_index,
            next_node_index: self.next_node_index,
        }
    }
}

/// The ORION PolicyNet(9, 128) with its weights. Immutable after loading, hence `Send + Sync`:
/// one instance can serve episodes running on several threads.
///
/// Threading: in the (default) sparse mode the products of the graph-sized matrices use the
/// weights packed at load time (`gemm.rs`), split over rayon's threads only when
/// `RAYON_NUM_THREADS` (default: all cores) allows more than one and the product is large;
/// LayerNorm, attention kernels and everything else run on the calling thread. The remaining
/// one-row products and the dense mode go through candle's CPU GEMM, which reads the same
/// variable, and candle's element-wise ops use a pool of `CANDLE_NUM_THREADS` (default: the
/// same). When episodes already run in parallel, set `RAYON_NUM_THREADS=1` so that each
/// forward stays on its own thread. Results do not depend on the thread count and equal
/// candle's bit for bit; they are deterministic on a given machine (candle's GEMM picks its
/// SIMD kernel at run time, so another CPU may differ in the last bits).
#[derive(Clone, Debug)]
pub struct PolicyNet {
    initial_embedding: Linear,
    encoder: Encoder,
    update_graph_encoder: Encoder,
    feature_combine: DecoderLayer,
    decoder: DecoderLayer,
    current_embedding: Linear,
    pointer: Pointer,
    termination_fc1: Linear,
    termination_fc2: Linear,
    /// (2, 128) rows, as Tensors (1, 128).
    option_embedding1: [Tensor; 2],
    option_embedding2: [Tensor; 2],
    mode: AttentionMode,
}

impl PolicyNet {
    /// The exact state_dict layout (184 tensors with the 4 option_selector ones; this list
    /// holds the 180 that forward uses).
    pub fn specs() -> Vec<TensorSpec> {
        let mut s = Vec::new();
        for enc in ["encoder", "update_graph_encoder"] {
            for i in 0..ENCODER_LAYERS {
                s.extend(attention_layer_specs(&format!("{enc}.layers.{i}"), EMBED, HEADS, FF_HIDDEN));
            }
        }
        s.extend(attention_layer_specs("feature_combine.layers.0", EMBED, HEADS, FF_HIDDEN));
        s.extend(attention_layer_specs("decoder.layers.0", EMBED, HEADS, FF_HIDDEN));
        s.extend(linear_specs("initial_embedding", FEATURE_DIM, EMBED));
        s.extend(linear_specs("current_embedding", 2 * EMBED, EMBED));
        s.push(TensorSpec::new("pointer.w_query", &[EMBED, EMBED]));
        s.push(TensorSpec::new("pointer.w_key", &[EMBED, EMBED]));
        s.extend(linear_specs("termination_head.0", EMBED, 64));
        s.extend(linear_specs("termination_head.2", 64, 1));
        s.push(TensorSpec::new("option_embedding1.weight", &[2, EMBED]));
        s.push(TensorSpec::new("option_embedding2.weight", &[2, EMBED]));
        s
    }

    /// Load from a `.pth` (the reference's checkpoint dict, entry `policy_model`, or a bare
    /// state_dict) or a `.safetensors` file. Names and shapes are checked strictly.
    pub fn load(path: impl AsRef<Path>) -> InputResult<PolicyNet> {
        let path = path.as_ref();
        let sd = read_state_dict(path, Some("policy_model"))?;
        Self::from_state_dict(&sd, path)
    }

    /// The weights shipped in the repository (`weights/orion.safetensors`, trained by
    /// `orion-sim train`; see weights/README.md), embedded in the binary: the default of the
    /// `orion` planner.
    pub fn shipped() -> InputResult<PolicyNet> {
        static BYTES: &[u8] = include_bytes!("../../weights/orion.safetensors");
        let path = Path::new("weights/orion.safetensors (embedded)");
        let tensors = candle_core::safetensors::load_buffer(BYTES, &Device::Cpu)
            .map_err(|e| InputError::new(path, format!("not a readable safetensors file: {e}")))?;
        let sd = StateDict { tensors, entry: None, format: super::weights::CheckpointFormat::Safetensors };
        Self::from_state_dict(&sd, path)
    }

    /// Build from an already read state_dict; `path` only names the file in errors.
    pub fn from_state_dict(sd: &StateDict, path: &Path) -> InputResult<PolicyNet> {
        sd.check(&Self::specs(), IGNORED_PREFIXES)
            .map_err(|m| InputError::new(path, format!("not a PolicyNet(9,128) state_dict{}: {m}", entry_note(sd))))?;
        Self::build(sd).map_err(|e| build_error(path, e))
    }

    fn build(sd: &StateDict) -> candle_core::Result<PolicyNet> {
        let row = |name: &str, i: usize| sd.f32(name)?.narrow(0, i, 1)?.contiguous();
        Ok(PolicyNet {
            initial_embedding: Linear::load(sd, "initial_embedding")?,
            encoder: Encoder::load(sd, "encoder", ENCODER_LAYERS)?,
            update_graph_encoder: Encoder::load(sd, "update_graph_encoder", ENCODER_LAYERS)?,
            feature_combine: DecoderLayer::load(sd, "feature_combine.layers.0")?,
            decoder: DecoderLayer::load(sd, "decoder.layers.0")?,
            current_embedding: Linear::load(sd, "current_embedding")?,
            pointer: Pointer::load(sd, "pointer")?,
            termination_fc1: Linear::load(sd, "termination_head.0")?,
            termination_fc2: Linear::load(sd, "termination_head.2")?,
            option_embedding1: [row("option_embedding1.weight", 0)?, row("option_embedding1.weight", 1)?],
            option_embedding2: [row("option_embedding2.weight", 0)?, row("option_embedding2.weight", 1)?],
            mode: AttentionMode::Sparse,
        })
    }

    /// The same network evaluated in float64 in the dense formulation: the exact result that
    /// the float32 formulations approximate, for checks (it is about 10× slower than sparse).
    /// Its [`PolicyNet::try_forward_wide`] returns the float64 values; [`PolicyNet::forward`]
    /// rounds them.
    pub fn exact(&self) -> candle_core::Result<PolicyNet> {
        let rows = |r: &[Tensor; 2]| -> candle_core::Result<[Tensor; 2]> {
            Ok([r[0].to_dtype(DType::F64)?, r[1].to_dtype(DType::F64)?])
        };
        Ok(PolicyNet {
            initial_embedding: self.initial_embedding.to_f64()?,
            encoder: self.encoder.to_f64()?,
            update_graph_encoder: self.update_graph_encoder.to_f64()?,
            feature_combine: self.feature_combine.to_f64()?,
            decoder: self.decoder.to_f64()?,
            current_embedding: self.current_embedding.to_f64()?,
            pointer: self.pointer.to_f64()?,
            termination_fc1: self.termination_fc1.to_f64()?,
            termination_fc2: self.termination_fc2.to_f64()?,
            option_embedding1: rows(&self.option_embedding1)?,
            option_embedding2: rows(&self.option_embedding2)?,
            mode: AttentionMode::Dense,
        })
    }

    /// Whether this network computes in float64 ([`PolicyNet::exact`]).
    pub fn is_exact(&self) -> bool {
        self.initial_embedding.weight_t.dtype() == DType::F64
    }

    fn dtype(&self) -> DType {
        self.initial_embedding.weight_t.dtype()
    }

    /// Select dense or sparse encoder attention (default sparse; an exact network is dense).
    pub fn with_mode(mut self, mode: AttentionMode) -> Self {
        self.mode = mode;
        self
    }

    pub fn mode(&self) -> AttentionMode {
        self.mode
    }

    /// One decision. Panics only if `obs` is internally inconsistent (a programming error in
    /// the observation builder); use [`PolicyNet::try_forward`] for observations from files.
    pub fn forward(&self, obs: &Observation) -> PolicyOutput {
        match self.try_forward(obs) {
            Ok(o) => o,
            Err(e) => panic!("PolicyNet::forward: {e}"),
        }
    }

    /// Several observations (e.g. one team's agents). Evaluated one after the other: the
    /// per-observation work is already GEMM-sized (n ≈ 600 rows), and the observations do not
    /// share masks or features, so stacking them measured no faster (see `orion-sim bench nn`).
    pub fn forward_batch(&self, obs: &[&Observation]) -> Vec<PolicyOutput> {
        obs.iter().map(|o| self.forward(o)).collect()
    }

    /// One decision, with the observation checked first.
    pub fn try_forward(&self, obs: &Observation) -> Result<PolicyOutput, NnError> {
        Ok(self.try_forward_wide(obs)?.narrow())
    }

    /// [`PolicyNet::try_forward`] with the outputs as float64: the float32 values widened, or
    /// for a network from [`PolicyNet::exact`] the float64 evaluation itself.
    pub fn try_forward_wide(&self, obs: &Observation) -> Result<PolicyOutput<f64>, NnError> {
        let (edge, navi) = validate(obs)?;
        Ok(self.run(obs, &edge, &navi)?)
    }

    fn run(&self, obs: &Observation, edge: &Csr, navi: &Csr) -> candle_core::Result<PolicyOutput<f64>> {
        let n = obs.node_inputs.len();
        let dev = Device::Cpu;
        if self.is_exact() {
            let g = self.dense_features(obs, edge, navi)?;
            return self.heads(obs, &g, |h| self.decoder.forward(h, &g, KeyMask::All));
        }
        let (g, g_rows) = match self.mode {
            AttentionMode::Sparse => {
                // Row slices through packed products, on the calling thread; bit-identical to
                // the tensor formulation (see `gemm.rs` and the unit test below).
                let flat = |f: &[[f32; FEATURE_DIM]]| f.iter().flatten().copied().collect::<Vec<f32>>();
                let e = self.initial_embedding.forward_rows(&flat(&obs.node_inputs), n, false, None)?;
                let s = self.encoder.forward_rows(&e, n, edge)?;
                // The current graph's isolated identical (UNKNOWN) nodes are computed once.
                let comp = CompressedGraph::build(&obs.navi_node_inputs, &obs.navi_adj);
                let m = comp.rows();
                let xn: Vec<f32> = comp.reps.iter().flat_map(|&i| obs.navi_node_inputs[i]).collect();
                let en = self.initial_embedding.forward_rows(&xn, m, false, None)?;
                let sn = self.update_graph_encoder.forward_rows(&en, m, &comp.adj)?;
                let g = self.feature_combine.forward_rows(&s, n, &sn, m, Some(&comp.counts))?;
                (Tensor::from_slice(&g, (n, EMBED), &dev)?, g)
            }
            AttentionMode::Dense => {
                let g = self.dense_features(obs, edge, navi)?;
                let rows = g.flatten_all()?.to_vec1::<f32>()?;
                (g, rows)
            }
        };
        self.heads(obs, &g, |h| {
            let hv = h.flatten_all()?.to_vec1::<f32>()?;
            Tensor::from_vec(self.decoder.forward_rows(&hv, 1, &g_rows, n, None)?, (1, EMBED), &dev)
        })
    }

    /// The encoders and the fusion layer in the reference's dense formulation.
    fn dense_features(&self, obs: &Observation, edge: &Csr, navi: &Csr) -> candle_core::Result<Tensor> {
        let n = obs.node_inputs.len();
        let dev = Device::Cpu;
        let feats = |f: &[[f32; FEATURE_DIM]]| {
            Tensor::from_vec(f.iter().flatten().copied().collect::<Vec<f32>>(), (f.len(), FEATURE_DIM), &dev)?
                .to_dtype(self.dtype())
        };
        let e = self.initial_embedding.forward(&feats(&obs.node_inputs)?)?;
        let en = self.initial_embedding.forward(&feats(&obs.navi_node_inputs)?)?;
        let m1 = Tensor::from_vec(edge.dense_mask(), (n, n), &dev)?;
        let m2 = Tensor::from_vec(navi.dense_mask(), (n, n), &dev)?;
        let s = self.encoder.forward(&e, KeyMask::Dense(&m1))?;
        let sn = self.update_graph_encoder.forward(&en, KeyMask::Dense(&m2))?;
        self.feature_combine.forward(&s, &sn, KeyMask::All)
    }

    /// Termination head, decoder (`decode`: the decoder layer on the query row h over g) and
    /// pointer, from the fused node features g (n, d).
    fn heads(
        &self,
        obs: &Observation,
        g: &Tensor,
        decode: impl Fn(&Tensor) -> candle_core::Result<Tensor>,
    ) -> candle_core::Result<PolicyOutput<f64>> {
        let dev = Device::Cpu;
        let cur = g.narrow(0, obs.current_index, 1)?;
        let prev = obs.prev_option as usize;
        let t_in = (&cur + &self.option_embedding1[prev])?;
        let logit = self.termination_fc2.forward(&self.termination_fc1.forward(&t_in)?.relu()?)?;
        let termination_logit = logit.to_dtype(DType::F64)?.flatten_all()?.to_vec1::<f64>()?[0];
        let terminate = if self.is_exact() {
            1.0 / (1.0 + (-termination_logit).exp()) > 0.5
        } else {
            let l = termination_logit as f32;
            1.0 / (1.0 + (-l).exp()) > 0.5
        };
        let option = if terminate { 1 - obs.prev_option } else { obs.prev_option };

        let h = (&cur + &self.option_embedding2[option as usize])?;
        let d = decode(&h)?;
        let sq = self.current_embedding.forward(&Tensor::cat(&[&d, &h], 1)?)?;
        let idx: Vec<u32> = obs.current_edge.iter().map(|&i| i as u32).collect();
        let k = idx.len();
        let nbrs = g.index_select(&Tensor::from_vec(idx, k, &dev)?, 0)?;
        let masked: Vec<bool> = obs.edge_padding_mask.iter().map(|&m| m != 0).collect();
        let logp = self.pointer.log_probs(&sq, &nbrs, &masked)?;

        let mut action_index = 0;
        for (i, &v) in logp.iter().enumerate() {
            if v > logp[action_index] {
                action_index = i;
            }
        }
        Ok(PolicyOutput {
            logp,
            termination_logit,
            terminate,
            option,
            action_index,
            next_node_index: obs.current_edge[action_index],
        })
    }

    /// The sparse forward in candle tensor ops throughout (the formulation before the packed
    /// row path), kept to check that the two agree bit for bit.
    #[cfg(test)]
    fn run_tensors(&self, obs: &Observation) -> candle_core::Result<PolicyOutput<f64>> {
        let (edge, _) = validate(obs).expect("valid fixture");
        let dev = Device::Cpu;
        let feats = |f: &[[f32; FEATURE_DIM]]| {
            Tensor::from_vec(f.iter().flatten().copied().collect::<Vec<f32>>(), (f.len(), FEATURE_DIM), &dev)
        };
        let e = self.initial_embedding.forward(&feats(&obs.node_inputs)?)?;
        let s = self.encoder.forward(&e, KeyMask::Sparse(&edge))?;
        let comp = CompressedGraph::build(&obs.navi_node_inputs, &obs.navi_adj);
        let xn: Vec<[f32; FEATURE_DIM]> = comp.reps.iter().map(|&i| obs.navi_node_inputs[i]).collect();
        let en = self.initial_embedding.forward(&feats(&xn)?)?;
        let sn = self.update_graph_encoder.forward(&en, KeyMask::Sparse(&comp.adj))?;
        let g = self.feature_combine.forward(&s, &sn, KeyMask::Weighted(&comp.counts))?;
        self.heads(obs, &g, |h| self.decoder.forward(h, &g, KeyMask::All))
    }

    /// Floating-point operations of one forward on `obs` in the given mode (multiply-add = 2).
    pub fn flops(obs: &Observation, mode: AttentionMode) -> Result<u64, NnError> {
        let (edge, navi) = validate(obs)?;
        let n = obs.node_inputs.len() as u64;
        let d = EMBED as u64;
        let layer =
            |rows: u64, attn: u64| 2 * rows * d * 3 * d + attn + 2 * rows * d * d + 4 * rows * d * FF_HIDDEN as u64;
        let layers = ENCODER_LAYERS as u64;
        let mut f = 2 * n * FEATURE_DIM as u64 * d;
        // memory rows seen by the fusion layer
        let m = match mode {
            AttentionMode::Sparse => {
                let comp = CompressedGraph::build(&obs.navi_node_inputs, &obs.navi_adj);
                let m = comp.rows() as u64;
                f += 2 * m * FEATURE_DIM as u64 * d;
                f += layers
                    * (layer(n, sparse_attention_flops(&edge, EMBED))
                        + layer(m, sparse_attention_flops(&comp.adj, EMBED)));
                m
            }
            AttentionMode::Dense => {
                f += 2 * n * FEATURE_DIM as u64 * d;
                f += 2 * layers * layer(n, 4 * n * n * d);
                let _ = &navi;
                n
            }
        };
        // feature_combine: q (n rows), kv (m rows), attention n×m, out, FF
        f += 2 * n * d * d + 2 * m * d * 2 * d + 4 * n * m * d + 2 * n * d * d + 4 * n * d * FF_HIDDEN as u64;
        // decoder: kv projection of all nodes, one query
        f += 2 * n * d * 2 * d + 4 * n * d;
        Ok(f)
    }
}

fn entry_note(sd: &StateDict) -> String {
    match &sd.entry {
        Some(e) => format!(" (entry `{e}`)"),
        None => String::new(),
    }
}

/// Check every index and length of `obs`; returns the two adjacencies in CSR form.
pub(crate) fn validate(obs: &Observation) -> Result<(Csr, Csr), NnError> {
    let bad = |m: String| NnError::InvalidInput(m);
    let n = obs.node_inputs.len();
    if n == 0 {
        return Err(bad("node_inputs is empty".into()));
    }
    if obs.navi_node_inputs.len() != n {
        return Err(bad(format!("navi_node_inputs has {} rows, node_inputs {n}", obs.navi_node_inputs.len())));
    }
    if obs.edge_adj.len() != n || obs.navi_adj.len() != n {
        return Err(bad(format!(
            "edge_adj/navi_adj have {}/{} rows, expected {n}",
            obs.edge_adj.len(),
            obs.navi_adj.len()
        )));
    }
    if obs.current_index >= n {
        return Err(bad(format!("current_index {} out of range (n = {n})", obs.current_index)));
    }
    if obs.current_edge.is_empty() {
        return Err(bad("current_edge is empty".into()));
    }
    if let Some(&j) = obs.current_edge.iter().find(|&&j| j >= n) {
        return Err(bad(format!("current_edge lists node {j}, n = {n}")));
    }
    if obs.edge_padding_mask.len() != obs.current_edge.len() {
        return Err(bad(format!(
            "edge_padding_mask has {} entries, current_edge {}",
            obs.edge_padding_mask.len(),
            obs.current_edge.len()
        )));
    }
    if obs.prev_option > 1 {
        return Err(bad(format!("prev_option is {}, expected 0 or 1", obs.prev_option)));
    }
    let edge = Csr::from_lists(&obs.edge_adj, n).map_err(|m| bad(format!("edge_adj: {m}")))?;
    let navi = Csr::from_lists(&obs.navi_adj, n).map_err(|m| bad(format!("navi_adj: {m}")))?;
    Ok((edge, navi))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The packed row path gives the same bits as candle's tensor ops, on every fixture
    /// observation, with the shipped weights and the fixtures' random ones.
    #[test]
    fn row_path_equals_tensor_path_bit_for_bit() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/orion-reference");
        let mut nets = vec![PolicyNet::shipped().expect("shipped weights")];
        nets.push(PolicyNet::load(dir.join("policy_random_seed1155.pth")).expect("fixture weights"));
        let mut seen = 0;
        for entry in std::fs::read_dir(&dir).expect("fixtures") {
            let p = entry.expect("entry").path();
            let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("").to_string();
            if !(name.contains("_agent") && name.ends_with(".json")) {
                continue;
            }
            let obs: Observation = serde_json::from_str(&std::fs::read_to_string(&p).expect("read")).expect("parse");
            for net in &nets {
                let a = net.forward(&obs);
                let b = net.run_tensors(&obs).expect("tensor path").narrow();
                let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&a.logp), bits(&b.logp), "{name}: logp");
                assert_eq!(a.termination_logit.to_bits(), b.termination_logit.to_bits(), "{name}: termination");
                assert_eq!(a, b);
            }
            seen += 1;
        }
        assert!(seen >= 6, "only {seen} fixture observations");
    }
}
