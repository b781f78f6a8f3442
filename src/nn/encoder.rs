//! Pre-norm transformer encoder layer and the 6-layer stacks built from it.

use candle_core::{Result, Tensor};

use super::attention::{KeyMask, MultiHeadAttention};
use super::layers::{FeedForward, LayerNorm};
use super::sparse::Csr;
use super::weights::StateDict;

/// h = x + MHA(LN1(x)); out = h + FF(LN2(h)).
#[derive(Clone, Debug)]
pub struct EncoderLayer {
    pub attention: MultiHeadAttention,
    pub norm1: LayerNorm,
    pub ff: FeedForward,
    pub norm2: LayerNorm,
}

impl EncoderLayer {
    pub fn load(sd: &StateDict, prefix: &str) -> Result<Self> {
        Ok(EncoderLayer {
            attention: MultiHeadAttention::load(sd, &format!("{prefix}.multiHeadAttention"))?,
            norm1: LayerNorm::load(sd, &format!("{prefix}.normalization1.normalizer"))?,
            ff: FeedForward::load(sd, &format!("{prefix}.feedForward"))?,
            norm2: LayerNorm::load(sd, &format!("{prefix}.normalization2.normalizer"))?,
        })
    }

    /// The same layer in float64 (see [`crate::nn::PolicyNet::exact`]).
    pub fn to_f64(&self) -> Result<Self> {
        Ok(EncoderLayer {
            attention: self.attention.to_f64()?,
            norm1: self.norm1.to_f64()?,
            ff: self.ff.to_f64()?,
            norm2: self.norm2.to_f64()?,
        })
    }

    pub fn forward(&self, x: &Tensor, mask: KeyMask) -> Result<Tensor> {
        let h = (x + self.attention.self_attention(&self.norm1.forward(x)?, mask)?)?;
        &h + self.ff.forward(&self.norm2.forward(&h)?)?
    }

    /// [`EncoderLayer::forward`] with [`KeyMask::Sparse`] on a row-major (rows, d) slice, with
    /// packed products and the LayerNorms on the calling thread; bit-identical.
    pub fn forward_rows(&self, x: &[f32], rows: usize, adj: &Csr) -> Result<Vec<f32>> {
        let h = self.attention.self_attention_rows(&self.norm1.forward_rows(x), rows, adj, x)?;
        self.ff.forward_rows(&self.norm2.forward_rows(&h), rows, &h)
    }
}

/// `{prefix}.layers.0..count`, applied in order with one shared mask.
#[derive(Clone, Debug)]
pub struct Encoder {
    pub layers: Vec<EncoderLayer>,
}

impl Encoder {
    pub fn load(sd: &StateDict, prefix: &str, count: usize) -> Result<Self> {
        let layers =
            (0..count).map(|i| EncoderLayer::load(sd, &format!("{prefix}.layers.{i}"))).collect::<Result<_>>()?;
        Ok(Encoder { layers })
    }

    pub fn to_f64(&self) -> Result<Self> {
        Ok(Encoder { layers: self.layers.iter().map(EncoderLayer::to_f64).collect::<Result<_>>()? })
    }

    pub fn forward(&self, x: &Tensor, mask: KeyMask) -> Result<Tensor> {
        let mut h = x.clone();
        for l in &self.layers {
            h = l.forward(&h, mask)?;
        }
        Ok(h)
    }

    /// [`Encoder::forward`] with [`KeyMask::Sparse`] on a row-major slice; bit-identical.
    pub fn forward_rows(&self, x: &[f32], rows: usize, adj: &Csr) -> Result<Vec<f32>> {
        let mut h = x.to_vec();
        for l in &self.layers {
            h = l.forward_rows(&h, rows, adj)?;
        }
        Ok(h)
    }
}
