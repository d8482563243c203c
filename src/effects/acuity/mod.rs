//! Loss of visual acuity (Ward Larson et al. 1997 §5.3 after Shaler 1937),
//! applied as pcond does: per foveal cell, the number of input pixels per
//! resolvable cycle `r = pixels-per-degree / a(L)`, interpolated bilinearly
//! over the cells, selects a blend of two levels of a 2×2-box MIP pyramid
//! (level e is `W >> e` wide; with `2^(e−1) ≤ r < 2^e`, level e−1 gets the
//! weight `(2^e − r)/2^(e−1)`), each sampled bilinearly at
//! `(x + 0.5)/2^e − 0.5` with edge extrapolation. Pixels with `r < 1` are
//! untouched. The pyramid streams and costs about one third of a frame.
//!
//! The per-cell rates themselves are worked out by [`cell_rates`] when the
//! frame is planned.

mod rates;
mod taps;

pub use rates::{cell_rates, copy_perimeter, resolvable_cpd, PCOND_RATE_FACTOR};

use super::cells::CellUpsampler;
use crate::buffers::Buffers;
use crate::rows::Rows;
#[cfg(test)]
use taps::sample_row;
use taps::{blend_by, blend_high, blend_level1, col_tap, lower_weight, upsample_level1, Tap};

/// One pyramid level, planar RGB.
struct Level {
    w: usize,
    h: usize,
    px: [Vec<f32>; 3],
}

/// The next pyramid level of planar `src` (`sw × sh`): 2×2 box means
/// (`⌊sw/2⌋ × ⌊sh/2⌋`, an odd last row or column dropped, a side of 1 repeated). Level 1 comes straight
/// from the frame's planes (level 0 is never sampled off a pixel centre, so
/// it is not built). Its planes come from `pool` (every sample is written).
fn halve(src: &[Vec<f32>; 3], sw: usize, sh: usize, pool: Buffers<'_, f32>, rows: Rows) -> Level {
    let (w, h) = ((sw / 2).max(1), (sh / 2).max(1));
    let px = std::array::from_fn(|k| {
        let p = &src[k];
        let mut out = pool.take_overwritten(w * h, 0.0);
        rows.for_each(&mut out, w, |y, row| halve_row(p, sw, sh, y, row));
        out
    });
    Level { w, h, px }
}

/// Row `y` of the next level of one plane `p` (`sw × sh`) into `row` (see [`halve`]).
#[inline(always)] // into the AVX2 render too (src/simd.rs)
fn halve_row(p: &[f32], sw: usize, sh: usize, y: usize, row: &mut [f32]) {
    let (r0, r1) = (&p[(2 * y).min(sh - 1) * sw..][..sw], &p[(2 * y + 1).min(sh - 1) * sw..][..sw]);
    if sw == 1 {
        row[0] = 0.25 * (r0[0] + r0[0] + r1[0] + r1[0]);
        return;
    }
    // w = ⌊sw/2⌋ pairs: column 2x + 1 always exists (an odd last column is dropped).
    for ((v, a), b) in row.iter_mut().zip(r0.chunks_exact(2)).zip(r1.chunks_exact(2)) {
        *v = 0.25 * (a[0] + a[1] + b[0] + b[1]);
    }
}

/// The acuity blur of one frame, prepared: the pyramid and where each level
/// is tapped. Rows are produced on demand ([`Blur::row`]), so rendering can
/// blur, veil and tone map a row while it is in cache instead of writing and
/// re-reading a blurred copy of the frame.
pub struct Blur {
    width: usize,
    /// `levels[e]` is pyramid level e; level 0 is a placeholder (see [`halve`]).
    levels: Vec<Level>,
    /// Only level 1 is tapped (every rate below 2): it is not built, its rows
    /// are made from the planes as rendering reaches them ([`Level1Rows`]),
    /// which saves a pass over the frame and a quarter frame of memory.
    banded: bool,
    top: usize,
    /// Where each level is tapped for each full-resolution column, tabled
    /// when the table costs no more than the frame's planes (12 bytes a
    /// pixel: as many rows as levels); `None` on a wide strip, where each
    /// tap is made where it is used ([`Blur::col_tap`]).
    col_taps: Option<Vec<Vec<Tap>>>,
    up: CellUpsampler,
    rate: Vec<f32>,
}

