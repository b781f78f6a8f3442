//! Neighbour-list (CSR) attention: the encoders' masks are graph adjacencies, so each query
//! only needs the scores of its unmasked keys.
//!
//! Equivalence with the dense reference formulation (scores of masked keys set to −1e8, then
//! softmax over all keys): in float32, exp(−1e8 − max) is exactly 0 whenever the row has at
//! least one unmasked key, so dropping masked keys changes nothing but summation order. A row
//! with no unmasked key has all scores equal to −1e8 and becomes uniform over **all** keys;
//! that case is handled by the mean of V over every key.

/// A row-compressed list of the unmasked (query, key) pairs.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Csr {
    /// `offsets[i]..offsets[i+1]` indexes `indices` for row i (len = rows + 1).
    pub offsets: Vec<u32>,
    /// Key indices, ascending within a row.
    pub indices: Vec<u32>,
    /// Number of key columns.
    pub cols: usize,
    /// Multiplicity of each key column when the columns stand for groups of identical nodes
    /// (see [`super::compress::CompressedGraph`]); `None` = every column counts once. Only the
    /// uniform fallback of fully masked rows reads it: listed neighbours are already repeated.
    pub key_weights: Option<Vec<f32>>,
}

impl Csr {
    /// Build from adjacency lists (one list per query row); checks every index is < `cols`.
    pub fn from_lists(lists: &[Vec<u32>], cols: usize) -> Result<Csr, String> {
        let mut offsets = Vec::with_capacity(lists.len() + 1);
        let total: usize = lists.iter().map(Vec::len).sum();
        let mut indices = Vec::with_capacity(total);
        offsets.push(0);
        for (i, l) in lists.iter().enumerate() {
            for &j in l {
                if j as usize >= cols {
                    return Err(format!("adjacency row {i} lists node {j}, but there are only {cols} nodes"));
                }
                indices.push(j);
            }
            offsets.push(indices.len() as u32);
        }
        Ok(Csr { key_weights: None, offsets, indices, cols })
    }

    pub fn rows(&self) -> usize {
        self.offsets.len() - 1
    }

    pub fn row(&self, i: usize) -> &[u32] {
        &self.indices[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }

    pub fn nnz(&self) -> usize {
        self.indices.len()
    }

    /// The dense 0/1 mask (1 = masked), row-major rows × cols, as the reference feeds it.
    pub fn dense_mask(&self) -> Vec<u8> {
        let mut m = vec![1u8; self.rows() * self.cols];
        for i in 0..self.rows() {
            for &j in self.row(i) {
                m[i * self.cols + j as usize] = 0;
            }
        }
        m
    }
}

/// Multi-head attention restricted to the CSR pattern.
///
/// `q` is rows × d, `k` and `v` are cols × d (row-major, head h in columns h·hd..(h+1)·hd);
/// returns rows × d with the heads concatenated head-major (before the output projection).
pub fn sparse_attention(q: &[f32], k: &[f32], v: &[f32], adj: &Csr, heads: usize, scale: f32) -> Vec<f32> {
    let d = q.len() / adj.rows().max(1);
    if heads == 8 && d == 128 {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2 (checked just above).
                return unsafe { sparse_8x16_avx2(q, k, v, adj, scale) };
            }
        }
        return sparse_8x16(q, k, v, adj, scale);
    }
    sparse_generic(q, k, v, adj, heads, scale)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn sparse_8x16_avx2(q: &[f32], k: &[f32], v: &[f32], adj: &Csr, scale: f32) -> Vec<f32> {
    sparse_8x16(q, k, v, adj, scale)
}

