//! The reference's decoder layer: one LayerNorm shared by the query and the memory.

use candle_core::{Result, Tensor};

use super::attention::{KeyMask, MultiHeadAttention};
use super::layers::{FeedForward, LayerNorm};
use super::weights::StateDict;

/// h = tgt + MHA(LN1(tgt), LN1(mem)); out = h + FF(LN2(h)).
///
/// Why one norm: the reference applies `normalization1` to both inputs; a second
/// LayerNorm for the memory would silently change the numerics.
#[derive(Clone, Debug)]
pub struct DecoderLayer {
    pub attention: MultiHeadAttention,
    pub norm1: LayerNorm,
    pub ff: FeedForward,
    pub norm2: LayerNorm,
}

impl DecoderLayer {
    /// `prefix` is e.g. `decoder.layers.0`.
    pub fn load(sd: &StateDict, prefix: &str) -> Result<Self> {
        Ok(DecoderLayer {
            attention: MultiHeadAttention::load(sd, &format!("{prefix}.multiHeadAttention"))?,
            norm1: LayerNorm::load(sd, &format!("{prefix}.normalization1.normalizer"))?,
            ff: FeedForward::load(sd, &format!("{prefix}.feedForward"))?,
            norm2: LayerNorm::load(sd, &format!("{prefix}.normalization2.normalizer"))?,
        })
    }

    /// The same layer in float64 (see [`crate::nn::PolicyNet::exact`]).
    pub fn to_f64(&self) -> Result<Self> {
        Ok(DecoderLayer {
            attention: self.attention.to_f64()?,
            norm1: self.norm1.to_f64()?,
            ff: self.ff.to_f64()?,
            norm2: self.norm2.to_f64()?,
        })
    }

    /// tgt: (nq, d), memory: (nk, d).
    pub fn forward(&self, tgt: &Tensor, memory: &Tensor, mask: KeyMask) -> Result<Tensor> {
        let q = self.norm1.forward(tgt)?;
        let m = self.norm1.forward(memory)?;
        let h = (tgt + self.attention.cross_attention(&q, &m, mask)?)?;
        &h + self.ff.forward(&self.norm2.forward(&h)?)?
    }

    /// [`DecoderLayer::forward`] with [`KeyMask::All`] (`counts` None) or
    /// [`KeyMask::Weighted`] on row-major slices: tgt (nq, d), memory (nk, d); bit-identical.
    pub fn forward_rows(
        &self,
        tgt: &[f32],
        nq: usize,
        memory: &[f32],
        nk: usize,
        counts: Option<&[f32]>,
    ) -> Result<Vec<f32>> {
        let q = self.norm1.forward_rows(tgt);
        let m = self.norm1.forward_rows(memory);
        let h = self.attention.cross_attention_rows(&q, nq, &m, nk, counts, tgt)?;
        self.ff.forward_rows(&self.norm2.forward_rows(&h), nq, &h)
    }
}
