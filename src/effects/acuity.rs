//! Loss of visual acuity (Ward Larson et al. 1997 §5.3 after Shaler 1937),
//! applied as pcond does: per foveal cell, the number of input pixels per
//! resolvable cycle `r = pixels-per-degree / a(L)`, interpolated bilinearly
//! over the cells, selects a blend of two levels of a 2×2-box MIP pyramid
//! (level e is `W >> e` wide; with `2^(e−1) ≤ r < 2^e`, level e−1 gets the
//! weight `(2^e − r)/2^(e−1)`), each sampled bilinearly at
//! `(x + 0.5)/2^e − 0.5` with edge extrapolation. Pixels with `r < 1` are
//! untouched. The pyramid streams and costs about one third of a frame.
//!
//! Two pcond details eyetone follows because the reference data need them
//! (measured on `night/acuity`: 2.24 / 30.7 → 0.58 / 4.1 mean / p99 |ΔL*|):
//! pcond's rate is `(π/180)/sqrt(Ω/2)/a` with `Ω` a pixel's solid angle, i.e.
//! √2 × pixels-per-degree ([`PCOND_RATE_FACTOR`]); and the outer ring of cells
//! takes the rates of its inner neighbours ([`copy_perimeter`]).

use super::cells::CellUpsampler;
use rayon::prelude::*;

/// Highest resolvable spatial frequency, cycles/degree, at adaptation `la_cd_m2`
/// (Shaler 1937 fit): `a = 17.25 atan(1.4 log10 La + 0.35) + 25.72`.
pub fn resolvable_cpd(la_cd_m2: f64) -> f64 {
    17.25 * (1.4 * la_cd_m2.max(1e-12).log10() + 0.35).atan() + 25.72
}

/// pcond's sampling-rate factor over pixels per degree (see the module comment).
pub const PCOND_RATE_FACTOR: f64 = std::f64::consts::SQRT_2;

/// Gives the border cells of an `nx × ny` grid the values of their inner neighbours.
pub fn copy_perimeter(rate: &mut [f32], nx: usize, ny: usize) {
    if nx < 3 || ny < 3 {
        return;
    }
    for cx in 0..nx {
        rate[cx] = rate[nx + cx];
        rate[(ny - 1) * nx + cx] = rate[(ny - 2) * nx + cx];
    }
    for cy in 0..ny {
        rate[cy * nx] = rate[cy * nx + 1];
        rate[cy * nx + nx - 1] = rate[cy * nx + nx - 2];
    }
}

/// One pyramid level, interleaved RGB so a bilinear tap touches one cache line.
struct Level {
    w: usize,
    h: usize,
    px: Vec<[f32; 3]>,
}

fn downsample(l: &Level) -> Level {
    let (w, h) = ((l.w / 2).max(1), (l.h / 2).max(1));
    let mut px = vec![[0.0f32; 3]; w * h];
    px.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let y0 = (2 * y).min(l.h - 1) * l.w;
        let y1 = (2 * y + 1).min(l.h - 1) * l.w;
        for (x, v) in row.iter_mut().enumerate() {
            let x0 = (2 * x).min(l.w - 1);
            let x1 = (2 * x + 1).min(l.w - 1);
            let (a, b, c, d) = (l.px[y0 + x0], l.px[y0 + x1], l.px[y1 + x0], l.px[y1 + x1]);
            for k in 0..3 {
                v[k] = 0.25 * (a[k] + b[k] + c[k] + d[k]);
            }
        }
    });
    Level { w, h, px }
}

/// Level 1 straight from the planar full-resolution image (level 0 is never
/// sampled off a pixel centre, so it is not built).
fn first_level(rgb: &[Vec<f32>; 3], width: usize, height: usize) -> Level {
    let (w, h) = ((width / 2).max(1), (height / 2).max(1));
    let mut px = vec![[0.0f32; 3]; w * h];
    px.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let y0 = (2 * y).min(height - 1) * width;
        let y1 = (2 * y + 1).min(height - 1) * width;
        for (x, v) in row.iter_mut().enumerate() {
            let x0 = (2 * x).min(width - 1);
            let x1 = (2 * x + 1).min(width - 1);
            for (k, p) in rgb.iter().enumerate() {
                v[k] = 0.25 * (p[y0 + x0] + p[y0 + x1] + p[y1 + x0] + p[y1 + x1]);
            }
        }
    });
    Level { w, h, px }
}

/// The acuity blur of one frame, prepared: the pyramid and where each level
/// is tapped. Rows are produced on demand ([`Blur::row`]), so rendering can
/// blur, veil and tone map a row while it is in cache instead of writing and
/// re-reading a blurred copy of the frame.
pub struct Blur {
    width: usize,
    /// `levels[e]` is pyramid level e; level 0 is a placeholder (see `first_level`).
    levels: Vec<Level>,
    top: usize,
    col_taps: Vec<Vec<Tap>>,
    row_taps: Vec<Vec<Tap>>,
    up: CellUpsampler,
    rate: Vec<f32>,
}

