//! PIZ's inverse 2-D Haar wavelet (OpenEXR's `wav2Decode`), 14- and
//! 16-bit steps, with its two finest levels vectorised by AVX2.

/// OpenEXR's 14-bit Haar step inverse (`wdec14`).
#[inline(always)]
pub(super) fn wdec14(l: u16, h: u16) -> (u16, u16) {
    let (ls, hs) = (l as i16 as i32, h as i16 as i32);
    let ai = ls + (hs & 1) + (hs >> 1);
    (ai as i16 as u16, (ai - hs) as i16 as u16)
}

/// OpenEXR's 16-bit Haar step inverse (`wdec16`).
#[inline(always)]
pub(super) fn wdec16(l: u16, h: u16) -> (u16, u16) {
    let (m, d) = (l as i32, h as i32);
    let b = (m - (d >> 1)) & 0xffff;
    let a = (d + b - 0x8000) & 0xffff;
    (a as u16, b as u16)
}

/// The 2-D wavelet inverse in place (`wav2Decode`) of the `nx × ny`
/// samples starting at `base` of `v`, `ox` apart in x and `oy` in y; `mx`
/// is the largest value (under 2^14, the cheaper 14-bit step is exact).
pub(super) fn wavelet_decode(
    v: &mut [u16],
    base: usize,
    (nx, ox): (usize, usize),
    (ny, oy): (usize, usize),
    mx: u16,
) {
    let simd = crate::simd::Avx2::detect().is_some();
    if mx < 1 << 14 {
        let kernels: [Squares; 2] = [squares_avx2::<false, 1>, squares_avx2::<false, 2>];
        wavelet_levels(v, base, (nx, ox), (ny, oy), wdec14, simd.then_some(kernels));
    } else {
        let kernels: [Squares; 2] = [squares_avx2::<true, 1>, squares_avx2::<true, 2>];
        wavelet_levels(v, base, (nx, ox), (ny, oy), wdec16, simd.then_some(kernels));
    }
}

/// A vectorised level of a half channel: `(top, bottom)` rows → samples
/// done (the finest level, then the next: [`squares_avx2`]).
pub(super) type Squares = fn(&mut [u16], &mut [u16]) -> usize;

/// The 2 × 2 squares of level `P` (1, the finest, or 2) of a row pair,
/// 16 samples a step (eight squares of level 1, four of level 2, whose
/// samples are every other one): the first `16 k` samples of `top` and
/// `bottom` (as many as fit), each square as [`wavelet_levels`] takes it;
/// returns how many samples. With `WIDE`, the 16-bit step ([`wdec16`]),
/// else the 14-bit one ([`wdec14`]). None without AVX2.
#[cfg(target_arch = "x86_64")]
pub(super) fn squares_avx2<const WIDE: bool, const P: usize>(top: &mut [u16], bottom: &mut [u16]) -> usize {
    #[target_feature(enable = "avx2")]
    fn run<const WIDE: bool, const P: usize>(top: &mut [u16], bottom: &mut [u16]) -> usize {
        use std::arch::x86_64::*;
        // The Haar step on 16 lanes, wrapping 16-bit arithmetic (the
        // scalar steps' results truncated to 16 bits).
        #[inline]
        #[target_feature(enable = "avx2")]
        fn dec<const WIDE: bool>(l: __m256i, h: __m256i) -> (__m256i, __m256i) {
            if WIDE {
                let b = _mm256_sub_epi16(l, _mm256_srli_epi16(h, 1));
                let a = _mm256_add_epi16(_mm256_add_epi16(h, b), _mm256_set1_epi16(i16::MIN));
                (a, b)
            } else {
                let one = _mm256_set1_epi16(1);
                let a =
                    _mm256_add_epi16(_mm256_add_epi16(l, _mm256_and_si256(h, one)), _mm256_srai_epi16(h, 1));
                (a, _mm256_sub_epi16(a, h))
            }
        }
        // Level 1: within each pair of lanes (even, odd) = (l, h) → (a, b):
        // the odd lanes shifted down, stepped, the b results shifted back.
        // Level 2: the same on lanes 4j and 4j + 2, lanes 4j + 1 and
        // 4j + 3 (level 1's samples) kept.
        #[inline]
        #[target_feature(enable = "avx2")]
        fn across<const WIDE: bool, const P: usize>(x: __m256i) -> __m256i {
            if P == 1 {
                let (a, b) = dec::<WIDE>(x, _mm256_srli_epi32(x, 16));
                _mm256_blend_epi16(a, _mm256_slli_epi32(b, 16), 0b1010_1010)
            } else {
                let (a, b) = dec::<WIDE>(x, _mm256_srli_epi64(x, 32));
                let x = _mm256_blend_epi16(x, a, 0b0001_0001);
                _mm256_blend_epi16(x, _mm256_slli_epi64(b, 32), 0b0100_0100)
            }
        }
        let n = top.len().min(bottom.len()) / 16 * 16;
        for (t, b) in top[..n].chunks_exact_mut(16).zip(bottom[..n].chunks_exact_mut(16)) {
            // SAFETY: `t` and `b` are 16 u16s (32 bytes) each; unaligned
            // loads and stores of 32 bytes from their own pointers.
            #[allow(unsafe_code)]
            unsafe {
                let (pt, pb) = (t.as_mut_ptr() as *mut __m256i, b.as_mut_ptr() as *mut __m256i);
                let (t, b) = (_mm256_loadu_si256(pt), _mm256_loadu_si256(pb));
                let (mut i0, mut i1) = dec::<WIDE>(t, b);
                if P == 2 {
                    // Only the even lanes are level 2's.
                    (i0, i1) =
                        (_mm256_blend_epi16(t, i0, 0b0101_0101), _mm256_blend_epi16(b, i1, 0b0101_0101));
                }
                _mm256_storeu_si256(pt, across::<WIDE, P>(i0));
                _mm256_storeu_si256(pb, across::<WIDE, P>(i1));
            }
        }
        n
    }
    if crate::simd::Avx2::detect().is_none() {
        return 0;
    }
    // SAFETY: the `Avx2` token (just made) proves the CPU has AVX2.
    #[allow(unsafe_code)]
    unsafe {
        run::<WIDE, P>(top, bottom)
    }
}

