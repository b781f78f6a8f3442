//! Differentiable multi-head attention over listed (query, key) pairs: a candle `CustomOp3`
//! with a hand-written backward.
//!
//! Why not dense masked attention: candle's fused softmax has no backward, the composed one is
//! memory-bound over n² scores, and the reference's masks are sparse graph adjacencies. The
//! reference fills masked scores with −1e8 before the softmax; in float32 exp(−1e8 − max) is
//! exactly 0 whenever a row has an unmasked key, so listing only the unmasked keys gives the
//! same softmax. A fully masked row is uniform over all keys: it is listed with every key and
//! `qk = false` (scores are the biases only). Biases carry ln(multiplicity) for keys that stand
//! for several identical merged nodes (see `nn::CompressedGraph`), and 0 otherwise.

use std::sync::Arc;

use candle_core::{CpuStorage, CustomOp3, Layout, Result, Shape, Tensor};

/// The attention pattern of one batch: per query row, its keys and their score biases.
#[derive(Clone, Debug, Default)]
pub struct AttnPattern {
    /// `offsets[i]..offsets[i+1]` index `keys`/`bias` for row i (len = rows + 1).
    pub offsets: Vec<u32>,
    pub keys: Vec<u32>,
    /// Added to the scaled score of each listed pair.
    pub bias: Vec<f64>,
    /// Per row: whether scores depend on q·k (false: a fully masked row, bias only).
    pub qk: Vec<bool>,
    /// Number of key rows.
    pub n_keys: usize,
}

impl AttnPattern {
    pub fn new(n_keys: usize) -> Self {
        AttnPattern { offsets: vec![0], n_keys, ..Default::default() }
    }

    pub fn rows(&self) -> usize {
        self.offsets.len() - 1
    }

    /// Appends a row attending to `keys` (with biases) through q·k.
    pub fn push_row(&mut self, keys: impl IntoIterator<Item = (u32, f64)>, qk: bool) {
        for (k, b) in keys {
            debug_assert!((k as usize) < self.n_keys);
            self.keys.push(k);
            self.bias.push(b);
        }
        self.offsets.push(self.keys.len() as u32);
        self.qk.push(qk);
    }

    fn range(&self, i: usize) -> std::ops::Range<usize> {
        self.offsets[i] as usize..self.offsets[i + 1] as usize
    }
}

/// The float types the forward runs in: f32 (training) and f64 (a double-precision
/// evaluation of the same computation).
pub trait AttnFloat:
    Copy
    + PartialOrd
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Div<Output = Self>
    + std::ops::AddAssign
    + std::ops::MulAssign
{
    const ZERO: Self;
    const ONE: Self;
    const NEG_INF: Self;
    fn from_f32(x: f32) -> Self;
    fn from_f64(x: f64) -> Self;
    fn exp(self) -> Self;
    fn max(self, o: Self) -> Self;
}

macro_rules! attn_float {
    ($t:ty) => {
        impl AttnFloat for $t {
            const ZERO: Self = 0.0;
            const ONE: Self = 1.0;
            const NEG_INF: Self = <$t>::NEG_INFINITY;
            fn from_f32(x: f32) -> Self {
                x as $t
            }
            fn from_f64(x: f64) -> Self {
                x as $t
            }
            fn exp(self) -> Self {
                <$t>::exp(self)
            }
            fn max(self, o: Self) -> Self {
                <$t>::max(self, o)
            }
        }
    };
}
attn_float!(f32);
attn_float!(f64);

/// The op: q (rows, d), k (n_keys, d), v (n_keys, d) → (rows, d), heads concatenated
/// head-major (column h·hd + t), scores scaled by 1/√hd.
#[derive(Clone, Debug)]
pub struct CsrAttention {
    pub pattern: Arc<AttnPattern>,
    pub heads: usize,
}

fn slice<'a>(s: &'a CpuStorage, l: &Layout) -> Result<&'a [f32]> {
    let data = match s {
        CpuStorage::F32(v) => v.as_slice(),
        _ => candle_core::bail!("csr attention expects f32"),
    };
    contiguous(data, l)
}

fn contiguous<'a, T>(data: &'a [T], l: &Layout) -> Result<&'a [T]> {
    match l.contiguous_offsets() {
        Some((a, b)) => Ok(&data[a..b]),
        None => candle_core::bail!("csr attention expects contiguous inputs"),
    }
}

