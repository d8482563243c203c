//! Histogram adjustment (Ward Larson, Rushmeier & Piatko 1997, §4), as
//! pcond implements it (docs/science.md §3; tests/data/pcond/README.md items 4–6):
//!
//! 1. range: top `1.01 ×` the brightest sample, bottom stretched by one extra
//!    bin below the darkest (whose half of bin 1 moves to bin 0);
//! 2. 100 bins of `ln L` over that range, re-binned from the global grid;
//! 3. ceiling loop: clip every bin to the linear ceiling
//!    `T Δb / ln(Ldmax/Ldmin)` (eq. 9) or the human ceiling
//!    `[ΔLt(Ld)/ΔLt(Lw)] T Δb Lw / (ln(Ldmax/Ldmin) Ld)` (eq. 12) at the bin
//!    centres, until the trimmings are ≤ 2.5 % of the total; the curve is the
//!    cumulative distribution at the start of the last pass;
//! 4. fallbacks to a linear scale when the scene fits the display or when
//!    the loop gives up (remaining total below 2.5 % of the original).
//!
//! The world threshold `ΔLt(Lw)` is a parameter so that the temporal stage
//! can substitute the threshold of a currently mal-adapted observer
//! (Irawan, Ferwerda & Marschner 2005).

use super::{
    tvi::{log10_tvi, tvi_cd_m2},
    Display, ToneCurve,
};
use crate::grid::{bin_lower_ln, BINS_PER_LN, LUM_MIN_CD_M2};
use serde::{Deserialize, Serialize};

/// Number of histogram bins (the paper's and pcond's 100).
pub const BINS: usize = 100;
/// Ceiling tolerance: 2.5 % of the total.
pub const TOLERANCE: f64 = 0.025;
/// Upper bound on ceiling iterations (pcond's loop converges in a handful).
pub const MAX_ITERATIONS: usize = 100;

/// Which ceiling limits the histogram.
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Ceiling {
    /// Never make a contrast more visible than in the world (paper eq. 12).
    #[default]
    Human,
    /// Never exaggerate contrast (paper eq. 9).
    Linear,
}

/// How a Ward 97 curve came about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Ward97Mode {
    /// Histogram adjustment.
    Histogram,
    /// The world range fits the display: linear scale.
    LinearFits,
    /// The ceiling loop gave up: linear scale.
    LinearGaveUp,
    /// No sample in the visible range (a black frame): linear scale.
    LinearEmpty,
}

impl Ward97Mode {
    /// The mode's name in reports: `histogram`, `linear_fits`, …
    pub fn name(self) -> &'static str {
        match self {
            Ward97Mode::Histogram => "histogram",
            Ward97Mode::LinearFits => "linear_fits",
            Ward97Mode::LinearGaveUp => "linear_gave_up",
            Ward97Mode::LinearEmpty => "linear_empty",
        }
    }
}

/// The result of building a Ward 97 curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Ward97 {
    /// The curve.
    pub curve: ToneCurve,
    /// Which path produced it.
    pub mode: Ward97Mode,
    /// Ceiling-loop passes.
    pub iterations: usize,
    /// Fraction of the histogram trimmed by the ceiling.
    pub trimmed_fraction: f64,
    /// Fraction of the histogram the ceilings left (1 without trimming).
    #[serde(default)]
    pub remaining_fraction: f64,
}

/// Inputs to [`build`]: a histogram on the global grid with its exact range.
pub struct Ward97Input<'a> {
    /// Weights per global bin.
    pub global: &'a [f64],
    /// Smallest `ln L` present.
    pub ln_min: f64,
    /// Largest `ln L` present.
    pub ln_max: f64,
    /// Adaptation (log-mean) luminance for the linear fallbacks, cd/m².
    pub lwa_cd_m2: f64,
    /// Which ceiling.
    pub ceiling: Ceiling,
    /// The display.
    pub display: Display,
    /// `ΔLt` of the observer at world luminance `Lw` (steady state: [`tvi_cd_m2`]).
    pub world_threshold: &'a dyn Fn(f64) -> f64,
    /// The ceiling loop stops once a pass trims no more than this fraction
    /// of the total: pcond's [`TOLERANCE`], or less for sequences, where the
    /// loop's stopping point must not move from frame to frame.
    pub stop_fraction: f64,
    /// Whether the loop may give up (pcond) when the ceilings leave less
    /// than [`TOLERANCE`] of the histogram; sequences ask it not to, and
    /// blend the curve with the linear fallback by what is left instead.
    pub may_give_up: bool,
}