impl Blur {
    /// Prepares the blur of `rgb` (`width × height`, planar) at the per-cell
    /// sampling rates `rate` (`nx × ny`, input pixels per resolvable cycle);
    /// `None` when no pixel needs it.
    pub fn new(
        rgb: &[Vec<f32>; 3],
        width: usize,
        height: usize,
        rate: &[f32],
        nx: usize,
        ny: usize,
    ) -> Option<Blur> {
        let max_rate = rate.iter().cloned().fold(0.0f32, f32::max);
        if !(max_rate >= 1.0) || (width < 2 && height < 2) {
            return None; // nothing to blur, or one pixel to blur it with
        }
        let mut levels = vec![Level { w: width, h: height, px: Vec::new() }, first_level(rgb, width, height)];
        while (1usize << (levels.len() - 1)) as f32 <= max_rate {
            let last = levels.last().expect("level 1");
            if last.w < 2 && last.h < 2 {
                break;
            }
            let next = downsample(last);
            levels.push(next);
        }
        // Where each level is tapped for a full-resolution column and row.
        let taps = |len: usize, level_len: fn(&Level) -> usize| -> Vec<Vec<Tap>> {
            levels
                .iter()
                .enumerate()
                .map(|(e, l)| {
                    (0..len)
                        .map(|i| Tap::new((i as f32 + 0.5) / (1usize << e) as f32 - 0.5, level_len(l)))
                        .collect()
                })
                .collect()
        };
        let (col_taps, row_taps) = (taps(width, |l| l.w), taps(height, |l| l.h));
        Some(Blur {
            width,
            top: levels.len() - 1,
            levels,
            col_taps,
            row_taps,
            up: CellUpsampler::new(nx, ny, width, height),
            rate: rate.to_vec(),
        })
    }

    /// Row `y` of the blurred image into the planar rows `out` (`width` each);
    /// `rgb` must be the planes the blur was prepared from.
    ///
    /// Separable: each level the row needs is first interpolated vertically
    /// into a level-resolution row (`scratch`), so a pixel then costs one
    /// horizontal lerp per level instead of a four-tap gather (4× fewer loads;
    /// the same bilinear value up to rounding).
    pub fn row(&self, rgb: &[Vec<f32>; 3], y: usize, out: [&mut [f32]; 3], scratch: &mut BlurScratch) {
        let (w, top) = (self.width, self.top);
        let (pr, pg, pb) =
            (&rgb[0][y * w..(y + 1) * w], &rgb[1][y * w..(y + 1) * w], &rgb[2][y * w..(y + 1) * w]);
        self.up.fill_row(&self.rate, y, &mut scratch.cells, &mut scratch.rate);
        let rate = &scratch.rate[..w];

        // Each pixel's level e (0: not blurred), and the levels the row taps.
        scratch.level.clear();
        scratch.level.extend(rate.iter().map(|&r| if r >= 1.0 { level_of(r, top) as u8 } else { 0 }));
        let (e_min, e_max) = scratch
            .level
            .iter()
            .filter(|&&e| e > 0)
            .fold((u8::MAX, 0u8), |(lo, hi), &e| (lo.min(e), hi.max(e)));
        let rows = &mut scratch.levels;
        rows.resize_with(top + 1, Vec::new);
        if e_max > 0 {
            let first = (e_min as usize - 1).max(1);
            for (e, dst) in rows.iter_mut().enumerate().take(e_max as usize + 1).skip(first) {
                let (l, tap) = (&self.levels[e], self.row_taps[e][y]);
                let (a, b) = (&l.px[tap.i0 as usize * l.w..][..l.w], &l.px[tap.i1 as usize * l.w..][..l.w]);
                dst.clear();
                dst.extend(a.iter().zip(b).map(|(a, b)| {
                    [a[0] + (b[0] - a[0]) * tap.t, a[1] + (b[1] - a[1]) * tap.t, a[2] + (b[2] - a[2]) * tap.t]
                }));
            }
        }

        // Runs of one level (the rate is smooth, so runs are long): each run's
        // loop has its rows and taps fixed.
        let level = &scratch.level[..w];
        let [or, og, ob] = out;
        let mut x0 = 0;
        while x0 < w {
            let e = level[x0] as usize;
            let x1 = x0 + level[x0..].iter().position(|&l| l as usize != e).unwrap_or(w - x0);
            let span = x0..x1;
            let (or, og, ob) = (&mut or[span.clone()], &mut og[span.clone()], &mut ob[span.clone()]);
            if e == 0 {
                or.copy_from_slice(&pr[span.clone()]);
                og.copy_from_slice(&pg[span.clone()]);
                ob.copy_from_slice(&pb[span]);
                x0 = x1;
                continue;
            }
            // Level e with 2^(e−1) ≤ r < 2^e; level e−1 weighs
            // d = (2^e − r)/2^(e−1) = 2 − r·2^(1−e) (a power-of-two scale, exact),
            // which the clamp makes 0 for r ≥ 2^e on the top level.
            let s = 2.0 / (1usize << e) as f32;
            let (hi_row, hi_taps) = (&rows[e][..], &self.col_taps[e][span.clone()]);
            let outs = or.iter_mut().zip(og.iter_mut()).zip(ob.iter_mut());
            let it = outs.zip(hi_taps).zip(&rate[span.clone()]);
            let blend =
                |((r, g), b): ((&mut f32, &mut f32), &mut f32), lo: [f32; 3], hi: [f32; 3], rate: f32| {
                    let d = (2.0 - rate * s).clamp(0.0, 1.0);
                    *r = d * lo[0] + (1.0 - d) * hi[0];
                    *g = d * lo[1] + (1.0 - d) * hi[1];
                    *b = d * lo[2] + (1.0 - d) * hi[2];
                };
            if e == 1 {
                // Level 0 sampled at a pixel centre is the pixel itself.
                let px = pr[span.clone()].iter().zip(&pg[span.clone()]).zip(&pb[span]);
                for (((o, &t), &rate), ((&r, &g), &b)) in it.zip(px) {
                    blend(o, [r, g, b], sample_row(hi_row, t), rate);
                }
            } else {
                let (lo_row, lo_taps) = (&rows[e - 1][..], &self.col_taps[e - 1][span]);
                for (((o, &t), &rate), &tl) in it.zip(lo_taps) {
                    blend(o, sample_row(lo_row, tl), sample_row(hi_row, t), rate);
                }
            }
            x0 = x1;
        }
    }
}

