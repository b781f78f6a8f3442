//! Dense building blocks: Linear (PyTorch convention), LayerNorm, and the transformer FF block.

use candle_core::{Result, Tensor};

use super::weights::StateDict;

/// `y = x·Wᵀ + b`, with Wᵀ stored contiguous so that each call is one GEMM.
#[derive(Clone, Debug)]
pub struct Linear {
    /// (in, out), the transpose of PyTorch's (out, in) weight.
    pub weight_t: Tensor,
    /// (out)
    pub bias: Tensor,
}

impl Linear {
    pub fn load(sd: &StateDict, name: &str) -> Result<Self> {
        let w = sd.f32(&format!("{name}.weight"))?;
        let b = sd.f32(&format!("{name}.bias"))?;
        Ok(Linear { weight_t: w.t()?.contiguous()?, bias: b })
    }

    /// x: (m, in) → (m, out).
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        x.matmul(&self.weight_t)?.broadcast_add(&self.bias)
    }
}

/// LayerNorm over the last dimension, eps 1e-5, affine.
#[derive(Clone, Debug)]
pub struct LayerNorm {
    pub weight: Tensor,
    pub bias: Tensor,
}

impl LayerNorm {
    pub const EPS: f32 = 1e-5;

    pub fn load(sd: &StateDict, name: &str) -> Result<Self> {
        Ok(LayerNorm { weight: sd.f32(&format!("{name}.weight"))?, bias: sd.f32(&format!("{name}.bias"))? })
    }

    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        candle_nn::ops::layer_norm(&x.contiguous()?, &self.weight, &self.bias, Self::EPS)
    }
}

/// Linear(d→ff), ReLU, Linear(ff→d).
#[derive(Clone, Debug)]
pub struct FeedForward {
    pub fc1: Linear,
    pub fc2: Linear,
}

impl FeedForward {
    /// `prefix` is e.g. `encoder.layers.0.feedForward` (PyTorch Sequential indices 0 and 2).
    pub fn load(sd: &StateDict, prefix: &str) -> Result<Self> {
        Ok(FeedForward {
            fc1: Linear::load(sd, &format!("{prefix}.0"))?,
            fc2: Linear::load(sd, &format!("{prefix}.2"))?,
        })
    }

    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        self.fc2.forward(&self.fc1.forward(x)?.relu()?)
    }
}
