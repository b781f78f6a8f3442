//! Dense building blocks: Linear (PyTorch convention), LayerNorm, and the transformer FF block.

use candle_core::{DType, Result, Tensor};

use super::gemm::{Epilogue, Packed};
use super::weights::StateDict;

/// `y = x·Wᵀ + b`, with Wᵀ stored contiguous so that each call is one GEMM.
#[derive(Clone, Debug)]
pub struct Linear {
    /// (in, out), the transpose of PyTorch's (out, in) weight.
    pub weight_t: Tensor,
    /// (out)
    pub bias: Tensor,
    /// Wᵀ packed for [`Linear::forward_rows`], and the bias as floats.
    packed: Packed,
    bias_v: Vec<f32>,
}

impl Linear {
    pub fn load(sd: &StateDict, name: &str) -> Result<Self> {
        let w = sd.f32(&format!("{name}.weight"))?;
        let b = sd.f32(&format!("{name}.bias"))?;
        let weight_t = w.t()?.contiguous()?;
        let packed = Packed::new(&weight_t)?;
        let bias_v = b.flatten_all()?.to_vec1::<f32>()?;
        Ok(Linear { weight_t, bias: b, packed, bias_v })
    }

    /// x: (m, in) → (m, out).
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        x.matmul(&self.weight_t)?.broadcast_add(&self.bias)
    }

    /// The same layer with its tensors in float64, for [`crate::nn::PolicyNet::exact`] (the
    /// packed float32 copy stays for the row path, which a float64 network never takes).
    pub fn to_f64(&self) -> Result<Self> {
        Ok(Linear {
            weight_t: self.weight_t.to_dtype(DType::F64)?,
            bias: self.bias.to_dtype(DType::F64)?,
            ..self.clone()
        })
    }

    /// [`Linear::forward`] on a row-major (rows, in) slice, optionally followed by ReLU and
    /// then added to `residual` (rows, out): `residual + relu?(x·Wᵀ + b)`, bit-identical to
    /// the tensor ops.
    pub fn forward_rows(&self, x: &[f32], rows: usize, relu: bool, residual: Option<&[f32]>) -> Result<Vec<f32>> {
        self.packed.matmul(x, rows, Epilogue { bias: Some(&self.bias_v), relu, residual })
    }
}

/// LayerNorm over the last dimension, eps 1e-5, affine.
#[derive(Clone, Debug)]
pub struct LayerNorm {
    pub weight: Tensor,
    pub bias: Tensor,
    weight_v: Vec<f32>,
    bias_v: Vec<f32>,
}

impl LayerNorm {
    pub const EPS: f32 = 1e-5;

    pub fn load(sd: &StateDict, name: &str) -> Result<Self> {
        let weight = sd.f32(&format!("{name}.weight"))?;
        let bias = sd.f32(&format!("{name}.bias"))?;
        let weight_v = weight.flatten_all()?.to_vec1::<f32>()?;
        let bias_v = bias.flatten_all()?.to_vec1::<f32>()?;
        Ok(LayerNorm { weight, bias, weight_v, bias_v })
    }

    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        if x.dtype() == DType::F32 {
            candle_nn::ops::layer_norm(&x.contiguous()?, &self.weight, &self.bias, Self::EPS)
        } else {
            // candle's fused op has no float64 kernel; the composed one computes the same.
            candle_nn::ops::layer_norm_slow(x, &self.weight, &self.bias, Self::EPS)
        }
    }

    pub fn to_f64(&self) -> Result<Self> {
        Ok(LayerNorm {
            weight: self.weight.to_dtype(DType::F64)?,
            bias: self.bias.to_dtype(DType::F64)?,
            ..self.clone()
        })
    }

    /// [`LayerNorm::forward`] on a row-major slice of rows of width d, on the calling thread
    /// (candle's op hands every call to the rayon pool). Bit-identical: the same float32
    /// expressions in the same order as candle-nn's CPU layer_norm (sequential sums of x and
    /// x², var = E[x²] − mean², (x − mean)·inv_std·α + β).
    pub fn forward_rows(&self, x: &[f32]) -> Vec<f32> {
        // Rows go in groups of ROWS so that their (sequential) sums are independent chains.
        const ROWS: usize = 8;
        let d = self.weight_v.len();
        let mut out = vec![0f32; x.len()];
        for (src, dst) in x.chunks(ROWS * d).zip(out.chunks_mut(ROWS * d)) {
            let rows = src.len() / d;
            let mut sum = [0f32; ROWS];
            let mut sum2 = [0f32; ROWS];
            for j in 0..d {
                for r in 0..rows {
                    let v = src[r * d + j];
                    sum[r] += v;
                    sum2[r] += v * v;
                }
            }
            for r in 0..rows {
                let mean = sum[r] / d as f32;
                let var = sum2[r] / d as f32 - mean * mean;
                let inv_std = (var + Self::EPS).sqrt().recip();
                let (s, o) = (&src[r * d..(r + 1) * d], &mut dst[r * d..(r + 1) * d]);
                for ((o, &s), (&a, &b)) in o.iter_mut().zip(s).zip(self.weight_v.iter().zip(&self.bias_v)) {
                    *o = (s - mean) * inv_std * a + b;
                }
            }
        }
        out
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

    pub fn to_f64(&self) -> Result<Self> {
        Ok(FeedForward { fc1: self.fc1.to_f64()?, fc2: self.fc2.to_f64()? })
    }

    /// `residual + FF(x)` on row-major slices (bit-identical to the tensor ops).
    pub fn forward_rows(&self, x: &[f32], rows: usize, residual: &[f32]) -> Result<Vec<f32>> {
        let hidden = self.fc1.forward_rows(x, rows, true, None)?;
        self.fc2.forward_rows(&hidden, rows, false, Some(residual))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn row_layer_norm_equals_candle_bit_for_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let d = 128;
        let mut r = |len: usize, s: f32| (0..len).map(|_| rng.random_range(-s..s)).collect::<Vec<f32>>();
        let (w, b) = (r(d, 2.0), r(d, 1.0));
        let dev = Device::Cpu;
        let ln = LayerNorm {
            weight: Tensor::from_slice(&w, d, &dev).unwrap(),
            bias: Tensor::from_slice(&b, d, &dev).unwrap(),
            weight_v: w.clone(),
            bias_v: b.clone(),
        };
        for rows in [1usize, 2, 7, 8, 9, 17, 613] {
            let x = r(rows * d, 5.0);
            let reference = ln.forward(&Tensor::from_slice(&x, (rows, d), &dev).unwrap()).unwrap();
            let reference = reference.flatten_all().unwrap().to_vec1::<f32>().unwrap();
            let fast = ln.forward_rows(&x);
            assert!(fast.iter().zip(&reference).all(|(a, b)| a.to_bits() == b.to_bits()), "rows {rows}");
        }
    }
}