/// Working rows of [`Blur::row`], one per rendering thread, reused across rows.
#[derive(Debug, Default)]
pub struct BlurScratch {
    cells: Vec<f32>,
    rate: Vec<f32>,
    /// Each pixel's level (0: not blurred).
    level: Vec<u8>,
    /// `levels[e]`: level e interpolated vertically at the current row.
    levels: Vec<Vec<[f32; 3]>>,
}

/// The pyramid level whose blend serves sampling rate `r ≥ 1`: `e` with
/// `2^(e−1) ≤ r < 2^e` (the float's exponent plus one), at most `top`.
#[inline(always)]
fn level_of(r: f32, top: usize) -> usize {
    ((((r.min(f32::MAX).to_bits() >> 23) as usize) - 127) + 1).min(top)
}

/// Where a level is tapped along one axis: the two samples and the weight of
/// the second, extrapolating at the borders.
#[derive(Debug, Clone, Copy)]
struct Tap {
    i0: u32,
    i1: u32,
    t: f32,
}

impl Tap {
    fn new(f: f32, n: usize) -> Tap {
        if n < 2 {
            return Tap { i0: 0, i1: 0, t: 0.0 };
        }
        let i = (f.floor().max(0.0) as usize).min(n - 2);
        Tap { i0: i as u32, i1: i as u32 + 1, t: f - i as f32 }
    }
}

/// Horizontal tap of a vertically interpolated level row at a
/// full-resolution column, clamping negatives to 0 (pcond).
#[inline(always)]
fn sample_row(row: &[[f32; 3]], cx: Tap) -> [f32; 3] {
    let (a, b) = (row[cx.i0 as usize], row[cx.i1 as usize]);
    [
        (a[0] + (b[0] - a[0]) * cx.t).max(0.0),
        (a[1] + (b[1] - a[1]) * cx.t).max(0.0),
        (a[2] + (b[2] - a[2]) * cx.t).max(0.0),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shaler_fit_values() {
        assert!((resolvable_cpd(100.0) - 47.5).abs() < 0.1);
        assert!((resolvable_cpd(1.0) - 31.5).abs() < 0.1);
        assert!((resolvable_cpd(0.01) - 5.3).abs() < 0.1);
    }

    /// The blurred image's planes (the input itself when no pixel needs blurring).
    fn blur(rgb: &mut [Vec<f32>; 3], width: usize, height: usize, rate: &[f32], nx: usize, ny: usize) {
        let Some(blur) = Blur::new(rgb, width, height, rate, nx, ny) else {
            return;
        };
        let mut out = [vec![0.0; width * height], vec![0.0; width * height], vec![0.0; width * height]];
        let mut scratch = BlurScratch::default();
        for y in 0..height {
            let [r, g, b] = &mut out;
            let at = y * width..(y + 1) * width;
            blur.row(rgb, y, [&mut r[at.clone()], &mut g[at.clone()], &mut b[at]], &mut scratch);
        }
        *rgb = out;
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