impl Blur {
    /// Prepares the blur of `rgb` (`width × height`, planar) at the per-cell
    /// sampling rates `rate` (`nx × ny`, input pixels per resolvable cycle);
    /// `None` when no pixel needs it. The pyramid's planes come from `pool`
    /// and go back with [`Blur::recycle`]: fresh pages are slow to fault in
    /// every frame (docs/bench.md). The levels' rows are shared out as `rows`.
    pub fn new(
        rgb: &[Vec<f32>; 3],
        width: usize,
        height: usize,
        rate: &[f32],
        cells: (usize, usize),
        pool: Buffers<'_, f32>,
        rows: Rows,
    ) -> Option<Blur> {
        Blur::build(rgb, width, height, rate, cells, (pool, rows), true)
    }

    /// [`Blur::new`]; `may_band`: level 1 may be left unbuilt when it is the
    /// only level tapped (false in tests, as the reference).
    fn build(
        rgb: &[Vec<f32>; 3],
        width: usize,
        height: usize,
        rate: &[f32],
        (nx, ny): (usize, usize),
        (pool, rows): (Buffers<'_, f32>, Rows),
        may_band: bool,
    ) -> Option<Blur> {
        let max_rate = rate.iter().cloned().fold(0.0f32, f32::max);
        if !(max_rate >= 1.0) || (width < 2 && height < 2) {
            return None; // nothing to blur, or one pixel to blur it with
        }
        let placeholder = Level { w: width, h: height, px: Default::default() };
        let banded = may_band && max_rate < 2.0;
        let level1 = if banded {
            Level { w: (width / 2).max(1), h: (height / 2).max(1), px: Default::default() }
        } else {
            halve(rgb, width, height, pool, rows)
        };
        let mut levels = vec![placeholder, level1];
        while !banded && (1usize << (levels.len() - 1)) as f32 <= max_rate {
            let last = levels.last().expect("level 1");
            if last.w < 2 && last.h < 2 {
                break;
            }
            let next = halve(&last.px, last.w, last.h, pool, rows);
            levels.push(next);
        }
        let col_taps = (levels.len() <= height).then(|| {
            let tap = |e: usize, x: usize| col_tap(e, x, levels[e].w);
            (0..levels.len()).map(|e| (0..width).map(|x| tap(e, x)).collect()).collect()
        });
        Some(Blur {
            width,
            top: levels.len() - 1,
            levels,
            banded,
            col_taps,
            up: CellUpsampler::new(nx, ny, width, height),
            rate: rate.to_vec(),
        })
    }

    /// Where level `e` is tapped for full-resolution column `x`.
    #[inline(always)]
    fn col_tap(&self, e: usize, x: usize) -> Tap {
        match &self.col_taps {
            Some(table) => table[e][x],
            None => col_tap(e, x, self.levels[e].w),
        }
    }

    /// Working rows for [`Blur::row`], one per thread.
    pub fn scratch(&self) -> BlurScratch<'_> {
        BlurScratch {
            blur: self,
            made: Level1Rows::default(),
            cells: Vec::new(),
            rate: Vec::new(),
            level: Vec::new(),
            levels: Vec::new(),
            up1: Default::default(),
            weight: Vec::new(),
        }
    }

    /// Hands the pyramid's planes back to `pool`.
    pub fn recycle(self, pool: Buffers<'_, f32>) {
        for plane in self.levels.into_iter().flat_map(|l| l.px) {
            pool.give(plane);
        }
    }

