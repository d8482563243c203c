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

use super::glare::bilinear_cells;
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

/// Blurs `rgb` (`width × height`, planar) in place according to the per-cell
/// sampling rates `rate` (`nx × ny`, input pixels per resolvable cycle).
pub fn blur(rgb: &mut [Vec<f32>; 3], width: usize, height: usize, rate: &[f32], nx: usize, ny: usize) {
    let max_rate = rate.iter().cloned().fold(0.0f32, f32::max);
    if !(max_rate >= 1.0) {
        return;
    }
    let base: Vec<[f32; 3]> = (0..width * height).map(|i| [rgb[0][i], rgb[1][i], rgb[2][i]]).collect();
    let mut levels = vec![Level { w: width, h: height, px: base }];
    while (1usize << (levels.len() - 1)) as f32 <= max_rate {
        let last = levels.last().expect("level 0");
        if last.w < 2 && last.h < 2 {
            break;
        }
        let next = downsample(last);
        levels.push(next);
    }
    let top = levels.len() - 1;
    let (sx, sy) = (nx as f32 / width as f32, ny as f32 / height as f32);
    let [r0, g0, b0] = rgb;
    r0.par_chunks_mut(width)
        .zip(g0.par_chunks_mut(width))
        .zip(b0.par_chunks_mut(width))
        .enumerate()
        .for_each(|(y, ((rr, gg), bb))| {
            let fy = (y as f32 + 0.5) * sy - 0.5;
            for x in 0..width {
                let r = bilinear_cells(rate, nx, ny, (x as f32 + 0.5) * sx - 0.5, fy);
                if !(r >= 1.0) {
                    continue;
                }
                // Level e with 2^(e−1) ≤ r < 2^e; level e−1 weighs d.
                let e = ((r.log2().floor() as usize) + 1).min(top);
                let pe = (1usize << e) as f32;
                let d = if e == top && r >= pe { 0.0 } else { ((pe - r) / (pe / 2.0)).clamp(0.0, 1.0) };
                let hi = sample3(&levels[e], x, y, e);
                // Level 0 sampled at a pixel centre is the pixel itself.
                let lo =
                    if e == 1 { levels[0].px[y * width + x] } else { sample3(&levels[e - 1], x, y, e - 1) };
                rr[x] = d * lo[0] + (1.0 - d) * hi[0];
                gg[x] = d * lo[1] + (1.0 - d) * hi[1];
                bb[x] = d * lo[2] + (1.0 - d) * hi[2];
            }
        });
}

/// Bilinear tap of level `e` at the position of full-resolution pixel `(x, y)`,
/// extrapolating at the borders and clamping negatives to 0 (pcond).
#[inline]
fn sample3(l: &Level, x: usize, y: usize, e: usize) -> [f32; 3] {
    let s = (1usize << e) as f32;
    let fx = (x as f32 + 0.5) / s - 0.5;
    let fy = (y as f32 + 0.5) / s - 0.5;
    let coord = |f: f32, n: usize| -> (usize, usize, f32) {
        if n < 2 {
            return (0, 0, 0.0);
        }
        let i = (f.floor().max(0.0) as usize).min(n - 2);
        (i, i + 1, f - i as f32)
    };
    let (x0, x1, tx) = coord(fx, l.w);
    let (y0, y1, ty) = coord(fy, l.h);
    let (a, b, c, d) = (l.px[y0 * l.w + x0], l.px[y0 * l.w + x1], l.px[y1 * l.w + x0], l.px[y1 * l.w + x1]);
    let mut o = [0.0; 3];
    for k in 0..3 {
        let top = a[k] + (b[k] - a[k]) * tx;
        let bot = c[k] + (d[k] - c[k]) * tx;
        o[k] = (top + (bot - top) * ty).max(0.0);
    }
    o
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
