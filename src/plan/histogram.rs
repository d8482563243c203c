//! The planner's histogram: a frame's log-luminance histogram on the
//! global grid with its exact range and log sums, and the same kept through
//! time (smoothed bin by bin) as the shape the tone curve is built from.

use crate::curve::ward97;
use crate::grid::{bin_lower_ln, grid_ln_max, grid_ln_min, BINS_PER_LN, LUM_MIN_CD_M2};
use crate::stats::histogram::LogHistogram;
use crate::stats::{FrameStats, HistPart};
use serde::{Deserialize, Serialize};

use super::BLEND_FULL_FRACTION;

/// A histogram on the global grid with its exact range and log sums: a
/// frame's own, or the one smoothed through time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(super) struct RangedHistogram {
    pub(super) hist: LogHistogram,
    pub(super) ln_min: f64,
    pub(super) ln_max: f64,
    pub(super) sum_w_ln: f64,
    pub(super) sum_w: f64,
}

/// The frame's histogram: the samples and the foveal cells, the cells
/// blended with their `veiled` part at the glare's strength.
pub(super) fn frame_hist(stats: &FrameStats, veiled: Option<&HistPart>, glare: f64) -> RangedHistogram {
    let mut parts: Vec<(&HistPart, f64)> = vec![(&stats.samples, 1.0)];
    match (veiled, glare > 0.0) {
        (Some(v), true) => {
            parts.push((v, glare));
            if glare < 1.0 {
                parts.push((&stats.fovea, 1.0 - glare));
            }
        }
        _ => parts.push((&stats.fovea, 1.0)),
    }
    let mut s = RangedHistogram {
        hist: LogHistogram::default(),
        ln_min: f64::INFINITY,
        ln_max: f64::NEG_INFINITY,
        sum_w_ln: 0.0,
        sum_w: 0.0,
    };
    for (p, w) in parts {
        s.hist.add_scaled(&p.hist, w);
        if let (Some(a), Some(b)) = (p.ln_min, p.ln_max) {
            s.ln_min = s.ln_min.min(a);
            s.ln_max = s.ln_max.max(b);
        }
        s.sum_w_ln += w * p.sum_w_ln;
        s.sum_w += w * p.sum_w;
    }
    s
}

impl RangedHistogram {
    pub(super) fn log_mean_cd_m2(&self) -> f64 {
        if self.sum_w > 0.0 {
            (self.sum_w_ln / self.sum_w).exp()
        } else {
            LUM_MIN_CD_M2
        }
    }

    /// The same histogram moved by `delta_ln` (fractional shifts split a bin
    /// between its two neighbours).
    pub(super) fn shifted(&self, delta_ln: f64) -> RangedHistogram {
        let mut out = LogHistogram::default();
        let n = out.bins.len();
        let d = delta_ln * BINS_PER_LN;
        let (k, f) = (d.floor(), d - d.floor());
        for (i, &m) in self.hist.bins.iter().enumerate() {
            if m <= 0.0 {
                continue;
            }
            let j = i as f64 + k;
            let at = |j: f64| (j.max(0.0) as usize).min(n - 1);
            out.bins[at(j)] += m * (1.0 - f);
            if f > 0.0 {
                out.bins[at(j + 1.0)] += m * f;
            }
        }
        let clamp = |v: f64| v.clamp(grid_ln_min(), grid_ln_max());
        RangedHistogram {
            hist: out,
            ln_min: clamp(self.ln_min + delta_ln),
            ln_max: clamp(self.ln_max + delta_ln),
            sum_w_ln: self.sum_w_ln + delta_ln * self.sum_w,
            sum_w: self.sum_w,
        }
    }

    /// Log-mean of the central part of the weight (from `trim` to `1 − trim`), cd/m².
    pub(super) fn trimmed_log_mean_cd_m2(&self, trim: f64) -> f64 {
        let total = self.hist.total();
        if !(total > 0.0) {
            return LUM_MIN_CD_M2;
        }
        let (lo, hi) = (trim * total, (1.0 - trim) * total);
        let (mut acc, mut sw, mut swl) = (0.0, 0.0, 0.0);
        for (i, &m) in self.hist.bins.iter().enumerate() {
            if m <= 0.0 {
                continue;
            }
            let take = (acc + m).min(hi) - acc.max(lo);
            if take > 0.0 {
                sw += take;
                swl += take * (bin_lower_ln(i) + 0.5 / BINS_PER_LN);
            }
            acc += m;
        }
        if sw > 0.0 {
            (swl / sw).exp()
        } else {
            self.log_mean_cd_m2()
        }
    }

    pub(super) fn blend(&mut self, h: &RangedHistogram, alpha: f64) {
        if alpha >= 1.0 {
            *self = h.clone();
            return;
        }
        let keep = 1.0 - alpha;
        for (a, b) in self.hist.bins.iter_mut().zip(&h.hist.bins) {
            *a = *a * keep + *b * alpha;
        }
        self.sum_w_ln = self.sum_w_ln * keep + h.sum_w_ln * alpha;
        self.sum_w = self.sum_w * keep + h.sum_w * alpha;
        // Old weight decays geometrically; drop it once negligible.
        let total = self.hist.total();
        for a in self.hist.bins.iter_mut() {
            if *a < 1e-9 * total {
                *a = 0.0;
            }
        }
        match self.hist.occupied() {
            Some((lo, hi)) => {
                // The range moves as smoothly as the weights (not as their
                // union): a sudden new extreme would re-grid Ward 97's 100
                // bins and step the whole curve. Weight outside the range is
                // binned at its ends.
                // Four times slower than the weights: render noise moves a
                // frame's darkest and brightest samples every frame.
                let ease = |old: f64, new: f64| {
                    if old.is_finite() && new.is_finite() {
                        old + (new - old) * (1.0 - (1.0 - alpha).powf(0.25))
                    } else if new.is_finite() {
                        new
                    } else {
                        old
                    }
                };
                let (mn, mx) = (ease(self.ln_min, h.ln_min), ease(self.ln_max, h.ln_max));
                self.ln_min = mn.max(bin_lower_ln(lo));
                self.ln_max = mx.min(bin_lower_ln(hi) + 1.0 / BINS_PER_LN);
            }
            None => {
                self.ln_min = f64::INFINITY;
                self.ln_max = f64::NEG_INFINITY;
            }
        }
    }
}

/// Adds `h`'s weights, range and sums into `acc` (shot pooling).
pub(super) fn add_into(acc: &mut RangedHistogram, h: &RangedHistogram) {
    acc.hist.add_scaled(&h.hist, 1.0);
    acc.ln_min = acc.ln_min.min(h.ln_min);
    acc.ln_max = acc.ln_max.max(h.ln_max);
    acc.sum_w_ln += h.sum_w_ln;
    acc.sum_w += h.sum_w;
}

/// The weight of the histogram curve against the linear fallback when the
/// ceilings leave `remaining` of the histogram: a smooth step from pcond's
/// give-up point ([`ward97::TOLERANCE`]) to [`BLEND_FULL_FRACTION`].
pub fn histogram_weight(remaining: f64) -> f64 {
    let x = ((remaining - ward97::TOLERANCE) / (BLEND_FULL_FRACTION - ward97::TOLERANCE)).clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}