    /// Row `y` of the blurred image into the planar rows `out` (`width` each);
    /// `rgb` must be the planes the blur was prepared from.
    ///
    /// Separable: each level the row needs is first interpolated vertically
    /// into a level-resolution row (`scratch`), so a pixel then costs one
    /// horizontal lerp per level instead of a four-tap gather (4× fewer loads;
    /// the same bilinear value up to rounding).
    #[inline(always)] // into the AVX2 render too (src/simd.rs)
    pub fn row(&self, rgb: &[Vec<f32>; 3], y: usize, out: [&mut [f32]; 3], scratch: &mut BlurScratch<'_>) {
        assert!(std::ptr::eq(scratch.blur, self), "a BlurScratch serves the Blur that made it");
        let (w, top) = (self.width, self.top);
        let (pr, pg, pb) =
            (&rgb[0][y * w..(y + 1) * w], &rgb[1][y * w..(y + 1) * w], &rgb[2][y * w..(y + 1) * w]);
        self.up.fill_row(&self.rate, y, &mut scratch.cells, &mut scratch.rate);
        let rate = &scratch.rate[..w];

        // Each pixel's level e (0: not blurred), and the levels the row taps.
        // A row whose rates all lie in [1, 2) (the usual case of a dim frame,
        // the rate being smooth) is one run of level 1: no per-pixel levels.
        let all_level1 = rate.iter().fold(true, |all, r| all & (1.0..2.0).contains(r));
        scratch.level.clear();
        let (e_min, e_max) = if all_level1 {
            (1, 1)
        } else {
            scratch.level.extend(rate.iter().map(|&r| if r >= 1.0 { level_of(r, top) as u8 } else { 0 }));
            scratch
                .level
                .iter()
                .filter(|&&e| e > 0)
                .fold((u8::MAX, 0u8), |(lo, hi), &e| (lo.min(e), hi.max(e)))
        };
        self.tap_levels(rgb, y, (e_min, e_max), &mut scratch.levels, &mut scratch.made);
        let rows = &scratch.levels;
        if all_level1 {
            // One run of level 1 over the whole row: tapped and blended in one
            // loop (the common case; no tapped row stored and read back).
            let d = &mut scratch.weight;
            d.clear();
            d.extend(rate.iter().map(|&r| (2.0 - r).clamp(0.0, 1.0)));
            let [or, og, ob] = out;
            let tap = |x| self.col_tap(1, x);
            blend_level1(or, pr, &rows[1][0], tap, d);
            blend_level1(og, pg, &rows[1][1], tap, d);
            blend_level1(ob, pb, &rows[1][2], tap, d);
            return;
        }
        // Level 1 at every column, when a run blends it (e = 1 or 2): its
        // taps repeat with period 2, so it is a contiguous, vectorisable loop.
        let up1 = &mut scratch.up1;
        if e_max > 0 && e_min <= 2 {
            for (u, src) in up1.iter_mut().zip(&rows[1]) {
                u.resize(w, 0.0);
                upsample_level1(src, |x| self.col_tap(1, x), u);
            }
        }

        self.blend_runs([pr, pg, pb], rate, &scratch.level, rows, &scratch.up1, &mut scratch.weight, out);
    }

