//! Tone curves: Ward Larson, Rushmeier & Piatko 1997 histogram adjustment
//! (the default), Ward 1994's contrast-based scale factor, Tumblin &
//! Rushmeier 1999, and a plain log-mean linear scale (docs/science.md §1–3).
//!
//! A [`ToneCurve`] maps world luminance (cd/m²) to a display value, linear,
//! 1.0 = the display's peak `Ldmax`. It is small and serialisable: it is the
//! heart of a frame's plan.

pub mod tvi;
pub mod ward97;

use crate::colour::{DisplaySpace, GamutMapping};
use serde::{Deserialize, Serialize};

/// The display the frames are mapped for.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Display {
    /// Peak luminance `Ldmax`, cd/m².
    pub ld_max_cd_m2: f64,
    /// Dynamic range `Ldmax / Ldmin`.
    pub ld_range: f64,
    /// Its colour space: primaries, white and transfer function.
    #[serde(default)]
    pub space: DisplaySpace,
    /// How colours outside its gamut are brought in.
    #[serde(default)]
    pub gamut: GamutMapping,
}

impl Default for Display {
    fn default() -> Self {
        Display::of(DisplaySpace::default())
    }
}

impl Display {
    /// A display of this space with its default peak and range.
    pub fn of(space: DisplaySpace) -> Display {
        Display {
            ld_max_cd_m2: space.default_ld_max_cd_m2(),
            ld_range: space.default_ld_range(),
            space,
            gamut: GamutMapping::default(),
        }
    }
}

impl Display {
    /// Black level `Ldmin = Ldmax / range`, cd/m².
    pub fn ld_min_cd_m2(&self) -> f64 {
        self.ld_max_cd_m2 / self.ld_range
    }
    /// The geometric middle `Lmid = sqrt(Ldmax · Ldmin)`, cd/m².
    pub fn ld_mid_cd_m2(&self) -> f64 {
        (self.ld_max_cd_m2 * self.ld_min_cd_m2()).sqrt()
    }
}

/// A world-to-display mapping.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "snake_case")]
pub enum ToneCurve {
    /// Ward 97 histogram mode: `Ld = exp(ln Ldmin + ln(Ldmax/Ldmin) · P(ln Lw))`,
    /// display value `(Ld − Ldmin)/(Ldmax − Ldmin)`.
    Histogram {
        /// Lower edge of the histogram, ln cd/m².
        ln_lo: f64,
        /// Upper edge, ln cd/m².
        ln_hi: f64,
        /// Cumulative distribution at the bin edges (bins + 1 values, 0 … 1).
        cdf: Vec<f64>,
        /// Display black level, cd/m².
        ld_min_cd_m2: f64,
        /// Display peak, cd/m².
        ld_max_cd_m2: f64,
    },
    /// A linear scale `Ld = scale · Lw`, display value `Ld / Ldmax` (no
    /// black-level offset, as pcond's linear mode).
    Linear {
        /// Display cd/m² per world cd/m².
        scale: f64,
        /// Display peak, cd/m².
        ld_max_cd_m2: f64,
    },
    /// A fade between two curves: display value `(1 − w) low + w high`, each
    /// clipped to 1 first (a convex blend of monotone curves is monotone).
    Blend {
        /// The curve at weight 0.
        low: Box<ToneCurve>,
        /// The curve at weight 1.
        high: Box<ToneCurve>,
        /// Weight of `high`, 0 … 1.
        weight: f64,
    },
    /// Tumblin–Rushmeier 1999: `Ld = m Lda (Lw/Lwa)^k`, display value `Ld / Ldmax`.
    Power {
        /// World adaptation luminance, cd/m².
        lwa_cd_m2: f64,
        /// Exponent `γ(Lwa)/γ(Lda)`.
        exponent: f64,
        /// `m · Lda`, cd/m².
        m_lda_cd_m2: f64,
        /// Display peak, cd/m².
        ld_max_cd_m2: f64,
    },
}

impl ToneCurve {
    /// Display luminance (cd/m²) of world luminance `lw_cd_m2`.
    pub fn display_lum_cd_m2(&self, lw_cd_m2: f64) -> f64 {
        match self {
            ToneCurve::Histogram { ld_min_cd_m2, ld_max_cd_m2, .. } => {
                let p = self.cdf_at(lw_cd_m2);
                (ld_min_cd_m2.ln() + (ld_max_cd_m2 / ld_min_cd_m2).ln() * p).exp()
            }
            ToneCurve::Linear { scale, .. } => scale * lw_cd_m2,
            ToneCurve::Power { lwa_cd_m2, exponent, m_lda_cd_m2, .. } => {
                m_lda_cd_m2 * (lw_cd_m2 / lwa_cd_m2).max(0.0).powf(*exponent)
            }
            ToneCurve::Blend { low, high, weight } => {
                (1.0 - weight) * low.display_lum_cd_m2(lw_cd_m2) + weight * high.display_lum_cd_m2(lw_cd_m2)
            }
        }
    }

    /// Display luminance of display value 0, cd/m²: the histogram mode's
    /// black level `Ldmin` (its values start there), 0 for the others.
    pub fn display_black_cd_m2(&self) -> f64 {
        match self {
            ToneCurve::Histogram { ld_min_cd_m2, .. } => *ld_min_cd_m2,
            ToneCurve::Linear { .. } | ToneCurve::Power { .. } => 0.0,
            ToneCurve::Blend { low, high, weight } => {
                (1.0 - weight) * low.display_black_cd_m2() + weight * high.display_black_cd_m2()
            }
        }
    }

