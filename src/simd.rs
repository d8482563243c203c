//! Wider vector instructions where the CPU has them, chosen at run time.
//!
//! The crate is built for baseline x86-64 (SSE2, four floats a vector, no
//! gather), so it runs on any x86-64 machine. A few measured hot loops are
//! compiled a second time with a wider instruction set and called when the
//! CPU has it (`is_x86_feature_detected!`, a cached load): the row loops of
//! rendering and of calibration (AVX2: eight floats a vector), and the PNG
//! deflate's bit writer and PIZ's Huffman loops (BMI2: shifts by any
//! register). Both versions run the same operations in the same order
//! (AVX2 alone enables no fused multiply-add, and nothing is reassociated),
//! so they give the same bits; tests compare them. The EXR decoders
//! (`src/input/exr_codec`) also have kernels written with intrinsics: half
//! to f32 by F16C, ZIP's predictor by SSE2, PIZ's two finest wavelet levels
//! by AVX2, each tested against its scalar loop. The 8-bit quantiser has
//! no AVX2 version (docs/bench.md says why). The crate's only
//! `unsafe` is those calls behind the detection and those kernels' loads
//! and stores, each with its reason.

/// Proof that this CPU has AVX2: only [`Avx2::detect`] makes one, so code
/// that holds one may call a function compiled with
/// `#[target_feature(enable = "avx2")]`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Avx2(());

impl Avx2 {
    /// The token, when this CPU has AVX2 (run-time detection, cached).
    #[inline]
    pub(crate) fn detect() -> Option<Avx2> {
        avx2().then_some(Avx2(()))
    }
}

/// Proof that this CPU has BMI1, BMI2 and LZCNT: only [`Bmi2::detect`]
/// makes one.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Bmi2(());

impl Bmi2 {
    /// The token, when this CPU has BMI1, BMI2 and LZCNT.
    #[inline]
    pub(crate) fn detect() -> Option<Bmi2> {
        bmi2().then_some(Bmi2(()))
    }
}

/// Proof that this CPU has F16C and AVX (half-float conversion): only
/// [`F16c::detect`] makes one.
#[derive(Debug, Clone, Copy)]
pub(crate) struct F16c(());

impl F16c {
    /// The token, when this CPU has F16C and AVX.
    #[inline]
    pub(crate) fn detect() -> Option<F16c> {
        #[cfg(target_arch = "x86_64")]
        {
            (std::is_x86_feature_detected!("f16c") && std::is_x86_feature_detected!("avx"))
                .then_some(F16c(()))
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            None
        }
    }
}

/// Whether this CPU runs AVX2 (always false off x86-64).
#[inline]
fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Whether this CPU has BMI1, BMI2 and LZCNT (always false off x86-64).
#[inline]
fn bmi2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("bmi1")
            && std::is_x86_feature_detected!("bmi2")
            && std::is_x86_feature_detected!("lzcnt")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// `Σ term(chunk, k)` over eight-wide chunks, accumulated in f64 over eight
/// independent lanes so the compiler can vectorise it: one running sum is a
/// chain of dependent adds (docs/bench.md has what it saved).
#[inline(always)]
fn lane_sum<I: Iterator>(chunks: I, term: impl Fn(&I::Item, usize) -> f64) -> f64 {
    let mut acc = [0.0f64; 8];
    for c in chunks {
        for (k, a) in acc.iter_mut().enumerate() {
            *a += term(&c, k);
        }
    }
    acc.iter().sum()
}

/// `Σ v` in f64 ([`lane_sum`]).
#[inline]
pub(crate) fn sum_f64(v: &[f32]) -> f64 {
    let c = v.chunks_exact(8);
    let tail: f64 = c.remainder().iter().map(|&x| x as f64).sum();
    lane_sum(c, |c, k| c[k] as f64) + tail
}

/// `Σ a·b` in f64 ([`lane_sum`]).
#[inline]
pub(crate) fn dot_f64(a: &[f32], b: &[f32]) -> f64 {
    let (ac, bc) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f64 = ac.remainder().iter().zip(bc.remainder()).map(|(&x, &y)| x as f64 * y as f64).sum();
    lane_sum(ac.zip(bc), |(x, y), k| x[k] as f64 * y[k] as f64) + tail
}

/// Smallest and largest of `v` (∞ and 0 when empty), over eight independent
/// lanes so the compiler can vectorise it (the luminance is finite and ≥ 0,
/// so lane order does not change the result).
pub(crate) fn min_max(v: &[f32]) -> (f32, f32) {
    const LANES: usize = 8;
    let (mut lo, mut hi) = ([f32::INFINITY; LANES], [0.0f32; LANES]);
    let chunks = v.chunks_exact(LANES);
    let tail = chunks.remainder();
    for c in chunks {
        for k in 0..LANES {
            lo[k] = lo[k].min(c[k]);
            hi[k] = hi[k].max(c[k]);
        }
    }
    let fold = |(a, b): (f32, f32), &x: &f32| (a.min(x), b.max(x));
    let (a, b) = tail.iter().fold((f32::INFINITY, 0.0f32), fold);
    (lo.iter().fold(a, |m, &x| m.min(x)), hi.iter().fold(b, |m, &x| m.max(x)))
}