    /// Each level from `e_min − 1` (at least 1) to `e_max` interpolated
    /// vertically at row `y` into `rows[e]`, planar (level 1's rows made on
    /// demand when the blur is banded).
    #[inline(always)]
    fn tap_levels(
        &self,
        rgb: &[Vec<f32>; 3],
        y: usize,
        (e_min, e_max): (u8, u8),
        rows: &mut Vec<[Vec<f32>; 3]>,
        made: &mut Level1Rows,
    ) {
        let (w, top) = (self.width, self.top);
        rows.resize_with(top + 1, Default::default);
        if e_max > 0 {
            let first = (e_min as usize - 1).max(1);
            for (e, dst) in rows.iter_mut().enumerate().take(e_max as usize + 1).skip(first) {
                let l = &self.levels[e];
                let tap = Tap::new((y as f32 + 0.5) / (1usize << e) as f32 - 0.5, l.h);
                let (i0, i1) = (tap.i0 as usize, tap.i1 as usize);
                let lerp = |d: &mut Vec<f32>, a: &[f32], b: &[f32]| {
                    d.clear();
                    d.extend(a.iter().zip(b).map(|(&a, &b)| a + (b - a) * tap.t));
                };
                if self.banded {
                    // Made here, not by a closure handed to `claim`: a closure
                    // is compiled for the baseline even inside the AVX2 render.
                    let ([s0, s1], to_make) = made.claim([i0, i1]);
                    for (s, j) in to_make.into_iter().flatten() {
                        for (o, p) in made.rows[s].1.iter_mut().zip(rgb) {
                            o.resize(l.w, 0.0);
                            halve_row(p, w, self.levels[0].h, j, o);
                        }
                    }
                    for (k, d) in dst.iter_mut().enumerate() {
                        lerp(d, &made.rows[s0].1[k], &made.rows[s1].1[k]);
                    }
                } else {
                    for (d, p) in dst.iter_mut().zip(&l.px) {
                        lerp(d, &p[i0 * l.w..][..l.w], &p[i1 * l.w..][..l.w]);
                    }
                }
            }
        }
    }

    /// The row's pixels by runs of one level (`level`, per pixel; the rate is
    /// smooth, so runs are long), each blended from its two levels' rows
    /// (`up1`: level 1 at every column); level 0 is the pixel itself.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn blend_runs(
        &self,
        [pr, pg, pb]: [&[f32]; 3],
        rate_row: &[f32],
        level: &[u8],
        rows: &[[Vec<f32>; 3]],
        up1: &[Vec<f32>; 3],
        weights: &mut Vec<f32>,
        out: [&mut [f32]; 3],
    ) {
        let w = self.width;
        let [or, og, ob] = out;
        let mut x0 = 0;
        while x0 < w {
            let e = level[x0] as usize;
            let x1 = x0 + level[x0..].iter().position(|&l| l as usize != e).unwrap_or(w - x0);
            let span = x0..x1;
            let (or, og, ob) = (&mut or[span.clone()], &mut og[span.clone()], &mut ob[span.clone()]);
            x0 = x1;
            if e == 0 {
                or.copy_from_slice(&pr[span.clone()]);
                og.copy_from_slice(&pg[span.clone()]);
                ob.copy_from_slice(&pb[span]);
                continue;
            }
            let weight = |r: f32| lower_weight(e, r);
            let rate = &rate_row[span.clone()];
            if e == 1 {
                // Level 0 sampled at a pixel centre is the pixel itself. The
                // weight is worked out once for the three channels (same bits).
                let d = &mut *weights;
                d.clear();
                d.extend(rate.iter().map(|&r| weight(r)));
                let blend = |o: &mut [f32], lo: &[f32], hi: &[f32]| {
                    for (((o, &lo), &hi), &d) in o.iter_mut().zip(lo).zip(hi).zip(d.iter()) {
                        *o = blend_by(d, lo, hi);
                    }
                };
                blend(or, &pr[span.clone()], &up1[0][span.clone()]);
                blend(og, &pg[span.clone()], &up1[1][span.clone()]);
                blend(ob, &pb[span.clone()], &up1[2][span]);
                continue;
            }
            let o = [or, og, ob];
            match &self.col_taps {
                Some(table) => {
                    let (hi, lo) = (&table[e][span.clone()], &table[e - 1][span.clone()]);
                    blend_high(
                        o,
                        (rows, up1, span.start),
                        e,
                        rate,
                        || hi.iter().copied(),
                        || lo.iter().copied(),
                    )
                }
                None => {
                    let (x0, x1) = (span.start, span.end);
                    let tapped = |e: usize| {
                        let n = self.levels[e].w;
                        move || (x0..x1).map(move |x| col_tap(e, x, n))
                    };
                    blend_high(o, (rows, up1, span.start), e, rate, tapped(e), tapped(e - 1))
                }
            }
        }
    }
}

