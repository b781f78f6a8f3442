//! Hand-written CPU kernels where candle's element-wise ops are scalar and memory-bound:
//! a vectorisable exp and an unmasked (all-keys) attention that never materialises the
//! (heads, nq, nk) score tensor.

/// exp(x) for float32, branch-free so that loops over slices auto-vectorise.
///
/// Cody–Waite range reduction x = k·ln2 + r, |r| ≤ ln2/2, then a degree-6 polynomial for
/// e^r and 2^k assembled in the exponent bits. Relative error ≤ 2 ulp on [−87, 88];
/// inputs below −87 return ≈ 1e-38 instead of a denormal or 0 (harmless inside a softmax,
/// where such terms are below float32 resolution of the sum anyway).
#[inline(always)]
pub fn fast_exp(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    // round to nearest via the 1.5·2^23 trick: vectorises on every x86 level (no roundps)
    const SHIFT: f32 = 12_582_912.0;
    #[allow(clippy::manual_clamp)] // max/min: NaN-tolerant and branch-free, unlike clamp's check
    let x = x.max(-87.0).min(88.0);
    let k = (x * LOG2E + SHIFT) - SHIFT;
    let r = x - k * LN2_HI - k * LN2_LO;
    // e^r ≈ 1 + r + r²·P(r) (Cephes expf coefficients)
    let p = 1.987_569_1e-4f32;
    let p = p * r + 1.398_199_9e-3;
    let p = p * r + 8.333_452e-3;
    let p = p * r + 4.166_579_6e-2;
    let p = p * r + 1.666_666_5e-1;
    let p = p * r + 0.5;
    let er = p * r * r + r + 1.0;
    // SAFETY: k is integral and within [−126, 127] after the clamp, so the conversion is exact
    // (the checked `as` conversion would stop the loop from vectorising).
    let ki: i32 = unsafe { k.to_int_unchecked() };
    let bits = ((ki + 127) as u32) << 23;
    er * f32::from_bits(bits)
}

/// Multi-head attention of every query over every key (no mask), head-major in and out.
///
/// q: nq × d, k, v: nk × d (row-major, head h in columns h·hd..(h+1)·hd); returns nq × d.
/// Per head, Kᵀ and V are packed once so that the score row of one query is `hd` AXPYs over
/// nk contiguous floats and the weighted sum is nk FMAs of one hd-wide row: both vectorise,
/// and the working set (2·nk·hd floats) stays in L2. Reductions use 16 fixed lanes, so the
/// result does not depend on the SIMD width the CPU offers.
///
/// `key_counts`, when given, is the multiplicity of each key (a row standing for several
/// identical nodes): its softmax term is counted that many times.
#[allow(clippy::too_many_arguments)]
pub fn full_attention(
    q: &[f32],
    k: &[f32],
    v: &[f32],
    nq: usize,
    nk: usize,
    heads: usize,
    scale: f32,
    key_counts: Option<&[f32]>,
) -> Vec<f32> {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            return unsafe { full_attention_avx2(q, k, v, nq, nk, heads, scale, key_counts) };
        }
    }
    full_attention_generic(q, k, v, nq, nk, heads, scale, key_counts)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
unsafe fn full_attention_avx2(
    q: &[f32],
    k: &[f32],
    v: &[f32],
    nq: usize,
    nk: usize,
    heads: usize,
    scale: f32,
    key_counts: Option<&[f32]>,
) -> Vec<f32> {
    full_attention_generic(q, k, v, nq, nk, heads, scale, key_counts)
}

const LANES: usize = 16;

/// Sum with 16 independent lanes, then a fixed pairwise combine.
#[inline(always)]
pub fn lane_sum(x: &[f32]) -> f32 {
    let mut acc = [0f32; LANES];
    let chunks = x.chunks_exact(LANES);
    let rest = chunks.remainder();
    for c in chunks {
        for l in 0..LANES {
            acc[l] += c[l];
        }
    }
    for (l, &r) in rest.iter().enumerate() {
        acc[l] += r;
    }
    let mut w = LANES;
    while w > 1 {
        w /= 2;
        for l in 0..w {
            acc[l] += acc[l + w];
        }
    }
    acc[0]
}