/// The 8-head × 16 case with keys re-laid "t-major" (index t·8 + h), so that the 8 head
/// scores of one (query, key) pair are 16 eight-wide multiply-adds. The per-head sums run over
/// t in the same order as the generic code, so both give identical results.
#[inline(always)]
fn sparse_8x16(q: &[f32], k: &[f32], v: &[f32], adj: &Csr, scale: f32) -> Vec<f32> {
    const H: usize = 8;
    const T: usize = 16;
    const D: usize = H * T;
    let rows = adj.rows();
    let cols = adj.cols;
    let mut kp = vec![0f32; cols * D];
    for j in 0..cols {
        for h in 0..H {
            for t in 0..T {
                kp[j * D + t * H + h] = k[j * D + h * T + t];
            }
        }
    }
    let mut out = vec![0f32; rows * D];
    let mut vmean: Option<Vec<f32>> = None;
    let max_deg = (0..rows).map(|i| adj.row(i).len()).max().unwrap_or(0);
    let mut scores = vec![[0f32; H]; max_deg];
    for i in 0..rows {
        let nb = adj.row(i);
        let o = &mut out[i * D..(i + 1) * D];
        if nb.is_empty() {
            let m = vmean.get_or_insert_with(|| column_mean(v, cols, D, adj.key_weights.as_deref()));
            o.copy_from_slice(m);
            continue;
        }
        let mut qp = [0f32; D];
        for h in 0..H {
            for t in 0..T {
                qp[t * H + h] = q[i * D + h * T + t];
            }
        }
        let mut maxs = [f32::NEG_INFINITY; H];
        for (jj, &j) in nb.iter().enumerate() {
            let kj = &kp[j as usize * D..(j as usize + 1) * D];
            let mut s = [0f32; H];
            for t in 0..T {
                for h in 0..H {
                    s[h] += qp[t * H + h] * kj[t * H + h];
                }
            }
            for h in 0..H {
                s[h] *= scale;
                maxs[h] = if s[h] > maxs[h] { s[h] } else { maxs[h] };
            }
            scores[jj] = s;
        }
        let mut sums = [0f32; H];
        for s in scores[..nb.len()].iter_mut() {
            for h in 0..H {
                s[h] = super::kernels::fast_exp(s[h] - maxs[h]);
                sums[h] += s[h];
            }
        }
        let mut inv = [0f32; H];
        for h in 0..H {
            inv[h] = 1.0 / sums[h];
        }
        for (jj, &j) in nb.iter().enumerate() {
            let vj = &v[j as usize * D..(j as usize + 1) * D];
            for h in 0..H {
                let w = scores[jj][h] * inv[h];
                for t in 0..T {
                    o[h * T + t] += w * vj[h * T + t];
                }
            }
        }
    }
    out
}

/// [`sparse_attention`] for any head count: the plain loop the specialised kernel must match.
pub fn sparse_generic(q: &[f32], k: &[f32], v: &[f32], adj: &Csr, heads: usize, scale: f32) -> Vec<f32> {
    let rows = adj.rows();
    let d = q.len() / rows.max(1);
    let hd = d / heads;
    let mut out = vec![0f32; rows * d];
    let mut vmean: Option<Vec<f32>> = None;
    let max_deg = (0..rows).map(|i| adj.row(i).len()).max().unwrap_or(0);
    let mut scores = vec![0f32; max_deg * heads];
    let mut maxs = vec![0f32; heads];
    let mut sums = vec![0f32; heads];
    for i in 0..rows {
        let nb = adj.row(i);
        let o = &mut out[i * d..(i + 1) * d];
        if nb.is_empty() {
            let m = vmean.get_or_insert_with(|| column_mean(v, adj.cols, d, adj.key_weights.as_deref()));
            o.copy_from_slice(m);
            continue;
        }
        let qi = &q[i * d..(i + 1) * d];
        for (jj, &j) in nb.iter().enumerate() {
            let kj = &k[j as usize * d..(j as usize + 1) * d];
            for h in 0..heads {
                let a = &qi[h * hd..(h + 1) * hd];
                let b = &kj[h * hd..(h + 1) * hd];
                let mut s = 0f32;
                for t in 0..hd {
                    s += a[t] * b[t];
                }
                scores[jj * heads + h] = s * scale;
            }
        }
        let sc = &mut scores[..nb.len() * heads];
        maxs.fill(f32::NEG_INFINITY);
        for row in sc.chunks_exact(heads) {
            for h in 0..heads {
                maxs[h] = maxs[h].max(row[h]);
            }
        }
        sums.fill(0.0);
        for row in sc.chunks_exact_mut(heads) {
            for h in 0..heads {
                let e = super::kernels::fast_exp(row[h] - maxs[h]);
                row[h] = e;
                sums[h] += e;
            }
        }
        for s in sums.iter_mut() {
            *s = 1.0 / *s;
        }
        for (jj, &j) in nb.iter().enumerate() {
            let vj = &v[j as usize * d..(j as usize + 1) * d];
            for h in 0..heads {
                let w = sc[jj * heads + h] * sums[h];
                let oh = &mut o[h * hd..(h + 1) * hd];
                let vh = &vj[h * hd..(h + 1) * hd];
                for t in 0..hd {
                    oh[t] += w * vh[t];
                }
            }
        }
    }
    out
}

/// (Weighted) mean of the rows of `v`, accumulated in f64: a long f32 running sum over ~650
/// rows drifts by ~1e-5, more than the dense softmax-then-GEMM formulation does.
fn column_mean(v: &[f32], rows: usize, d: usize, weights: Option<&[f32]>) -> Vec<f32> {
    let mut m = vec![0f64; d];
    let mut total = 0f64;
    for r in 0..rows {
        let w = weights.map_or(1.0, |w| w[r] as f64);
        total += w;
        for (a, b) in m.iter_mut().zip(&v[r * d..(r + 1) * d]) {
            *a += w * *b as f64;
        }
    }
    m.iter().map(|x| (x / total) as f32).collect()
}

/// Multiply-adds of [`sparse_attention`] (scores and weighted sum), for FLOP reports.
pub fn sparse_attention_flops(adj: &Csr, d: usize) -> u64 {
    4 * adj.nnz() as u64 * d as u64
}