impl CsrAttention {
    /// Softmax weights of row i, head h into `w` (one per listed key).
    #[allow(clippy::too_many_arguments)]
    fn weights<T: AttnFloat>(&self, q: &[T], k: &[T], d: usize, i: usize, h: usize, scale: T, w: &mut Vec<T>) {
        let p = &self.pattern;
        let hd = d / self.heads;
        let r = p.range(i);
        w.clear();
        let qi = &q[i * d + h * hd..i * d + (h + 1) * hd];
        let mut m = T::NEG_INF;
        for e in r.clone() {
            let mut s = T::from_f64(p.bias[e]);
            if p.qk[i] {
                let j = p.keys[e] as usize;
                let kj = &k[j * d + h * hd..j * d + (h + 1) * hd];
                let mut dot = T::ZERO;
                for t in 0..hd {
                    dot += qi[t] * kj[t];
                }
                s += dot * scale;
            }
            m = m.max(s);
            w.push(s);
        }
        let mut sum = T::ZERO;
        for x in w.iter_mut() {
            *x = (*x - m).exp();
            sum += *x;
        }
        let inv = T::ONE / sum;
        for x in w.iter_mut() {
            *x *= inv;
        }
    }

    /// Forward on raw slices.
    pub fn forward_slices<T: AttnFloat>(&self, q: &[T], k: &[T], v: &[T], d: usize) -> Vec<T> {
        let p = &self.pattern;
        let hd = d / self.heads;
        let scale = T::ONE / T::from_f32((hd as f32).sqrt());
        let mut out = vec![T::ZERO; p.rows() * d];
        let mut w = Vec::new();
        for i in 0..p.rows() {
            for h in 0..self.heads {
                self.weights(q, k, d, i, h, scale, &mut w);
                let o = &mut out[i * d + h * hd..i * d + (h + 1) * hd];
                for (e, &a) in p.range(i).zip(w.iter()) {
                    let j = p.keys[e] as usize;
                    let vj = &v[j * d + h * hd..j * d + (h + 1) * hd];
                    for t in 0..hd {
                        o[t] += a * vj[t];
                    }
                }
            }
        }
        out
    }

    /// Gradients (dq, dk, dv) for the output gradient `go`.
    pub fn backward_slices(
        &self,
        q: &[f32],
        k: &[f32],
        v: &[f32],
        go: &[f32],
        d: usize,
    ) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
        let p = &self.pattern;
        let hd = d / self.heads;
        let scale = 1.0 / (hd as f32).sqrt();
        let mut gq = vec![0f32; q.len()];
        let mut gk = vec![0f32; k.len()];
        let mut gv = vec![0f32; v.len()];
        let mut w = Vec::new();
        let mut da = Vec::new();
        for i in 0..p.rows() {
            for h in 0..self.heads {
                self.weights(q, k, d, i, h, scale, &mut w);
                let goi = &go[i * d + h * hd..i * d + (h + 1) * hd];
                da.clear();
                let mut dot_sum = 0f32;
                for (e, &a) in p.range(i).zip(w.iter()) {
                    let j = p.keys[e] as usize;
                    let vj = &v[j * d + h * hd..j * d + (h + 1) * hd];
                    let gvj = &mut gv[j * d + h * hd..j * d + (h + 1) * hd];
                    let mut s = 0f32;
                    for t in 0..hd {
                        s += goi[t] * vj[t];
                        gvj[t] += a * goi[t];
                    }
                    da.push(s);
                    dot_sum += a * s;
                }
                if !p.qk[i] {
                    continue;
                }
                let qi_off = i * d + h * hd;
                for (n, e) in p.range(i).enumerate() {
                    let ds = w[n] * (da[n] - dot_sum) * scale;
                    if ds == 0.0 {
                        continue;
                    }
                    let j = p.keys[e] as usize;
                    let koff = j * d + h * hd;
                    for t in 0..hd {
                        gq[qi_off + t] += ds * k[koff + t];
                        gk[koff + t] += ds * q[qi_off + t];
                    }
                }
            }
        }
        (gq, gk, gv)
    }
}