/// Maximum with 16 independent lanes.
#[inline(always)]
pub fn lane_max(x: &[f32]) -> f32 {
    let mut acc = [f32::NEG_INFINITY; LANES];
    let chunks = x.chunks_exact(LANES);
    let rest = chunks.remainder();
    for c in chunks {
        for l in 0..LANES {
            acc[l] = if c[l] > acc[l] { c[l] } else { acc[l] };
        }
    }
    for (l, &r) in rest.iter().enumerate() {
        acc[l] = if r > acc[l] { r } else { acc[l] };
    }
    acc.iter().copied().fold(f32::NEG_INFINITY, f32::max)
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn full_attention_generic(
    q: &[f32],
    k: &[f32],
    v: &[f32],
    nq: usize,
    nk: usize,
    heads: usize,
    scale: f32,
    key_counts: Option<&[f32]>,
) -> Vec<f32> {
    let d = q.len() / nq.max(1);
    let hd = d / heads;
    let mut out = vec![0f32; nq * d];
    // Kᵀ rows padded to a multiple of the score block; padded lanes are never read back.
    let nkp = nk.div_ceil(SCORE_BLOCK) * SCORE_BLOCK;
    let mut kt = vec![0f32; hd * nkp];
    let mut vh = vec![0f32; nk * hd];
    let mut s = vec![0f32; nkp];
    let mut qs = vec![0f32; hd];
    for h in 0..heads {
        for j in 0..nk {
            for t in 0..hd {
                kt[t * nkp + j] = k[j * d + h * hd + t];
                vh[j * hd + t] = v[j * d + h * hd + t];
            }
        }
        for i in 0..nq {
            for t in 0..hd {
                qs[t] = q[i * d + h * hd + t] * scale;
            }
            scores_block(&qs, &kt, nkp, &mut s);
            let s = &mut s[..nk];
            let m = lane_max(s);
            match key_counts {
                None => {
                    for a in s.iter_mut() {
                        *a = fast_exp(*a - m);
                    }
                }
                Some(c) => {
                    for (a, &c) in s.iter_mut().zip(c) {
                        *a = c * fast_exp(*a - m);
                    }
                }
            }
            let sum = lane_sum(s);
            let o = &mut out[i * d + h * hd..i * d + (h + 1) * hd];
            weighted_rows(s, &vh, hd, o);
            let inv = 1.0 / sum;
            for a in o.iter_mut() {
                *a *= inv;
            }
        }
    }
    out
}

const SCORE_BLOCK: usize = 32;

/// s[j] = Σ_t qs[t]·kt[t][j] for all (padded) j, 32 keys at a time so that the partial sums
/// stay in registers while the hd rows of Kᵀ stream through.
#[inline(always)]
fn scores_block(qs: &[f32], kt: &[f32], nkp: usize, s: &mut [f32]) {
    for c in (0..nkp).step_by(SCORE_BLOCK) {
        let mut acc = [0f32; SCORE_BLOCK];
        for (t, &qt) in qs.iter().enumerate() {
            let row = &kt[t * nkp + c..t * nkp + c + SCORE_BLOCK];
            for l in 0..SCORE_BLOCK {
                acc[l] += qt * row[l];
            }
        }
        s[c..c + SCORE_BLOCK].copy_from_slice(&acc);
    }
}

/// o = Σ_j p[j]·rows[j] for rows of width hd (≤ 32), with 4 independent accumulators so that
/// the FMA latency chain does not serialise the loop.
#[inline(always)]
fn weighted_rows(p: &[f32], rows: &[f32], hd: usize, o: &mut [f32]) {
    if hd == 16 {
        let mut a = [[0f32; 16]; 4];
        let n4 = p.len() / 4 * 4;
        let mut j = 0;
        while j < n4 {
            for u in 0..4 {
                let r = &rows[(j + u) * 16..(j + u + 1) * 16];
                let w = p[j + u];
                for t in 0..16 {
                    a[u][t] += w * r[t];
                }
            }
            j += 4;
        }
        while j < p.len() {
            let r = &rows[j * 16..(j + 1) * 16];
            for t in 0..16 {
                a[0][t] += p[j] * r[t];
            }
            j += 1;
        }
        for t in 0..16 {
            o[t] = (a[0][t] + a[1][t]) + (a[2][t] + a[3][t]);
        }
    } else {
        o.fill(0.0);
        for (j, &w) in p.iter().enumerate() {
            for (a, b) in o.iter_mut().zip(&rows[j * hd..(j + 1) * hd]) {
                *a += w * *b;
            }
        }
    }
}

/// FLOPs of [`full_attention`] (scores and weighted sum; multiply-add = 2).
#[allow(dead_code)]
pub fn full_attention_flops(nq: usize, nk: usize, d: usize) -> u64 {
    4 * nq as u64 * nk as u64 * d as u64
}
