//! The validated configuration of a run: every option with its unit and
//! default, serialisable so that reports and state files echo what ran.

use crate::adapt;
use crate::curve::{ward97::Ceiling, Display};
use crate::error::{Error, OptionError, Result, Setting};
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

/// Speed against exactness of the per-pixel work.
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
    /// A picture's own view (a Radiance `VIEW=` line) sets the field of
    /// view instead of `fov_deg` (the binary: unless `--fov` is given).
    #[serde(default)]
    pub fov_from_file: bool,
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
            fov_from_file: true,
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

/// Where a run's field of view came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FovSource {
    /// The options (`fov_deg` with `fov_from_file` off).
    Option,
    /// The first frame's own view.
    File,
    /// Neither: `fov_deg` as it is (40° unless set).
    Default,
}

/// The field of view a run used, and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunView {
    /// Horizontal field of view, degrees.
    pub fov_deg: f64,
    /// Where it came from.
    pub source: FovSource,
    /// The first frame's own view options, when it has some (`-vta -vh 182`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file_view: Option<String>,
}

impl Config {
    /// Takes the field of view from the first frame's own view when asked
    /// to and it has one (a parallel view has none); says which was used.
    pub fn resolve_view(&mut self, file: Option<&crate::input::FileView>) -> RunView {
        let file_view = file.map(|v| v.text.clone());
        let source = match file.and_then(|v| v.fov_deg) {
            Some(fov) if self.fov_from_file => {
                self.fov_deg = fov;
                FovSource::File
            }
            _ if self.fov_from_file => FovSource::Default,
            _ => FovSource::Option,
        };
        RunView { fov_deg: self.fov_deg, source, file_view }
    }

    /// Checks every option's range; messages state the valid range.
    pub fn validate(&self) -> Result<()> {
        let check = |setting: Setting, ok: bool, valid: &'static str, value: f64| {
            if ok {
                Ok(())
            } else {
                Err(Error::from(OptionError::OutOfRange { setting, valid, value }))
            }
        };
        let positive = |v: f64| v > 0.0 && v.is_finite();
        let fov = self.fov_deg;
        check(Setting::FovDeg, fov > 0.0 && fov < 180.0, "in (0, 180) degrees (a perspective view)", fov)?;
        let d = &self.display;
        check(Setting::LdMaxCdM2, positive(d.ld_max_cd_m2), "a positive luminance in cd/m²", d.ld_max_cd_m2)?;
        check(Setting::LdRange, d.ld_range > 1.0 && d.ld_range.is_finite(), "greater than 1", d.ld_range)?;
        if let Some(n) = self.read.nits_per_unit {
            check(Setting::NitsPerUnit, positive(n), "positive", n)?;
        }
        if let Some(f) = self.fps {
            check(Setting::Fps, f > 0.0 && f <= 10_000.0, "in (0, 10000]", f)?;
        }
        let a = &self.adaptation;
        check(Setting::TimeScale, positive(a.time_scale), "positive", a.time_scale)?;
        check(Setting::HistogramTauS, positive(a.histogram_tau_s), "positive seconds", a.histogram_tau_s)?;
        if let Some(v) = a.max_speed_ev_per_s {
            check(Setting::MaxSpeedEvPerS, v > 0.0, "positive EV per second", v)?;
        }
        check(Setting::EvUpPerS, a.ev_up_per_s > 0.0, "positive EV per second", a.ev_up_per_s)?;
        check(Setting::EvDownPerS, a.ev_down_per_s > 0.0, "positive EV per second", a.ev_down_per_s)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_option_out_of_range_names_the_setting_its_range_and_the_value() {
        assert!(Config::default().validate().is_ok());
        type Case = (fn(&mut Config), Setting, f64);
        let cases: [Case; 4] = [
            (|c| c.fov_deg = 180.0, Setting::FovDeg, 180.0),
            (|c| c.display.ld_range = 0.5, Setting::LdRange, 0.5),
            (|c| c.fps = Some(0.0), Setting::Fps, 0.0),
            (|c| c.adaptation.ev_down_per_s = -1.0, Setting::EvDownPerS, -1.0),
        ];
        for (set, want, v) in cases {
            let mut c = Config::default();
            set(&mut c);
            match c.validate() {
                Err(Error::InvalidOption(OptionError::OutOfRange { setting, value, .. })) => {
                    assert_eq!((setting, value), (want, v));
                }
                other => panic!("{want:?}: {other:?}"),
            }
        }
    }
}