#[cfg(not(target_arch = "x86_64"))]
pub(super) fn squares_avx2<const WIDE: bool, const P: usize>(_: &mut [u16], _: &mut [u16]) -> usize {
    0
}

#[inline(always)]
pub(super) fn wavelet_levels(
    v: &mut [u16],
    base: usize,
    (nx, ox): (usize, usize),
    (ny, oy): (usize, usize),
    dec: impl Fn(u16, u16) -> (u16, u16),
    simd: Option<[Squares; 2]>,
) {
    let n = nx.min(ny);
    let mut p = 1usize;
    while p <= n {
        p <<= 1;
    }
    p >>= 1;
    let mut p2 = p;
    p >>= 1;
    while p >= 1 {
        let (ox1, oy1, ox2, oy2) = (ox * p, oy * p, ox * p2, oy * p2);
        let ey = base + oy * (ny - p2);
        let mut py = base;
        if p == 1 && ox == 1 {
            // The finest level of a half channel (three quarters of the
            // work): adjacent 2 × 2 squares of two rows, independent.
            let pairs = nx / 2;
            while py <= ey {
                let (head, tail) = v.split_at_mut(py + oy);
                let (top, bottom) = (&mut head[py..py + 2 * pairs], &mut tail[..2 * pairs]);
                let done = simd.map_or(0, |[level1, _]| level1(top, bottom));
                let (top, bottom) = (&mut top[done..], &mut bottom[done..]);
                for (t, b) in top.chunks_exact_mut(2).zip(bottom.chunks_exact_mut(2)) {
                    let (i00, i10) = dec(t[0], b[0]);
                    let (i01, i11) = dec(t[1], b[1]);
                    (t[0], t[1]) = dec(i00, i01);
                    (b[0], b[1]) = dec(i10, i11);
                }
                if nx & 1 != 0 {
                    let px = py + 2 * pairs;
                    (v[px], v[px + oy]) = dec(v[px], v[px + oy]);
                }
                py += oy2;
            }
        }
        while py <= ey {
            let ex = py + ox * (nx - p2);
            let mut px = py;
            if let (2, 1, Some([_, level2])) = (p, ox, simd) {
                // The next level of a half channel: its squares' samples
                // are every other one of two rows, 4 · squares of each.
                let squares = (nx - p2) / p2 + 1;
                let (head, tail) = v.split_at_mut(py + oy1);
                px += level2(&mut head[py..py + 4 * squares], &mut tail[..4 * squares]);
            }
            while px <= ex {
                let (p01, p10) = (px + ox1, px + oy1);
                let p11 = p10 + ox1;
                let (i00, i10) = dec(v[px], v[p10]);
                let (i01, i11) = dec(v[p01], v[p11]);
                (v[px], v[p01]) = dec(i00, i01);
                (v[p10], v[p11]) = dec(i10, i11);
                px += ox2;
            }
            if nx & p != 0 {
                let p10 = px + oy1;
                (v[px], v[p10]) = dec(v[px], v[p10]);
            }
            py += oy2;
        }
        if ny & p != 0 {
            let ex = py + ox * (nx - p2);
            let mut px = py;
            while px <= ex {
                let p01 = px + ox1;
                (v[px], v[p01]) = dec(v[px], v[p01]);
                px += ox2;
            }
        }
        p2 = p;
        p >>= 1;
    }
}
