//! Rendering one frame from its plan: acuity blur → veil → colour loss →
//! tone curve (SCIENCE.md §4 order), giving display-linear RGB (1.0 = Ldmax).
//! A pure function of the frame, its statistics and its plan, so any frame
//! can be rendered alone and gives the same bytes (docs/ARCHITECTURE.md).

use crate::config::Quality;
use crate::curve::ToneCurve;
use crate::effects::{acuity, glare, scotopic};
use crate::input::Frame;
use crate::plan::FramePlan;
use crate::stats::{Analyser, FrameStats};
use rayon::prelude::*;

/// The tone curve as rendering evaluates it: by formula (`exact`) or from a
/// table over `ln L` (`balanced`, `fast`); gives `display value / L`.
enum CurveEval<'a> {
    Exact(&'a ToneCurve),
    Table { ln0: f32, inv_step: f32, values: Vec<f32>, fast_log: bool },
}

/// Table range: the visible range of SCIENCE.md §0, ln 1e-7 … ln 1e7.
const TABLE_LN0: f64 = -16.118_095_650_958_32;
const TABLE_LN1: f64 = 16.118_095_650_958_32;

/// `ln x` from the float's bits: exponent plus a cubic for log2 of the
/// least-squares quartic for log2 of the mantissa (max error 1.9e-4 in log2,
/// 0.013 % in luminance).
#[inline]
fn fast_ln(x: f32) -> f32 {
    let bits = x.to_bits();
    let e = ((bits >> 23) & 0xff) as i32 - 127;
    let m = f32::from_bits((bits & 0x007f_ffff) | 0x3f80_0000) - 1.0;
    let log2_m = m * (1.438_545_4 + m * (-0.678_071_5 + m * (0.323_610_5 + m * -0.084_273_16)));
    (e as f32 + log2_m) * std::f32::consts::LN_2
}

impl<'a> CurveEval<'a> {
    fn new(curve: &'a ToneCurve, quality: Quality) -> CurveEval<'a> {
        let n = match quality {
            Quality::Exact => return CurveEval::Exact(curve),
            Quality::Balanced => 4096,
            Quality::Fast => 1024,
        };
        let step = (TABLE_LN1 - TABLE_LN0) / (n - 1) as f64;
        let values = (0..n)
            .map(|i| {
                let lw = (TABLE_LN0 + i as f64 * step).exp();
                (curve.display_value(lw) / lw) as f32
            })
            .collect();
        CurveEval::Table {
            ln0: TABLE_LN0 as f32,
            inv_step: (1.0 / step) as f32,
            values,
            fast_log: quality == Quality::Fast,
        }
    }

    #[inline]
    fn scale(&self, lum: f32) -> f32 {
        match self {
            CurveEval::Exact(c) => (c.display_value(lum as f64) / lum as f64) as f32,
            CurveEval::Table { ln0, inv_step, values, fast_log } => {
                if !(lum >= 1e-7) {
                    return 0.0;
                }
                // The table holds v/L, which varies slowly in ln L; interpolate linearly.
                let l = if *fast_log { fast_ln(lum) } else { lum.ln() };
                let t = ((l - ln0) * inv_step).clamp(0.0, (values.len() - 1) as f32);
                let i = (t as usize).min(values.len() - 2);
                let f = t - i as f32;
                // v/L falls with L like 1/L: interpolate its log for accuracy.
                let (a, b) = (values[i], values[i + 1]);
                if a > 0.0 && b > 0.0 {
                    a * (b / a).powf(f)
                } else {
                    a + (b - a) * f
                }
            }
        }
    }
}

/// Display-linear RGB of one frame, interleaved, 1.0 = the display's peak.
#[derive(Debug, Clone)]
pub struct DisplayImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `R, G, B` per pixel, display-linear, not clipped.
    pub rgb: Vec<f32>,
}

/// Renders `frame` with `plan`; `stats` must be the frame's own statistics.
pub fn render(frame: &Frame, stats: &FrameStats, plan: &FramePlan, analyser: &Analyser) -> DisplayImage {
    let (w, h) = (frame.width, frame.height);
    let view = &analyser.view;
    let (nx, ny) = (view.cells_x, view.cells_y);
    let glare_s = if plan.glare.ran { plan.glare.strength as f32 } else { 0.0 };
    let veil = if glare_s > 0.0 { analyser.veil(&stats.fovea_cd_m2) } else { None };

    // Acuity: blur the planes, at rates from the veiled foveal image as the eye sees it.
    let blurred;
    let planes: &[Vec<f32>; 3] = if plan.acuity.ran {
        let s = plan.acuity.strength as f32;
        let ratio = plan.adaptation_ratio;
        let mut rate: Vec<f32> = (0..ny)
            .flat_map(|cy| (0..nx).map(move |cx| (cx, cy)))
            .map(|(cx, cy)| {
                let i = cy * nx + cx;
                let mut l = stats.fovea_cd_m2[i];
                if let Some(v) = &veil {
                    l = (1.0 - glare_s * glare::VEIL_K) * l + glare_s * v[i];
                }
                let r = (acuity::PCOND_RATE_FACTOR * view.pixels_per_degree(cx, cy)
                    / acuity::resolvable_cpd(l as f64 * ratio)) as f32;
                if r > 1.0 {
                    1.0 + s * (r - 1.0)
                } else {
                    r
                }
            })
            .collect();
        acuity::copy_perimeter(&mut rate, nx, ny);
        let mut p = frame.rgb.clone();
        acuity::blur(&mut p, w, h, &rate, nx, ny);
        blurred = p;
        &blurred
    } else {
        &frame.rgb
    };

    let scot_s = if plan.scotopic.ran { plan.scotopic.strength as f32 } else { 0.0 };
    let ratio = plan.adaptation_ratio as f32;
    let keep = 1.0 - glare_s * glare::VEIL_K;
    let weights = frame.scotopic_weights;
    let curve = CurveEval::new(&plan.curve, plan.quality);
    let (sx, sy) = (nx as f32 / w as f32, ny as f32 / h as f32);
    let mut out = vec![0.0f32; w * h * 3];
    out.par_chunks_mut(w * 3).enumerate().for_each(|(y, row)| {
        let fy = (y as f32 + 0.5) * sy - 0.5;
        for x in 0..w {
            let i = y * w + x;
            let mut px = [planes[0][i], planes[1][i], planes[2][i]];
            if let Some(v) = &veil {
                let lv = glare_s * glare::bilinear_cells(v, nx, ny, (x as f32 + 0.5) * sx - 0.5, fy).max(0.0);
                px = [keep * px[0] + lv, keep * px[1] + lv, keep * px[2] + lv];
            }
            let mut lum = crate::colour::REC709_Y[0] * px[0]
                + crate::colour::REC709_Y[1] * px[1]
                + crate::colour::REC709_Y[2] * px[2];
            if scot_s > 0.0 {
                px = scotopic::apply(px, lum * ratio, &weights, scot_s);
                lum = crate::colour::REC709_Y[0] * px[0]
                    + crate::colour::REC709_Y[1] * px[1]
                    + crate::colour::REC709_Y[2] * px[2];
            }
            let o = &mut row[x * 3..x * 3 + 3];
            if lum > 0.0 {
                let k = curve.scale(lum);
                o[0] = px[0].max(0.0) * k;
                o[1] = px[1].max(0.0) * k;
                o[2] = px[2].max(0.0) * k;
            }
        }
    });
    DisplayImage { width: w, height: h, rgb: out }
}
