//! Inference matrix products over weights packed once at load time, with the bias, ReLU and
//! residual add fused into the store.
//!
//! Why: the network's weights never change at inference, yet candle's GEMM re-packs the weight
//! operand on every call and each bias add, ReLU and residual add is one more pass over the
//! activations (and one more allocation). Here the weight matrix (k, n) is split once into
//! column panels of [`NB`] contiguous floats per k, so the kernel streams a panel straight from
//! memory and broadcasts the activations.
//!
//! Results are bit-identical to candle's CPU matmul (gemm 0.19) followed by candle's
//! `broadcast_add`, `relu` and `+`: for a depth k ≤ 512, gemm computes every output element as
//! one fused-multiply-add chain over k in ascending order, starting from +0, in a single depth
//! block (`kernel_params`: kc = min(max(…, 512), k)), and stores it unscaled; the kernels below
//! do exactly that, whatever the vector width, so the element-wise epilogue then rounds the
//! same values. Matrices with fewer than 2 rows (gemm takes its matrix-vector path there, with
//! another summation order), a depth below 3 (its vector-vector path) or above 512, or a
//! machine without AVX2 + FMA go through candle. A unit test compares the two bit for bit.
//! The result of an element does not depend on how rows are split over threads.

use candle_core::{Device, Result, Tensor};

/// Columns per packed panel.
pub const NB: usize = 32;
/// Deepest k computed here (gemm splits deeper products into depth blocks).
const MAX_K: usize = 512;

/// A (k, n) row-major weight matrix in column panels: panel p holds, for each k, the NB
/// columns p·NB..(p+1)·NB.
#[derive(Clone)]
pub struct Packed {
    pub k: usize,
    pub n: usize,
    data: Vec<f32>,
    /// The matrix as a tensor, for the candle fallback.
    tensor: Tensor,
}

impl std::fmt::Debug for Packed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Packed({}×{})", self.k, self.n)
    }
}

/// What is applied to each product element before it is stored, in this order:
/// `+ bias[j]`, ReLU, `residual[i][j] +`.
#[derive(Clone, Copy, Default)]
pub struct Epilogue<'a> {
    pub bias: Option<&'a [f32]>,
    pub relu: bool,
    pub residual: Option<&'a [f32]>,
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Isa {
    Avx512,
    Avx2Fma,
    None,
}

fn isa() -> Isa {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx512f") {
            return Isa::Avx512;
        }
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            return Isa::Avx2Fma;
        }
    }
    Isa::None
}

impl Packed {
    /// Packs a contiguous (k, n) f32 tensor.
    pub fn new(w: &Tensor) -> Result<Packed> {
        let (k, n) = w.dims2()?;
        let tensor = w.contiguous()?;
        let flat = tensor.flatten_all()?.to_vec1::<f32>()?;
        let panels = n.div_ceil(NB);
        let mut data = vec![0f32; panels * k * NB];
        for p in 0..panels {
            let c0 = p * NB;
            let w = NB.min(n - c0);
            for kk in 0..k {
                data[(p * k + kk) * NB..(p * k + kk) * NB + w].copy_from_slice(&flat[kk * n + c0..kk * n + c0 + w]);
            }
        }
        Ok(Packed { k, n, data, tensor })
    }

    fn fast(&self, rows: usize) -> bool {
        rows >= 2 && (3..=MAX_K).contains(&self.k) && isa() != Isa::None
    }

    /// `epilogue(x · W)` for x (rows, k) row-major; returns (rows, n) row-major.
    pub fn matmul(&self, x: &[f32], rows: usize, epi: Epilogue) -> Result<Vec<f32>> {
        assert_eq!(x.len(), rows * self.k, "matmul: x is not rows × k");
        if let Some(b) = epi.bias {
            assert_eq!(b.len(), self.n);
        }
        if let Some(r) = epi.residual {
            assert_eq!(r.len(), rows * self.n);
        }
        if !self.fast(rows) {
            return self.candle(x, rows, epi);
        }
        let len = rows * self.n;
        // Not zero-filled: the kernels write every element (full tiles, row remainders and the
        // tail columns), and only then is the length set.
        let mut out: Vec<f32> = Vec::with_capacity(len);
        let base = out.as_mut_ptr() as usize;
        let threads = threads();
        let work = rows * self.k * self.n;
        if threads > 1 && work >= 1 << 21 {
            use rayon::prelude::*;
            let chunk = rows.div_ceil(threads).div_ceil(ROW_TILE) * ROW_TILE;
            (0..rows.div_ceil(chunk)).into_par_iter().for_each(|c| {
                let r0 = c * chunk;
                let r = chunk.min(rows - r0);
                // SAFETY: the chunks are disjoint row ranges r0..r0 + r of the allocation's
                // rows × n floats.
                unsafe {
                    let o = (base as *mut f32).add(r0 * self.n);
                    self.run(isa(), &x[r0 * self.k..(r0 + r) * self.k], r, epi, r0, o);
                }
            });
        } else {
            // SAFETY: the allocation has room for rows × n floats.
            unsafe { self.run(isa(), x, rows, epi, 0, out.as_mut_ptr()) };
        }
        // SAFETY: every one of the rows × n elements has been written above.
        unsafe { out.set_len(len) };
        Ok(out)
    }