    /// Display value of `lw_cd_m2`, linear, 1.0 = `Ldmax` (not clipped).
    pub fn display_value(&self, lw_cd_m2: f64) -> f64 {
        if !(lw_cd_m2 >= crate::grid::LUM_MIN_CD_M2) {
            return 0.0;
        }
        match self {
            ToneCurve::Histogram { ld_min_cd_m2, ld_max_cd_m2, .. } => {
                (self.display_lum_cd_m2(lw_cd_m2) - ld_min_cd_m2) / (ld_max_cd_m2 - ld_min_cd_m2)
            }
            ToneCurve::Linear { ld_max_cd_m2, .. } | ToneCurve::Power { ld_max_cd_m2, .. } => {
                self.display_lum_cd_m2(lw_cd_m2) / ld_max_cd_m2
            }
            // Each curve clipped to what the display shows before the blend:
            // a linear fallback far above white must not pull the blend up
            // to white until the weight is all but 1.
            ToneCurve::Blend { low, high, weight } => {
                (1.0 - weight) * low.display_value(lw_cd_m2).min(1.0)
                    + weight * high.display_value(lw_cd_m2).min(1.0)
            }
        }
    }

    /// The cumulative distribution `P(ln Lw)` (histogram mode; 0 otherwise).
    pub fn cdf_at(&self, lw_cd_m2: f64) -> f64 {
        match self {
            ToneCurve::Histogram { ln_lo, ln_hi, cdf, .. } => {
                let bins = cdf.len() - 1;
                let t = (lw_cd_m2.max(1e-30).ln() - ln_lo) / (ln_hi - ln_lo) * bins as f64;
                if !(t > 0.0) {
                    return 0.0;
                }
                if t >= bins as f64 {
                    return 1.0;
                }
                let i = t as usize;
                cdf[i] + (cdf[i + 1] - cdf[i]) * (t - i as f64)
            }
            _ => 0.0,
        }
    }

    /// Whether this is the histogram mode (else a linear or power fallback).
    pub fn is_histogram(&self) -> bool {
        match self {
            ToneCurve::Histogram { .. } => true,
            ToneCurve::Blend { weight, .. } => *weight >= 0.5,
            _ => false,
        }
    }
}

/// Ward 1994 contrast-based scale factor (docs/science.md §1):
/// `m = [(1.219 + Lda^0.4)/(1.219 + Lwa^0.4)]^2.5`, `Lda = Ldmax/2`.
pub fn ward94(lwa_cd_m2: f64, display: &Display) -> ToneCurve {
    let lda = display.ld_max_cd_m2 / 2.0;
    let m = ((1.219 + lda.powf(0.4)) / (1.219 + lwa_cd_m2.max(0.0).powf(0.4))).powf(2.5);
    ToneCurve::Linear { scale: m, ld_max_cd_m2: display.ld_max_cd_m2 }
}

/// Tumblin–Rushmeier, 1999 revision (docs/science.md §2), `Lda = 20`, `Cmax = 100`.
pub fn tumblin99(lwa_cd_m2: f64, display: &Display) -> ToneCurve {
    const LDA: f64 = 20.0;
    const CMAX: f64 = 100.0;
    let gamma = |l: f64| if l <= 100.0 { 1.855 + 0.4 * (l + 2.3e-5).log10() } else { 2.655 };
    let lwa = lwa_cd_m2.max(1e-7);
    // docs/science.md §2 writes `ln Lda` here (the 1999 paper's form); kept as written.
    let gamma_wd = gamma(lwa) / (1.855 + 0.4 * LDA.ln());
    let m = CMAX.powf((gamma_wd - 1.0) / 2.0);
    ToneCurve::Power {
        lwa_cd_m2: lwa,
        exponent: gamma(lwa) / gamma(LDA),
        m_lda_cd_m2: m * LDA,
        ld_max_cd_m2: display.ld_max_cd_m2,
    }
}

/// Log-mean to the geometric middle of the display, `Ld = Lw · Lmid / Lwa`.
pub fn log_mean_linear(lwa_cd_m2: f64, display: &Display) -> ToneCurve {
    ToneCurve::Linear {
        scale: display.ld_mid_cd_m2() / lwa_cd_m2.max(1e-7),
        ld_max_cd_m2: display.ld_max_cd_m2,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ward94_maps_display_adaptation_to_itself() {
        let d = Display::default();
        let c = ward94(50.0, &d);
        assert!((c.display_lum_cd_m2(50.0) - 50.0).abs() < 1e-9);
    }

    #[test]
    fn tumblin_at_lwa_gives_m_lda() {
        let d = Display::default();
        let c = tumblin99(10.0, &d);
        if let ToneCurve::Power { m_lda_cd_m2, .. } = c {
            assert!((c.display_lum_cd_m2(10.0) - m_lda_cd_m2).abs() < 1e-9);
        } else {
            panic!("not a power curve");
        }
    }

    #[test]
    fn linear_maps_log_mean_to_middle() {
        let d = Display::default();
        assert!((log_mean_linear(3.0, &d).display_lum_cd_m2(3.0) - 10.0).abs() < 1e-9);
    }
}