/// Level-1 rows made from the planes on demand (a banded [`Blur`]): the two
/// a full-resolution row interpolates between. Consecutive rows share one or
/// both, so each is made about once per thread's run of rows.
#[derive(Debug, Default)]
struct Level1Rows {
    /// (level-1 row index, its planar samples) per slot; `None`: empty.
    rows: [(Option<usize>, [Vec<f32>; 3]); 2],
}

impl Level1Rows {
    /// The slots holding rows `want`, and the `(slot, row)` pairs the caller
    /// must make now (slots taken for rows not held are marked as theirs).
    #[inline(always)] // into the AVX2 render too (src/simd.rs)
    fn claim(&mut self, want: [usize; 2]) -> ([usize; 2], [Option<(usize, usize)>; 2]) {
        let slot_of =
            |rows: &[(Option<usize>, [Vec<f32>; 3]); 2], j: usize| rows.iter().position(|r| r.0 == Some(j));
        let (mut slots, mut to_make) = ([usize::MAX; 2], [None; 2]);
        for (k, &j) in want.iter().enumerate() {
            if let Some(s) = slot_of(&self.rows, j) {
                slots[k] = s;
                continue;
            }
            // A slot the other wanted row does not occupy.
            let other = if k == 0 { slot_of(&self.rows, want[1]) } else { Some(slots[0]) };
            let s = if other == Some(0) { 1 } else { 0 };
            self.rows[s].0 = Some(j);
            slots[k] = s;
            to_make[k] = Some((s, j));
        }
        (slots, to_make)
    }
}

/// Working rows of [`Blur::row`], one per rendering thread, reused across
/// rows. Made by its blur ([`Blur::scratch`]) and only used with it: the
/// level-1 rows it holds are that blur's.
pub struct BlurScratch<'b> {
    /// The blur the scratch belongs to.
    blur: &'b Blur,
    /// Level 1's rows when the blur is banded.
    made: Level1Rows,
    cells: Vec<f32>,
    rate: Vec<f32>,
    /// Each pixel's level (0: not blurred).
    level: Vec<u8>,
    /// `levels[e]`: level e interpolated vertically at the current row, planar.
    levels: Vec<[Vec<f32>; 3]>,
    /// Level 1 tapped at every column of the current row, planar.
    up1: [Vec<f32>; 3],
    /// A level-1 run's blend weight of the pixel itself, per pixel.
    weight: Vec<f32>,
}