/// The linear fallback scale: `ΔLt(Lmid)/ΔLt(Lwa)` with the human ceiling
/// (Ward 94 with the tvi), else `Lmid / Lwa` (docs/science.md §3.7).
pub fn linear_fallback(lwa_cd_m2: f64, ceiling: Ceiling, display: &Display) -> ToneCurve {
    let lwa = lwa_cd_m2.max(LUM_MIN_CD_M2);
    let lmid = display.ld_mid_cd_m2();
    let scale = match ceiling {
        Ceiling::Human => tvi_cd_m2(lmid) / tvi_cd_m2(lwa),
        Ceiling::Linear => lmid / lwa,
    };
    ToneCurve::Linear { scale, ld_max_cd_m2: display.ld_max_cd_m2 }
}

/// pcond's histogram range for data in `[ln_min, ln_max]`: returns
/// `(lo, hi, halve)`; `halve` says whether bin 1's half moves to bin 0.
pub fn histogram_range(ln_min: f64, ln_max: f64) -> (f64, f64, bool) {
    let hi = ln_max + 1.01f64.ln();
    let floor = LUM_MIN_CD_M2.ln();
    if ln_min > floor + 1e-9 {
        (hi - (hi - ln_min) * BINS as f64 / (BINS as f64 - 1.0), hi, true)
    } else {
        (floor, hi, false)
    }
}

/// Re-bins global-grid weights into `BINS` bins over `[lo, hi]`, spreading
/// each global bin uniformly over its part inside the data range `[dmin, dmax]`.
pub fn rebin(global: &[f64], dmin: f64, dmax: f64, lo: f64, hi: f64) -> Vec<f64> {
    let mut out = vec![0.0; BINS];
    let db = (hi - lo) / BINS as f64;
    for (j, &m) in global.iter().enumerate() {
        if m <= 0.0 {
            continue;
        }
        let a = bin_lower_ln(j).max(dmin).max(lo);
        let b = (bin_lower_ln(j) + 1.0 / BINS_PER_LN).min(dmax).min(hi);
        if b <= a {
            // Wholly outside the data range (a smoothed histogram's range
            // eases behind its weights): to the end bin at that side. Below,
            // that is the bin holding `dmin`, which sits on a bin edge in
            // pcond's range (exactly one bin above `lo`): the index is taken
            // from just inside, or rounding would send the weight to bin 0
            // on one frame and bin 1 on the next.
            let k = if a <= dmin.max(lo) {
                (((dmin.max(lo) - lo) / db + 1e-6) as usize).min(BINS - 1)
            } else {
                BINS - 1
            };
            out[k] += m;
            continue;
        }
        let ka = (((a - lo) / db).floor().max(0.0) as usize).min(BINS - 1);
        let kb = (((b - lo) / db).floor().max(0.0) as usize).min(BINS - 1);
        for (k, o) in out.iter_mut().enumerate().take(kb + 1).skip(ka) {
            let ea = (lo + k as f64 * db).max(a);
            let eb = (lo + (k + 1) as f64 * db).min(b);
            if eb > ea {
                *o += m * (eb - ea) / (b - a);
            } else if ka == kb {
                *o += m;
            }
        }
    }
    out
}

fn cumulative(h: &[f64]) -> (Vec<f64>, f64) {
    let total: f64 = h.iter().sum();
    let mut cdf = Vec::with_capacity(h.len() + 1);
    let mut acc = 0.0;
    cdf.push(0.0);
    for &v in h {
        acc += v;
        cdf.push(if total > 0.0 { acc / total } else { 0.0 });
    }
    if let Some(last) = cdf.last_mut() {
        *last = 1.0;
    }
    (cdf, total)
}

