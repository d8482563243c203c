//! Where a pyramid level is tapped along a full-resolution row, and the
//! blends of tapped level rows that make a blurred row (see [`super::Blur`]).

/// A row's three channels, planar.
type Planar = [Vec<f32>; 3];

/// Where a level is tapped along one axis: the two samples and the weight of
/// the second, extrapolating at the borders.
#[derive(Debug, Clone, Copy)]
pub(super) struct Tap {
    pub(super) i0: u32,
    pub(super) i1: u32,
    pub(super) t: f32,
}

impl Tap {
    pub(super) fn new(f: f32, n: usize) -> Tap {
        if n < 2 {
            return Tap { i0: 0, i1: 0, t: 0.0 };
        }
        let i = (f.floor().max(0.0) as usize).min(n - 2);
        Tap { i0: i as u32, i1: i as u32 + 1, t: f - i as f32 }
    }
}

/// Where a level `e` of `n` columns is tapped for full-resolution column `x`.
#[inline(always)]
pub(super) fn col_tap(e: usize, x: usize, n: usize) -> Tap {
    Tap::new((x as f32 + 0.5) / (1usize << e) as f32 - 0.5, n)
}

/// Horizontal tap of one channel of a vertically interpolated level row at a
/// full-resolution column, clamping negatives to 0 (pcond).
#[inline(always)]
pub(super) fn sample_row(row: &[f32], cx: Tap) -> f32 {
    let (a, b) = (row[cx.i0 as usize], row[cx.i1 as usize]);
    (a + (b - a) * cx.t).max(0.0)
}

/// A run of level `e ≥ 2` from column `x0` (rates `rate`): level e tapped at
/// the run's columns (`hi`) into `out`, then blended with level e − 1 (tapped
/// at `lo`; `up1` for e = 2).
#[inline(always)]
pub(super) fn blend_high<H: Iterator<Item = Tap>, L: Iterator<Item = Tap>>(
    out: [&mut [f32]; 3],
    (rows, up1, x0): (&[Planar], &Planar, usize),
    e: usize,
    rate: &[f32],
    hi: impl Fn() -> H,
    lo: impl Fn() -> L,
) {
    let mix = |lo: f32, hi: f32, r: f32| blend_by(lower_weight(e, r), lo, hi);
    for (k, o) in out.into_iter().enumerate() {
        let hi_row = &rows[e][k][..];
        for (o, t) in o.iter_mut().zip(hi()) {
            *o = sample_row(hi_row, t);
        }
        if e == 2 {
            let lo = &up1[k][x0..];
            for ((o, &lo), &r) in o.iter_mut().zip(lo).zip(rate) {
                *o = mix(lo, *o, r);
            }
        } else {
            let lo_row = &rows[e - 1][k][..];
            for ((o, t), &r) in o.iter_mut().zip(lo()).zip(rate) {
                *o = mix(sample_row(lo_row, t), *o, r);
            }
        }
    }
}

/// The weight of level e − 1 at rate `r` in level e's run (2^(e−1) ≤ r <
/// 2^e): d = (2^e − r)/2^(e−1) = 2 − r·2^(1−e) (a power-of-two scale,
/// exact), which the clamp makes 0 for r ≥ 2^e on the top level.
#[inline(always)]
pub(super) fn lower_weight(e: usize, r: f32) -> f32 {
    (2.0 - r * (2.0 / (1usize << e) as f32)).clamp(0.0, 1.0)
}

/// `lo` weighted `d`, `hi` weighted `1 − d`.
#[inline(always)]
pub(super) fn blend_by(d: f32, lo: f32, hi: f32) -> f32 {
    d * lo + (1.0 - d) * hi
}

/// Level 1's row `src` tapped at every full-resolution column (`tap`, the
/// level's tap of a column), clamped at 0 as [`sample_row`]. Inside the row
/// the taps alternate `(i − 1, i, ¾)` and `(i, i + 1, ¼)`, so that part needs
/// no taps; the borders, which extrapolate, take `tap`.
#[inline(always)] // into the AVX2 render too (src/simd.rs)
pub(super) fn upsample_level1(src: &[f32], tap: impl Fn(usize) -> Tap, out: &mut [f32]) {
    let (interior, w) = (level1_interior(src.len(), out.len()), out.len());
    for x in (0..interior.start).chain(interior.end..w) {
        out[x] = sample_row(src, tap(x));
    }
    for (o, s) in out[interior].chunks_exact_mut(2).zip(src.windows(3)) {
        o.copy_from_slice(&level1_pair(s[0], s[1], s[2]));
    }
}

/// The columns of a full-resolution row whose level-1 taps need no table:
/// pairs `(2i, 2i + 1)` for `1 ≤ i ≤ n − 2` (`n` level-1 samples, `w` columns).
/// Empty (at the row's end) for a row narrower than 2.
fn level1_interior(n: usize, w: usize) -> std::ops::Range<usize> {
    let first = 2.min(w);
    first..(2 * n.saturating_sub(1)).max(first).min(w)
}

/// Level 1 tapped at columns `2i` and `2i + 1` from its samples `i − 1, i,
/// i + 1`: weights ¾ and ¼, clamped at 0 as [`sample_row`].
#[inline(always)]
fn level1_pair(s0: f32, s1: f32, s2: f32) -> [f32; 2] {
    [(s0 + (s1 - s0) * 0.75).max(0.0), (s1 + (s2 - s1) * 0.25).max(0.0)]
}

/// `out = blend_by(d, lo, level 1 tapped)` at every column: what
/// [`upsample_level1`] then the level-1 blend of [`Blur::row`] give (the
/// same operations in the same order, so the same bits), in one pass.
#[inline(always)] // into the AVX2 render too (src/simd.rs)
pub(super) fn blend_level1(out: &mut [f32], lo: &[f32], src: &[f32], tap: impl Fn(usize) -> Tap, d: &[f32]) {
    let (interior, w) = (level1_interior(src.len(), out.len()), out.len());
    for x in (0..interior.start).chain(interior.end..w) {
        out[x] = blend_by(d[x], lo[x], sample_row(src, tap(x)));
    }
    if interior.is_empty() {
        return; // fewer than 3 level-1 samples: all border
    }
    // Indexed, with every slice cut to length first, so the loop has no
    // bounds checks and vectorises.
    let m = interior.len() / 2;
    let at = interior.start;
    let (o, lo, d) = (&mut out[at..][..2 * m], &lo[at..][..2 * m], &d[at..][..2 * m]);
    let (s0, s1, s2) = (&src[..m], &src[1..][..m], &src[2..][..m]);
    for i in 0..m {
        let [hi0, hi1] = level1_pair(s0[i], s1[i], s2[i]);
        o[2 * i] = blend_by(d[2 * i], lo[2 * i], hi0);
        o[2 * i + 1] = blend_by(d[2 * i + 1], lo[2 * i + 1], hi1);
    }
}