/// The pyramid level whose blend serves sampling rate `r ≥ 1`: `e` with
/// `2^(e−1) ≤ r < 2^e` (the float's exponent plus one), at most `top`.
#[inline(always)]
fn level_of(r: f32, top: usize) -> usize {
    ((((r.min(f32::MAX).to_bits() >> 23) as usize) - 127) + 1).min(top)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The blurred image's planes (the input itself when no pixel needs blurring).
    fn blur(rgb: &mut [Vec<f32>; 3], width: usize, height: usize, rate: &[f32], nx: usize, ny: usize) {
        let Some(blur) = Blur::new(rgb, width, height, rate, (nx, ny), Buffers::FRESH, Rows::Parallel) else {
            return;
        };
        let mut out = [vec![0.0; width * height], vec![0.0; width * height], vec![0.0; width * height]];
        let mut scratch = blur.scratch();
        for y in 0..height {
            let [r, g, b] = &mut out;
            let at = y * width..(y + 1) * width;
            blur.row(rgb, y, [&mut r[at.clone()], &mut g[at.clone()], &mut b[at]], &mut scratch);
        }
        *rgb = out;
    }

    #[test]
    fn banded_level1_equals_the_built_pyramid() {
        // Rates in [1, 2) tap level 1 only: the banded blur must give the
        // built pyramid's rows bit for bit, in any row order.
        for (w, h) in [(64usize, 48usize), (37, 21), (1, 9), (9, 1), (2, 2)] {
            let plane = |k: usize| -> Vec<f32> {
                (0..w * h).map(|i| ((i * 7919 + k * 104729) % 997) as f32 * 0.01).collect()
            };
            let rgb = [plane(0), plane(1), plane(2)];
            let (nx, ny) = (4, 3);
            let rate: Vec<f32> = (0..nx * ny).map(|i| 0.8 + 0.1 * i as f32).collect(); // 0.8 … 1.9
            let pool = (Buffers::FRESH, Rows::Parallel);
            let banded = Blur::build(&rgb, w, h, &rate, (nx, ny), pool, true).expect("rates ≥ 1");
            let built = Blur::build(&rgb, w, h, &rate, (nx, ny), pool, false).expect("rates ≥ 1");
            assert!(banded.banded && !built.banded);
            let mut order: Vec<usize> = (0..h).collect();
            order.extend((0..h).rev());
            order.extend((0..h).map(|i| (i * 7) % h));
            let (mut sa, mut sb) = (banded.scratch(), built.scratch());
            for y in order {
                let mut a = [vec![0.0; w], vec![0.0; w], vec![0.0; w]];
                let mut b = a.clone();
                let [a0, a1, a2] = &mut a;
                banded.row(&rgb, y, [a0, a1, a2], &mut sa);
                let [b0, b1, b2] = &mut b;
                built.row(&rgb, y, [b0, b1, b2], &mut sb);
                for k in 0..3 {
                    let (x, y2): (Vec<u32>, Vec<u32>) = (
                        a[k].iter().map(|v| v.to_bits()).collect(),
                        b[k].iter().map(|v| v.to_bits()).collect(),
                    );
                    assert_eq!(x, y2, "{w}x{h} row {y} channel {k}");
                }
            }
        }
    }

    #[test]
    fn level1_upsampling_equals_its_taps() {
        // Every width class: tiny, odd, even; values with negatives to clamp.
        for width in [1usize, 2, 3, 4, 5, 6, 7, 16, 17, 1920] {
            let n = (width / 2).max(1);
            let src: Vec<f32> = (0..n).map(|i| ((i * 7919) % 13) as f32 - 3.0).collect();
            let taps: Vec<Tap> = (0..width).map(|x| Tap::new((x as f32 + 0.5) / 2.0 - 0.5, n)).collect();
            let mut out = vec![f32::NAN; width];
            upsample_level1(&src, |x| taps[x], &mut out);
            for (x, (&o, &t)) in out.iter().zip(&taps).enumerate() {
                assert_eq!(o.to_bits(), sample_row(&src, t).to_bits(), "width {width} x {x}");
            }
            // Tapped and blended in one pass: the same bits as tap, then blend.
            let lo: Vec<f32> = (0..width).map(|x| (x % 5) as f32 * 0.3).collect();
            let d: Vec<f32> = (0..width).map(|x| (x % 7) as f32 / 6.0).collect();
            let mut fused = vec![f32::NAN; width];
            blend_level1(&mut fused, &lo, &src, |x| taps[x], &d);
            for x in 0..width {
                let want = blend_by(d[x], lo[x], sample_row(&src, taps[x]));
                assert_eq!(fused[x].to_bits(), want.to_bits(), "blend, width {width} x {x}");
            }
        }
    }

    #[test]
    fn blur_removes_fine_grating_only_where_rate_is_high() {
        let (w, h) = (64, 32);
        let grating: Vec<f32> = (0..w * h).map(|i| if i % 2 == 0 { 1.0 } else { 0.0 }).collect();
        let mut rgb = [grating.clone(), grating.clone(), grating.clone()];
        blur(&mut rgb, w, h, &[4.0; 4], 2, 2);
        let energy: f32 = rgb[0].windows(2).map(|p| (p[0] - p[1]).abs()).sum::<f32>() / (w * h) as f32;
        assert!(energy < 0.05, "{energy}");
        let mut rgb = [grating.clone(), grating.clone(), grating.clone()];
        blur(&mut rgb, w, h, &[0.5; 4], 2, 2);
        assert_eq!(rgb[0], grating);
    }
}