    /// Rows `row0..row0 + rows` of the product into `out`.
    ///
    /// # Safety
    /// `out` is valid for writes of rows × n floats, and the CPU supports `isa` (a kernel
    /// that [`isa`] reports, or AVX2 + FMA where it reports AVX-512).
    unsafe fn run(&self, isa: Isa, x: &[f32], rows: usize, epi: Epilogue, row0: usize, out: *mut f32) {
        match isa {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: the CPU supports the kernel (the caller's promise); every index stays
            // inside x (rows × k), the panels (panels × k × NB), the bias (n), the residual
            // ((row0 + rows) × n) and out (rows × n).
            Isa::Avx512 => unsafe { x86::run_avx512(self, x, rows, epi, row0, out) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as above.
            Isa::Avx2Fma => unsafe { x86::run_avx2(self, x, rows, epi, row0, out) },
            _ => unreachable!("fast path without a kernel"),
        }
    }

    /// The reference computation: candle's matmul and element-wise ops.
    fn candle(&self, x: &[f32], rows: usize, epi: Epilogue) -> Result<Vec<f32>> {
        let dev = Device::Cpu;
        let xt = Tensor::from_slice(x, (rows, self.k), &dev)?;
        let mut y = xt.matmul(&self.tensor)?;
        if let Some(b) = epi.bias {
            y = y.broadcast_add(&Tensor::from_slice(b, self.n, &dev)?)?;
        }
        if epi.relu {
            y = y.relu()?;
        }
        if let Some(r) = epi.residual {
            y = (Tensor::from_slice(r, (rows, self.n), &dev)? + y)?;
        }
        y.flatten_all()?.to_vec1::<f32>()
    }
}

/// Rows per micro-tile (both kernels handle any remainder).
const ROW_TILE: usize = 12;

/// Threads for one product: candle's rule (RAYON_NUM_THREADS, else all cores), read once.
fn threads() -> usize {
    static T: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *T.get_or_init(|| {
        std::env::var("RAYON_NUM_THREADS")
            .ok()
            .and_then(|s| s.parse::<usize>().ok())
            .filter(|&t| t > 0)
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
    })
}

#[inline(always)]
fn epilogue_scalar(v: f32, i: usize, j: usize, n: usize, epi: &Epilogue, row0: usize) -> f32 {
    let mut v = v;
    if let Some(b) = epi.bias {
        v += b[j];
    }
    if epi.relu {
        v = v.max(0f32);
    }
    if let Some(r) = epi.residual {
        v += r[(row0 + i) * n + j];
    }
    v
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{epilogue_scalar, Epilogue, Packed, NB, ROW_TILE};
    use std::arch::x86_64::*;

    /// One tile: MR rows × 32 columns (two zmm per row), depth k, then the epilogue.
    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx512f")]
    #[inline]
    unsafe fn tile512<const MR: usize>(
        x: *const f32,
        k: usize,
        w: *const f32,
        out: *mut f32,
        n: usize,
        col0: usize,
        i0: usize,
        epi: &Epilogue,
        row0: usize,
    ) {
        let mut a0 = [_mm512_setzero_ps(); MR];
        let mut a1 = [_mm512_setzero_ps(); MR];
        for kk in 0..k {
            let w0 = _mm512_loadu_ps(w.add(kk * NB));
            let w1 = _mm512_loadu_ps(w.add(kk * NB + 16));
            for r in 0..MR {
                let b = _mm512_set1_ps(*x.add(r * k + kk));
                a0[r] = _mm512_fmadd_ps(w0, b, a0[r]);
                a1[r] = _mm512_fmadd_ps(w1, b, a1[r]);
            }
        }
        let zero = _mm512_setzero_ps();
        for r in 0..MR {
            let mut v = [a0[r], a1[r]];
            for (h, v) in v.iter_mut().enumerate() {
                let c = col0 + 16 * h;
                if let Some(b) = epi.bias {
                    *v = _mm512_add_ps(*v, _mm512_loadu_ps(b.as_ptr().add(c)));
                }
                if epi.relu {
                    *v = _mm512_max_ps(*v, zero);
                }
                if let Some(res) = epi.residual {
                    *v = _mm512_add_ps(_mm512_loadu_ps(res.as_ptr().add((row0 + i0 + r) * n + c)), *v);
                }
                _mm512_storeu_ps(out.add((i0 + r) * n + c), *v);
            }
        }
    }

    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn run_avx512(p: &Packed, x: &[f32], rows: usize, epi: Epilogue, row0: usize, out: *mut f32) {
        let (k, n) = (p.k, p.n);
        let full = n / NB;
        for panel in 0..full {
            let w = p.data.as_ptr().add(panel * k * NB);
            let col0 = panel * NB;
            let mut i = 0;
            while i + ROW_TILE <= rows {
                tile512::<ROW_TILE>(x.as_ptr().add(i * k), k, w, out, n, col0, i, &epi, row0);
                i += ROW_TILE;
            }
            let xr = x.as_ptr().add(i * k);
            let o = out;
            match rows - i {
                0 => {}
                1 => tile512::<1>(xr, k, w, o, n, col0, i, &epi, row0),
                2 => tile512::<2>(xr, k, w, o, n, col0, i, &epi, row0),
                3 => tile512::<3>(xr, k, w, o, n, col0, i, &epi, row0),
                4 => tile512::<4>(xr, k, w, o, n, col0, i, &epi, row0),
                5 => tile512::<5>(xr, k, w, o, n, col0, i, &epi, row0),
                6 => tile512::<6>(xr, k, w, o, n, col0, i, &epi, row0),
                7 => tile512::<7>(xr, k, w, o, n, col0, i, &epi, row0),
                8 => tile512::<8>(xr, k, w, o, n, col0, i, &epi, row0),
                9 => tile512::<9>(xr, k, w, o, n, col0, i, &epi, row0),
                10 => tile512::<10>(xr, k, w, o, n, col0, i, &epi, row0),
                11 => tile512::<11>(xr, k, w, o, n, col0, i, &epi, row0),
                _ => unreachable!(),
            }
        }
        // A last half panel (n % 32 == 16): plain FMA chains, same order.
        if n % NB != 0 {
            tail(p, x, rows, epi, row0, out, full * NB);
        }
    }

    /// One tile: MR rows × 16 columns (two ymm per row) of a panel, from column `col0`.
    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    unsafe fn tile256<const MR: usize>(
        x: *const f32,
        k: usize,
        w: *const f32,
        out: *mut f32,
        n: usize,
        col0: usize,
        i0: usize,
        epi: &Epilogue,
        row0: usize,
    ) {
        let mut a0 = [_mm256_setzero_ps(); MR];
        let mut a1 = [_mm256_setzero_ps(); MR];
        for kk in 0..k {
            let w0 = _mm256_loadu_ps(w.add(kk * NB));
            let w1 = _mm256_loadu_ps(w.add(kk * NB + 8));
            for r in 0..MR {
                let b = _mm256_set1_ps(*x.add(r * k + kk));
                a0[r] = _mm256_fmadd_ps(w0, b, a0[r]);
                a1[r] = _mm256_fmadd_ps(w1, b, a1[r]);
            }
        }
        let zero = _mm256_setzero_ps();
        for r in 0..MR {
            let mut v = [a0[r], a1[r]];
            for (h, v) in v.iter_mut().enumerate() {
                let c = col0 + 8 * h;
                if let Some(b) = epi.bias {
                    *v = _mm256_add_ps(*v, _mm256_loadu_ps(b.as_ptr().add(c)));
                }
                if epi.relu {
                    *v = _mm256_max_ps(*v, zero);
                }
                if let Some(res) = epi.residual {
                    *v = _mm256_add_ps(_mm256_loadu_ps(res.as_ptr().add((row0 + i0 + r) * n + c)), *v);
                }
                _mm256_storeu_ps(out.add((i0 + r) * n + c), *v);
            }
        }
    }

    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn run_avx2(p: &Packed, x: &[f32], rows: usize, epi: Epilogue, row0: usize, out: *mut f32) {
        const MR: usize = 6;
        let (k, n) = (p.k, p.n);
        let full = n / NB;
        for panel in 0..full {
            for half in 0..2 {
                let w = p.data.as_ptr().add(panel * k * NB + 16 * half);
                let col0 = panel * NB + 16 * half;
                let mut i = 0;
                while i + MR <= rows {
                    tile256::<MR>(x.as_ptr().add(i * k), k, w, out, n, col0, i, &epi, row0);
                    i += MR;
                }
                let xr = x.as_ptr().add(i * k);
                let o = out;
                match rows - i {
                    0 => {}
                    1 => tile256::<1>(xr, k, w, o, n, col0, i, &epi, row0),
                    2 => tile256::<2>(xr, k, w, o, n, col0, i, &epi, row0),
                    3 => tile256::<3>(xr, k, w, o, n, col0, i, &epi, row0),
                    4 => tile256::<4>(xr, k, w, o, n, col0, i, &epi, row0),
                    5 => tile256::<5>(xr, k, w, o, n, col0, i, &epi, row0),
                    _ => unreachable!(),
                }
            }
        }
        if n % NB != 0 {
            tail(p, x, rows, epi, row0, out, full * NB);
        }
    }

    /// Columns `c0..n` (fewer than NB) with scalar FMA chains in the same order.
    ///
    /// # Safety
    /// `out` has room for rows × n floats.
    unsafe fn tail(p: &Packed, x: &[f32], rows: usize, epi: Epilogue, row0: usize, out: *mut f32, c0: usize) {
        let (k, n) = (p.k, p.n);
        let w = &p.data[(c0 / NB) * k * NB..];
        for i in 0..rows {
            for j in c0..n {
                let mut acc = 0f32;
                for kk in 0..k {
                    acc = w[kk * NB + (j - c0)].mul_add(x[i * k + kk], acc);
                }
                out.add(i * n + j).write(epilogue_scalar(acc, i, j, n, &epi, row0));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn random(len: usize, rng: &mut rand_chacha::ChaCha8Rng) -> Vec<f32> {
        (0..len).map(|_| rng.random_range(-1.0f32..1.0)).collect()
    }

    /// Bit-for-bit equal to candle's matmul + broadcast_add + relu + residual add, for the
    /// shapes of the network and odd ones (row remainders, half panels).
    #[test]
    fn packed_products_equal_candle_bit_for_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let dev = Device::Cpu;
        for &(k, n) in
            &[(9, 128), (128, 128), (128, 384), (128, 512), (512, 128), (256, 128), (128, 256), (64, 48), (3, 16)]
        {
            let w = Tensor::from_vec(random(k * n, &mut rng), (k, n), &dev).unwrap();
            let p = Packed::new(&w).unwrap();
            let bias = random(n, &mut rng);
            for rows in [1usize, 2, 3, 5, 11, 12, 13, 25, 37, 300, 613] {
                let x = random(rows * k, &mut rng);
                let res = random(rows * n, &mut rng);
                for (b, relu, r) in [
                    (false, false, false),
                    (true, false, false),
                    (true, true, false),
                    (true, false, true),
                    (false, false, true),
                ] {
                    let epi = Epilogue { bias: b.then_some(&bias[..]), relu, residual: r.then_some(&res[..]) };
                    let fast = p.matmul(&x, rows, epi).unwrap();
                    let reference = p.candle(&x, rows, epi).unwrap();
                    let same = fast.iter().zip(&reference).all(|(a, b)| a.to_bits() == b.to_bits());
                    assert!(same, "k {k} n {n} rows {rows} bias {b} relu {relu} residual {r}");
                    // The AVX2 kernel too, where the machine has AVX-512 and it would not be
                    // chosen.
                    if rows >= 2 && isa() == Isa::Avx512 {
                        let mut o = vec![0f32; rows * n];
                        // SAFETY: o holds rows × n floats; an AVX-512 machine has AVX2 + FMA.
                        unsafe { p.run(Isa::Avx2Fma, &x, rows, epi, 0, o.as_mut_ptr()) };
                        assert!(
                            o.iter().zip(&reference).all(|(a, b)| a.to_bits() == b.to_bits()),
                            "avx2: k {k} n {n} rows {rows}"
                        );
                    }
                }
            }
        }
    }
}
