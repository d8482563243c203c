//! The validated configuration of a run: every option with its unit and
//! default, serialisable so that reports and state files echo what ran.

use crate::adapt;
use crate::curve::{ward97::Ceiling, Display};
use crate::error::{Error, Result};
use crate::input::ReadOptions;
use serde::{Deserialize, Serialize};

/// The tone-mapping operator.
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Operator {
    /// Ward Larson, Rushmeier & Piatko 1997 histogram adjustment.
    #[default]
    Ward97,
    /// Ward 1994 contrast-based scale factor.
    Ward94,
    /// Tumblin & Rushmeier 1999.
    Tumblin99,
    /// Log-mean to the geometric middle of the display.
    Linear,
}

/// Whether a visibility effect runs.
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum EffectMode {
    /// Run when the frame needs it (pcond's skip rules, with hysteresis).
    #[default]
    Auto,
    /// Always run.
    On,
    /// Never run.
    Off,
}

/// The three visibility effects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Effects {
    /// Veiling glare.
    pub glare: EffectMode,
    /// Scotopic colour loss.
    pub scotopic: EffectMode,
    /// Acuity loss.
    pub acuity: EffectMode,
}

impl Default for Effects {
    fn default() -> Self {
        Effects { glare: EffectMode::Auto, scotopic: EffectMode::Auto, acuity: EffectMode::Auto }
    }
}

/// Speed against exactness of the per-pixel work (issue 6).
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Quality {
    /// The yardstick: the tone curve evaluated by its formula for every
    /// pixel, in f64.
    Exact,
    /// The tone curve from a 4096-entry table over ln L, interpolated.
    #[default]
    Balanced,
    /// A 1024-entry table indexed by a polynomial log2 from the float's bits.
    Fast,
}

/// What happens to the eye at a hard cut.
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum OnCut {
    /// Start in the steady state of the new shot (an edit is not a light change).
    #[default]
    Reset,
    /// Adapt through the cut like any light change.
    Adapt,
}

/// Reads a cut list: one frame number per line that starts a new shot;
/// blank lines and `#` comments are skipped (what an edit decision list
/// exports reduce to).
pub fn read_cut_list(path: &std::path::Path) -> crate::error::Result<Vec<i64>> {
    let text = std::fs::read_to_string(path).map_err(|e| crate::error::Error::io(path, e))?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let t = line.split('#').next().unwrap_or("").trim();
        if t.is_empty() {
            continue;
        }
        let n = t.parse::<i64>().map_err(|_| crate::error::Error::CutList {
            path: path.to_path_buf(),
            line: i + 1,
            text: t.to_string(),
        })?;
        out.push(n);
    }
    Ok(out)
}

/// Hard-cut handling.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cuts {
    /// Detect cuts from the input's foveal images.
    pub detect: bool,
    /// Frame numbers that start a new shot (`--cuts FILE`).
    pub frames: Vec<i64>,
    /// What a cut does to the eye.
    pub on_cut: OnCut,
}

impl Default for Cuts {
    fn default() -> Self {
        Cuts { detect: true, frames: Vec::new(), on_cut: OnCut::Reset }
    }
}

/// Everything that decides the output of a run (the encoder options aside).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Config {
    /// How input files are read.
    pub read: ReadOptions,
    /// Horizontal field of view, degrees.
    pub fov_deg: f64,
    /// The display.
    pub display: Display,
    /// The operator.
    pub operator: Operator,
    /// Ward 97's ceiling.
    pub ceiling: Ceiling,
    /// The adaptation model.
    pub adaptation: adapt::Params,
    /// Visibility effects.
    pub effects: Effects,
    /// Hard cuts.
    pub cuts: Cuts,
    /// Frames per second; `None` = the file's `framesPerSecond`, else 24.
    pub fps: Option<f64>,
    /// Start in the steady state of the first N frames pooled (0 or 1 = the first frame).
    pub preroll_frames: usize,
    /// Speed against exactness.
    #[serde(default)]
    pub quality: Quality,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            read: ReadOptions::default(),
            fov_deg: 40.0,
            display: Display::default(),
            operator: Operator::Ward97,
            ceiling: Ceiling::Human,
            adaptation: adapt::Params::default(),
            effects: Effects::default(),
            cuts: Cuts::default(),
            fps: None,
            preroll_frames: 0,
            quality: Quality::Balanced,
        }
    }
}

impl Config {
    /// Checks every option's range; messages state the valid range.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(Error::InvalidOption(m));
        if !(self.fov_deg > 0.0 && self.fov_deg < 180.0) {
            return bad(format!("--fov must be in (0, 180) degrees, got {}", self.fov_deg));
        }
        if !(self.display.ld_max_cd_m2 > 0.0 && self.display.ld_max_cd_m2.is_finite()) {
            return bad(format!(
                "--ld-max must be a positive luminance in cd/m², got {}",
                self.display.ld_max_cd_m2
            ));
        }
        if !(self.display.ld_range > 1.0 && self.display.ld_range.is_finite()) {
            return bad(format!("--ld-range must be greater than 1, got {}", self.display.ld_range));
        }
        if let Some(n) = self.read.nits_per_unit {
            if !(n > 0.0 && n.is_finite()) {
                return bad(format!("--nits-per-unit must be positive, got {n}"));
            }
        }
        if let Some(f) = self.fps {
            if !(f > 0.0 && f <= 10_000.0) {
                return bad(format!("--fps must be in (0, 10000], got {f}"));
            }
        }
        let a = &self.adaptation;
        if !(a.time_scale > 0.0 && a.time_scale.is_finite()) {
            return bad(format!("--time-scale must be positive, got {}", a.time_scale));
        }
        if !(a.histogram_tau_s > 0.0 && a.histogram_tau_s.is_finite()) {
            return bad(format!("--histogram-tau must be positive seconds, got {}", a.histogram_tau_s));
        }
        if let Some(v) = a.max_speed_ev_per_s.filter(|v| !(*v > 0.0)) {
            return bad(format!("--max-speed must be positive EV per second, got {v}"));
        }
        if !(a.ev_up_per_s > 0.0 && a.ev_down_per_s > 0.0) {
            return bad("--ev-up and --ev-down must be positive EV per second".into());
        }
        Ok(())
    }
}
