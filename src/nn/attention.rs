//! The reference's bias-free multi-head attention (8 heads of 16) and the 10·tanh pointer.

use candle_core::{DType, Device, Result, Tensor, D};
use num_traits::Float;

use super::gemm::{Epilogue, Packed};
use super::kernels::full_attention;
use super::sparse::{sparse_attention, Csr};
use super::weights::StateDict;

/// The score given to masked (query, key) pairs, as in the reference (a fill, not an addition).
pub const MASK_FILL: f32 = -1e8;

/// Which keys each query may attend to.
#[derive(Clone, Copy, Debug)]
pub enum KeyMask<'a> {
    /// Every key (the reference's all-zero key_padding_mask).
    All,
    /// Every key, key j counted `counts[j]` times (keys that stand for merged identical nodes).
    Weighted(&'a [f32]),
    /// Dense rows × cols u8 tensor, 1 = masked.
    Dense(&'a Tensor),
    /// Neighbour lists of the unmasked keys.
    Sparse(&'a Csr),
}

/// MultiHeadAttention(128, 8): per-head projections fused into 128×128 matrices whose
/// column h·16+t is `w_*[h, :, t]`, so that one GEMM projects all heads and the result is
/// already in the head-major order the reference concatenates in.
#[derive(Clone, Debug)]
pub struct MultiHeadAttention {
    pub heads: usize,
    pub head_dim: usize,
    w_query: Tensor,
    w_key: Tensor,
    w_value: Tensor,
    /// [w_key | w_value], (d, 2d), for memory projections.
    w_kv: Tensor,
    /// [w_query | w_key | w_value], (d, 3d), for self-attention.
    w_qkv: Tensor,
    /// (d, d): w_out viewed as (heads·hd, d).
    w_out: Tensor,
    /// The four projections packed for the row-slice path (`*_rows`).
    packed: [Packed; 4],
}

impl MultiHeadAttention {
    pub fn load(sd: &StateDict, prefix: &str) -> Result<Self> {
        let get = |s: &str| sd.f32(&format!("{prefix}.{s}"));
        let wq = get("w_query")?;
        let (heads, d, hd) = wq.dims3()?;
        let fuse = |w: Tensor| -> Result<Tensor> { w.permute((1, 0, 2))?.reshape((d, heads * hd))?.contiguous() };
        let w_query = fuse(wq)?;
        let w_key = fuse(get("w_key")?)?;
        let w_value = fuse(get("w_value")?)?;
        let w_out = get("w_out")?.reshape((heads * hd, d))?.contiguous()?;
        let w_kv = Tensor::cat(&[&w_key, &w_value], 1)?.contiguous()?;
        let w_qkv = Tensor::cat(&[&w_query, &w_key, &w_value], 1)?.contiguous()?;
        let packed = [Packed::new(&w_query)?, Packed::new(&w_key)?, Packed::new(&w_value)?, Packed::new(&w_out)?];
        Ok(MultiHeadAttention { heads, head_dim: hd, w_query, w_key, w_value, w_kv, w_qkv, w_out, packed })
    }

    /// The same projections in float64 (see [`crate::nn::PolicyNet::exact`]); the packed
    /// float32 copies stay for the row path, which a float64 network never takes.
    pub fn to_f64(&self) -> Result<Self> {
        let f = |t: &Tensor| t.to_dtype(DType::F64);
        Ok(MultiHeadAttention {
            w_query: f(&self.w_query)?,
            w_key: f(&self.w_key)?,
            w_value: f(&self.w_value)?,
            w_kv: f(&self.w_kv)?,
            w_qkv: f(&self.w_qkv)?,
            w_out: f(&self.w_out)?,
            ..self.clone()
        })
    }

    /// `residual + self_attention(x)` with neighbour-list keys, on row-major (rows, d) slices.
    /// Bit-identical to the tensor path: a column of the fused [q | k | v] product is the same
    /// FMA chain as the column of its own projection.
    pub fn self_attention_rows(&self, x: &[f32], rows: usize, adj: &Csr, residual: &[f32]) -> Result<Vec<f32>> {
        let [wq, wk, wv, _] = &self.packed;
        let none = Epilogue::default();
        let q = wq.matmul(x, rows, none)?;
        let k = wk.matmul(x, rows, none)?;
        let v = wv.matmul(x, rows, none)?;
        let o = sparse_attention(&q, &k, &v, adj, self.heads, self.scale());
        self.out_rows(&o, rows, residual)
    }

    /// `residual + cross_attention(q_in, kv_in)` over every key (`counts`: the multiplicity
    /// of each key, as [`KeyMask::Weighted`]), on row-major slices.
    pub fn cross_attention_rows(
        &self,
        q_in: &[f32],
        nq: usize,
        kv_in: &[f32],
        nk: usize,
        counts: Option<&[f32]>,
        residual: &[f32],
    ) -> Result<Vec<f32>> {
        let [wq, wk, wv, _] = &self.packed;
        let none = Epilogue::default();
        let q = wq.matmul(q_in, nq, none)?;
        let k = wk.matmul(kv_in, nk, none)?;
        let v = wv.matmul(kv_in, nk, none)?;
        let o = full_attention(&q, &k, &v, nq, nk, self.heads, self.scale(), counts);
        self.out_rows(&o, nq, residual)
    }

    fn out_rows(&self, heads_out: &[f32], rows: usize, residual: &[f32]) -> Result<Vec<f32>> {
        self.packed[3].matmul(heads_out, rows, Epilogue { residual: Some(residual), ..Default::default() })
    }

    fn scale(&self) -> f32 {
        1.0 / (self.head_dim as f32).sqrt()
    }

    /// Self-attention of `x` (n, d) with the given mask.
    pub fn self_attention(&self, x: &Tensor, mask: KeyMask) -> Result<Tensor> {
        let d = self.heads * self.head_dim;
        let qkv = x.matmul(&self.w_qkv)?;
        let q = qkv.narrow(1, 0, d)?;
        let k = qkv.narrow(1, d, d)?;
        let v = qkv.narrow(1, 2 * d, d)?;
        self.attend(&q, &k, &v, mask)
    }

    /// Attention of queries `q_in` (nq, d) over memory `kv_in` (nk, d).
    pub fn cross_attention(&self, q_in: &Tensor, kv_in: &Tensor, mask: KeyMask) -> Result<Tensor> {
        let d = self.heads * self.head_dim;
        let q = q_in.matmul(&self.w_query)?;
        let kv = kv_in.matmul(&self.w_kv)?;
        let k = kv.narrow(1, 0, d)?;
        let v = kv.narrow(1, d, d)?;
        self.attend(&q, &k, &v, mask)
    }

    /// The unfused projections, kept for checks and for callers that need them.
    pub fn projections(&self) -> (&Tensor, &Tensor, &Tensor, &Tensor) {
        (&self.w_query, &self.w_key, &self.w_value, &self.w_out)
    }

    fn attend(&self, q: &Tensor, k: &Tensor, v: &Tensor, mask: KeyMask) -> Result<Tensor> {
        if q.dtype() != DType::F32 {
            // Float64 (exact) evaluation: the dense formulation only.
            let heads_out = match mask {
                KeyMask::All => self.dense_heads(q, k, v, None)?,
                KeyMask::Dense(m) => self.dense_heads(q, k, v, Some(m))?,
                KeyMask::Sparse(_) | KeyMask::Weighted(_) => {
                    candle_core::bail!("{:?} attention has a float32 kernel only", q.dtype())
                }
            };
            return heads_out.matmul(&self.w_out);
        }
        let heads_out = match mask {
            KeyMask::Sparse(adj) => {
                let (nq, d) = q.dims2()?;
                let o = sparse_attention(&to_vec(q)?, &to_vec(k)?, &to_vec(v)?, adj, self.heads, self.scale());
                Tensor::from_vec(o, (nq, d), &Device::Cpu)?
            }
            KeyMask::All | KeyMask::Weighted(_) => {
                let (nq, d) = q.dims2()?;
                let nk = k.dim(0)?;
                let counts = match mask {
                    KeyMask::Weighted(c) => Some(c),
                    _ => None,
                };
                let (qv, kv, vv) = (to_vec(q)?, to_vec(k)?, to_vec(v)?);
                let o = full_attention(&qv, &kv, &vv, nq, nk, self.heads, self.scale(), counts);
                Tensor::from_vec(o, (nq, d), &Device::Cpu)?
            }
            KeyMask::Dense(m) => self.dense_heads(q, k, v, Some(m))?,
        };
        heads_out.matmul(&self.w_out)
    }

    /// Dense formulation: (heads, nq, nk) scores, −1e8 fill, softmax over keys.
    pub fn dense_heads(&self, q: &Tensor, k: &Tensor, v: &Tensor, mask: Option<&Tensor>) -> Result<Tensor> {
        let (nq, d) = q.dims2()?;
        let nk = k.dim(0)?;
        let (h, hd) = (self.heads, self.head_dim);
        let qh = q.reshape((nq, h, hd))?.transpose(0, 1)?.contiguous()?;
        let kt = k.reshape((nk, h, hd))?.permute((1, 2, 0))?.contiguous()?;
        let vh = v.reshape((nk, h, hd))?.transpose(0, 1)?.contiguous()?;
        let mut scores = (qh.matmul(&kt)? * self.scale() as f64)?;
        if let Some(m) = mask {
            let m = m.unsqueeze(0)?.broadcast_as((h, nq, nk))?;
            let fill = Tensor::full(MASK_FILL, (h, nq, nk), &Device::Cpu)?.to_dtype(scores.dtype())?;
            scores = m.where_cond(&fill, &scores)?;
        }
        let attn = candle_nn::ops::softmax_last_dim(&scores)?;
        attn.matmul(&vh)?.transpose(0, 1)?.reshape((nq, d))
    }
}

/// SingleHeadAttention pointer: U = 10·tanh(Q·Kᵀ/√d), masked slots −1e8, log-softmax.
#[derive(Clone, Debug)]
pub struct Pointer {
    w_query: Tensor,
    w_key: Tensor,
}

impl Pointer {
    pub const CLIP: f32 = 10.0;

    pub fn load(sd: &StateDict, prefix: &str) -> Result<Self> {
        Ok(Pointer { w_query: sd.f32(&format!("{prefix}.w_query"))?, w_key: sd.f32(&format!("{prefix}.w_key"))? })
    }

    pub fn to_f64(&self) -> Result<Self> {
        Ok(Pointer { w_query: self.w_query.to_dtype(DType::F64)?, w_key: self.w_key.to_dtype(DType::F64)? })
    }

    /// q: (1, d), keys: (k, d), masked: one flag per key (true = masked) → k log-probabilities,
    /// computed in the tensors' float type (f32, or f64 for an exact evaluation) and returned
    /// widened to f64 (exactly, for f32).
    pub fn log_probs(&self, q: &Tensor, keys: &Tensor, masked: &[bool]) -> Result<Vec<f64>> {
        let d = q.dim(D::Minus1)?;
        let qq = q.matmul(&self.w_query)?;
        let kk = keys.matmul(&self.w_key)?;
        let u = qq.matmul(&kk.t()?)?.flatten_all()?;
        if u.dtype() == DType::F32 {
            Ok(Self::scores(&u.to_vec1::<f32>()?, d, masked).into_iter().map(f64::from).collect())
        } else {
            Self::scores(&u.to_dtype(DType::F64)?.to_vec1::<f64>()?, d, masked).into_iter().map(Ok).collect()
        }
    }

    /// log_softmax(CLIP·tanh(u/√d)), masked keys at MASK_FILL.
    fn scores<T: Float + std::iter::Sum>(u: &[T], d: usize, masked: &[bool]) -> Vec<T> {
        let cast = |x: f32| T::from(x).expect("float constant");
        let norm = T::one() / T::from(d).expect("width").sqrt();
        let u: Vec<T> = u
            .iter()
            .zip(masked)
            .map(|(&s, &m)| if m { cast(MASK_FILL) } else { cast(Self::CLIP) * (s * norm).tanh() })
            .collect();
        log_softmax(&u)
    }
}

/// log_softmax as (x − max) − ln Σ exp(x − max).
pub fn log_softmax<T: Float + std::iter::Sum>(u: &[T]) -> Vec<T> {
    let m = u.iter().copied().fold(T::neg_infinity(), T::max);
    let s: T = u.iter().map(|&x| (x - m).exp()).sum();
    let ls = s.ln();
    u.iter().map(|&x| (x - m) - ls).collect()
}

fn to_vec(t: &Tensor) -> Result<Vec<f32>> {
    t.contiguous()?.flatten_all()?.to_vec1::<f32>()
}