impl CustomOp3 for CsrAttention {
    fn name(&self) -> &'static str {
        "csr-attention"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let (rows, d) = l1.shape().dims2()?;
        let (nk, dk) = l2.shape().dims2()?;
        let (nv, dv) = l3.shape().dims2()?;
        if rows != self.pattern.rows() || nk != self.pattern.n_keys || nv != nk || dk != d || dv != d {
            candle_core::bail!(
                "csr attention: q {rows}x{d}, k {nk}x{dk}, v {nv}x{dv} against a pattern of {} rows, {} keys",
                self.pattern.rows(),
                self.pattern.n_keys
            );
        }
        let out = match (s1, s2, s3) {
            (CpuStorage::F64(a), CpuStorage::F64(b), CpuStorage::F64(c)) => {
                CpuStorage::F64(self.forward_slices(contiguous(a, l1)?, contiguous(b, l2)?, contiguous(c, l3)?, d))
            }
            _ => CpuStorage::F32(self.forward_slices(slice(s1, l1)?, slice(s2, l2)?, slice(s3, l3)?, d)),
        };
        Ok((out, Shape::from((rows, d))))
    }

    fn bwd(
        &self,
        q: &Tensor,
        k: &Tensor,
        v: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let flat = |t: &Tensor| t.contiguous()?.flatten_all()?.to_vec1::<f32>();
        let d = q.dim(1)?;
        let (gq, gk, gv) = self.backward_slices(&flat(q)?, &flat(k)?, &flat(v)?, &flat(grad)?, d);
        let dev = q.device();
        Ok((
            Some(Tensor::from_vec(gq, q.shape(), dev)?),
            Some(Tensor::from_vec(gk, k.shape(), dev)?),
            Some(Tensor::from_vec(gv, v.shape(), dev)?),
        ))
    }
}

/// Applies [`CsrAttention`] to tensors.
pub fn csr_attention(q: &Tensor, k: &Tensor, v: &Tensor, pattern: &Arc<AttnPattern>, heads: usize) -> Result<Tensor> {
    q.contiguous()?.apply_op3_arc(
        &k.contiguous()?,
        &v.contiguous()?,
        Arc::new(Box::new(CsrAttention { pattern: pattern.clone(), heads })),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// The hand-written backward against central finite differences (in f64 around f32
    /// evaluations), on a pattern with listed rows, a bias row and a fully masked row.
    #[test]
    fn backward_matches_finite_differences() {
        let (rows, nk, d, heads) = (4, 5, 8, 2);
        let mut p = AttnPattern::new(nk);
        p.push_row([(0, 0.0), (2, 0.0), (3, 0.0)], true);
        p.push_row([(1, 0.0), (4, 0.3_f64.ln())], true);
        p.push_row((0..nk as u32).map(|j| (j, ((j + 1) as f64).ln())), false);
        p.push_row([(4, 0.0)], true);
        let op = CsrAttention { pattern: Arc::new(p), heads };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut r = |n: usize| (0..n).map(|_| rng.random_range(-1.0f32..1.0)).collect::<Vec<f32>>();
        let (q, k, v, go) = (r(rows * d), r(nk * d), r(nk * d), r(rows * d));
        let (gq, gk, gv) = op.backward_slices(&q, &k, &v, &go, d);
        let loss = |q: &[f32], k: &[f32], v: &[f32]| -> f64 {
            op.forward_slices(q, k, v, d).iter().zip(&go).map(|(a, b)| (*a as f64) * (*b as f64)).sum()
        };
        let eps = 1e-2f32;
        let check = |which: usize, g: &[f32]| {
            for i in 0..g.len() {
                let (mut qp, mut kp, mut vp) = (q.clone(), k.clone(), v.clone());
                let (mut qm, mut km, mut vm) = (q.clone(), k.clone(), v.clone());
                match which {
                    0 => {
                        qp[i] += eps;
                        qm[i] -= eps;
                    }
                    1 => {
                        kp[i] += eps;
                        km[i] -= eps;
                    }
                    _ => {
                        vp[i] += eps;
                        vm[i] -= eps;
                    }
                }
                let fd = (loss(&qp, &kp, &vp) - loss(&qm, &km, &vm)) / (2.0 * eps as f64);
                assert!(
                    (fd - g[i] as f64).abs() < 2e-3,
                    "input {which} element {i}: finite difference {fd}, backward {}",
                    g[i]
                );
            }
        };
        check(0, &gq);
        check(1, &gk);
        check(2, &gv);
        // The fully masked row does not depend on its query.
        assert!(gq[2 * d..3 * d].iter().all(|&x| x == 0.0));
    }
}
