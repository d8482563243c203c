//! What the fold hands rendering for one frame ([`FramePlan`]), and the
//! fold's state between frames ([`PlanState`]), which checkpoints and farm
//! state files carry.

use super::decision::{CurveMode, EffectDecision, Tracks};
use super::histogram::RangedHistogram;
use super::Planner;
use crate::adapt::{EyeReport, State};
use crate::config::Config;
use crate::curve::ToneCurve;
use crate::stats::structure::Structure;
use crate::stats::FrameStats;
use crate::view::View;
use serde::{Deserialize, Serialize};

/// Everything rendering needs for one frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FramePlan {
    /// Frame number.
    pub number: Option<i64>,
    /// The tone curve.
    pub curve: ToneCurve,
    /// How the curve came about.
    pub mode: CurveMode,
    /// Veiling glare.
    pub glare: EffectDecision,
    /// Scotopic colour loss.
    pub scotopic: EffectDecision,
    /// Acuity loss.
    pub acuity: EffectDecision,
    /// Displayed adaptation over the frame's target (`A / G`): > 1 while
    /// the eye is still light-adapted after a darkening.
    pub adaptation_ratio: f64,
    /// The frame's adaptation target `G` (the trimmed histogram log-mean the
    /// eye steps toward), cd/m².
    pub target_cd_m2: f64,
    /// The adaptation level the frame is displayed for, cd/m²: the model's
    /// state ([`EyeReport::adaptation_cd_m2`]) unless `--max-speed` holds it.
    #[serde(default)]
    pub display_adaptation_cd_m2: f64,
    /// Factor on the real luminance that colour loss sees: the cones'
    /// sensitivity relative to the steady state (1 adapted, less when the
    /// cones are light- or dark-adapted away from the frame).
    #[serde(default = "one")]
    pub colour_lum_scale: f64,
    /// The same for acuity, from the whole eye's adaptation.
    #[serde(default = "one")]
    pub acuity_lum_scale: f64,
    /// The eye.
    pub eye: EyeReport,
    /// The adaptation model's own state after the step (what
    /// [`PlanState::eye`] holds).
    #[serde(default)]
    pub eye_state: Option<State>,
    /// This frame starts a new shot.
    pub cut: bool,
    /// Structural change from the previous frame (0 … 2), for cut detection.
    pub cut_score: f64,
    /// How exactly rendering evaluates the curve.
    #[serde(default)]
    pub quality: crate::config::Quality,
    /// The display rendered for: its range, colour space and gamut mapping.
    #[serde(default)]
    pub display: crate::curve::Display,
    /// The 1° cell grid, columns × rows (what the veil and rates are on).
    #[serde(default)]
    pub cells: [usize; 2],
    /// The veil on each cell, cd/m², when glare runs (docs/science.md §4).
    #[serde(default, skip_serializing_if = "Option::is_none", with = "cells_base64")]
    pub veil_cd_m2: Option<Vec<f32>>,
    /// Acuity's sampling rate on each cell, pixels per resolvable cycle
    /// over the effect's strength (perimeter cells copied inward), when
    /// acuity runs.
    #[serde(default, skip_serializing_if = "Option::is_none", with = "cells_base64")]
    pub acuity_rate: Option<Vec<f32>>,
    /// The frame had no valid sample: the eye held its state through it.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub eye_held: bool,
}

/// Per-cell values in state files as base64 of their little-endian bytes:
/// exact, smaller and faster to read than JSON decimals (docs/bench.md).
mod cells_base64 {
    use base64::{engine::general_purpose::STANDARD, Engine as _};
    use serde::{de::Error as _, Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(cells: &Option<Vec<f32>>, s: S) -> Result<S::Ok, S::Error> {
        match cells {
            Some(v) => {
                let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
                s.serialize_some(&STANDARD.encode(bytes))
            }
            None => s.serialize_none(),
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Vec<f32>>, D::Error> {
        let Some(text) = Option::<String>::deserialize(d)? else {
            return Ok(None);
        };
        let bytes = STANDARD.decode(text).map_err(D::Error::custom)?;
        if bytes.len() % 4 != 0 {
            return Err(D::Error::custom("cell values are not whole f32s"));
        }
        Ok(Some(bytes.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect()))
    }
}

impl FramePlan {
    /// Veiling glare's strength as rendered (0 when it does not run).
    pub fn glare_strength(&self) -> f32 {
        if self.glare.ran {
            self.glare.strength as f32
        } else {
            0.0
        }
    }
}

fn one() -> f64 {
    1.0
}

/// The sequential state: adaptation, smoothed histogram, effect hysteresis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanState {
    pub(super) eye: Option<State>,
    pub(super) hist: Option<RangedHistogram>,
    pub(super) tracks: Tracks,
    /// The previous frame's structure grid, for cut detection.
    pub(super) prev_structure: Structure,
    pub(super) frames: u64,
    /// ln of the previous frame's displayed adaptation level (cd/m²), for
    /// the opt-in `--max-speed`.
    pub(super) prev_ln_display: f64,
    /// Weight of the histogram curve against the linear fallback (fades).
    pub(super) histogram_weight: f64,
    /// The last histogram-mode curve, for fading out of it.
    pub(super) last_histogram: Option<ToneCurve>,
}

impl PlanState {
    /// The adaptation model's state after the last frame planned (`None`
    /// before the first).
    pub fn eye(&self) -> Option<&State> {
        self.eye.as_ref()
    }
}

/// Plans one frame, `dt_s` after the frame whose state is `state`, for an
/// observer in that state: what [`Planner::resume`] and one
/// [`Planner::plan`] give, with the state after it. Render the plan with
/// [`crate::render::render`] or [`crate::render::render_codes`]. Each call
/// works out the view's glare weights again: for many frames keep a
/// [`Planner`].
pub fn plan_for_state(
    config: &Config,
    view: View,
    state: PlanState,
    stats: &FrameStats,
    dt_s: f64,
) -> (FramePlan, PlanState) {
    let mut p = Planner::resume(config, view, state);
    let plan = p.plan(stats, dt_s);
    (plan, p.state().clone())
}