/// Builds the Ward 97 curve of a histogram.
pub fn build(input: &Ward97Input<'_>) -> Ward97 {
    let d = &input.display;
    let fallback = |mode| Ward97 {
        curve: linear_fallback(input.lwa_cd_m2, input.ceiling, d),
        mode,
        iterations: 0,
        trimmed_fraction: 0.0,
        remaining_fraction: 0.0,
    };
    let total0: f64 = input.global.iter().sum();
    if !(total0 > 0.0) || !input.ln_min.is_finite() || !input.ln_max.is_finite() {
        return fallback(Ward97Mode::LinearEmpty);
    }
    let (lo, hi, halve) = histogram_range(input.ln_min, input.ln_max);
    let ln_dyn = d.ld_range.ln();
    if hi - lo <= ln_dyn {
        return fallback(Ward97Mode::LinearFits);
    }
    let mut h = rebin(input.global, input.ln_min, input.ln_max, lo, hi);
    if halve {
        let half = h[1] / 2.0;
        h[0] += half;
        h[1] = half;
    }
    let db = (hi - lo) / BINS as f64;
    let ld_min = d.ld_min_cd_m2();
    let centres: Vec<f64> = (0..BINS).map(|i| (lo + (i as f64 + 0.5) * db).exp()).collect();
    // The world side of the human ceiling depends only on the bin: once per
    // build, as `Lw / (ΔLt(Lw) ln(Ldmax/Ldmin))`.
    let world: Vec<f64> = match input.ceiling {
        Ceiling::Human => centres.iter().map(|&lw| lw / ((input.world_threshold)(lw) * ln_dyn)).collect(),
        Ceiling::Linear => Vec::new(),
    };
    let (ln_ld_min, ln10) = (ld_min.ln(), std::f64::consts::LN_10);
    let original: f64 = h.iter().sum();
    let tol = TOLERANCE * original;
    let mut iterations = 0;
    loop {
        let (cdf, total) = cumulative(&h);
        if (input.may_give_up && total < tol) || !(total > 0.0) {
            let mut r = fallback(Ward97Mode::LinearGaveUp);
            r.iterations = iterations;
            r.remaining_fraction = total / original;
            return r;
        }
        iterations += 1;
        let mut trimmed = 0.0;
        for i in 0..BINS {
            let c = match input.ceiling {
                Ceiling::Linear => 1.0 / ln_dyn,
                Ceiling::Human => {
                    // ΔLt(Ld)/Ld in log10, with Ld from the current curve.
                    let p = 0.5 * (cdf[i] + cdf[i + 1]);
                    let x = (ln_ld_min + ln_dyn * p) / ln10;
                    // 10^y as exp(y ln 10): the loop's hot spot, and exp is cheaper than powf.
                    ((log10_tvi(x) - x) * std::f64::consts::LN_10).exp() * world[i]
                }
            };
            let ceiling = total * db * c;
            if h[i] > ceiling {
                trimmed += h[i] - ceiling;
                h[i] = ceiling;
            }
        }
        if trimmed <= input.stop_fraction * total || iterations >= MAX_ITERATIONS {
            return Ward97 {
                curve: ToneCurve::Histogram {
                    ln_lo: lo,
                    ln_hi: hi,
                    cdf,
                    ld_min_cd_m2: ld_min,
                    ld_max_cd_m2: d.ld_max_cd_m2,
                },
                mode: Ward97Mode::Histogram,
                iterations,
                trimmed_fraction: 1.0 - (total - trimmed) / original,
                remaining_fraction: (total - trimmed) / original,
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::bin_of_ln;
    use crate::stats::histogram::LogHistogram;

    fn hist_of(lums: &[(f64, f64)]) -> (LogHistogram, f64, f64) {
        let mut h = LogHistogram::default();
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &(l, w) in lums {
            h.add(l.ln(), w);
            lo = lo.min(l.ln());
            hi = hi.max(l.ln());
        }
        (h, lo, hi)
    }

    fn run(h: &LogHistogram, lo: f64, hi: f64, ceiling: Ceiling) -> Ward97 {
        build(&Ward97Input {
            global: &h.bins,
            ln_min: lo,
            ln_max: hi,
            lwa_cd_m2: 10.0,
            ceiling,
            display: Display::default(),
            world_threshold: &tvi_cd_m2,
            stop_fraction: TOLERANCE,
            may_give_up: true,
        })
    }

    #[test]
    fn a_scene_that_fits_the_display_is_linear() {
        let (h, lo, hi) = hist_of(&[(1.0, 1.0), (50.0, 1.0)]);
        let r = run(&h, lo, hi, Ceiling::Linear);
        assert_eq!(r.mode, Ward97Mode::LinearFits);
        assert!((r.curve.display_lum_cd_m2(10.0) - 10.0).abs() < 1e-9);
    }

    #[test]
    fn a_uniform_histogram_needs_no_trimming() {
        // Every bin far below the linear ceiling: weight spread evenly over 8 decades.
        let pts: Vec<(f64, f64)> = (0..=800).map(|i| (10f64.powf(-2.0 + i as f64 / 100.0), 1.0)).collect();
        let (h, lo, hi) = hist_of(&pts);
        let r = run(&h, lo, hi, Ceiling::Linear);
        assert_eq!(r.mode, Ward97Mode::Histogram);
        assert_eq!(r.iterations, 1);
        assert!(r.trimmed_fraction < 1e-12);
        // Equalisation of a uniform histogram is ~linear in log: the middle maps to the middle.
        let mid = r.curve.display_lum_cd_m2(100.0);
        assert!((mid.log10() - 1.0).abs() < 0.05, "{mid}");
    }

    #[test]
    fn a_spike_is_clipped_to_the_linear_ceiling() {
        // A broad floor over six decades plus a spike at 1 cd/m²: naive
        // equalisation would give the spike most of the display; the linear
        // ceiling limits every bin to T Δb / ln 100, so contrast is never exaggerated.
        let mut pts: Vec<(f64, f64)> =
            (0..=600).map(|i| (10f64.powf(-2.0 + i as f64 / 100.0), 1.0)).collect();
        pts.push((1.0, 3000.0));
        let (h, lo, hi) = hist_of(&pts);
        let r = run(&h, lo, hi, Ceiling::Linear);
        assert_eq!(r.mode, Ward97Mode::Histogram, "{r:?}");
        assert!(r.iterations >= 2);
        assert!(r.trimmed_fraction > 0.5, "{}", r.trimmed_fraction);
        for i in 0..200 {
            let a = 10f64.powf(-2.0 + i as f64 * 0.03);
            let b = a * 1.2;
            let s = (r.curve.display_lum_cd_m2(b) / r.curve.display_lum_cd_m2(a)).ln() / 1.2f64.ln();
            // Naive equalisation gives the spike a slope near 27. pcond keeps the
            // curve from the start of the last pass, whose bins may still exceed
            // the ceiling by up to 2.5 % of the total (here ≈ 0.8 ceilings).
            assert!(s < 2.0, "slope {s} at {a}");
        }
    }

    #[test]
    fn too_few_occupied_bins_give_up() {
        // A single spike per extreme with nothing between: everything is trimmed.
        let (h, lo, hi) = hist_of(&[(0.001, 1.0), (1e5, 1.0)]);
        let r = run(&h, lo, hi, Ceiling::Linear);
        assert_eq!(r.mode, Ward97Mode::LinearGaveUp);
    }

    #[test]
    fn rebin_keeps_weight_and_range() {
        let (h, lo, hi) = hist_of(&[(0.5, 3.0), (2.0, 1.0), (900.0, 2.0)]);
        let (a, b, _) = histogram_range(lo, hi);
        let r = rebin(&h.bins, lo, hi, a, b);
        assert!((r.iter().sum::<f64>() - 6.0).abs() < 1e-12);
        assert!(r[0] + r[1] > 2.9, "darkest sample lands at the bottom: {:?}", &r[..3]);
        assert!(r[BINS - 1] + r[BINS - 2] > 1.9);
        let _ = bin_of_ln(0.0);
    }

    #[test]
    fn curve_is_monotone_and_bounded() {
        let pts: Vec<(f64, f64)> =
            (0..500).map(|i| (10f64.powf(-3.0 + (i as f64 * 0.37) % 7.0), 1.0 + (i % 7) as f64)).collect();
        let (h, lo, hi) = hist_of(&pts);
        for c in [Ceiling::Human, Ceiling::Linear] {
            let r = run(&h, lo, hi, c);
            let mut prev = -1.0;
            for i in 0..1000 {
                let v = r.curve.display_value(10f64.powf(-4.0 + i as f64 * 0.009));
                assert!(v >= prev - 1e-12 && v.is_finite());
                prev = v;
            }
        }
    }
}
