//! What the planner decided for a frame, as values: each effect's strength
//! and why (the rule and the measure it decided on), and how the curve came
//! about. The report writes them out, and words are made from them only
//! for people ([`std::fmt::Display`]).

use super::{EFFECT_FADE_S, GLARE_MIN_RANGE_LN};
use crate::config::EffectMode;
use crate::curve::ward97::Ward97Mode;
use crate::effects::scotopic::PHOTOPIC_MIN_CD_M2;
use serde::{Deserialize, Serialize};
use std::fmt;

/// Why an effect ran or not on a frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(into = "DecisionRecord", try_from = "DecisionRecord")]
pub struct EffectDecision {
    /// Strength applied, 0 (skipped) … 1.
    pub strength: f64,
    /// Whether the stage runs on this frame.
    pub ran: bool,
    /// What decided it.
    pub why: Why,
    /// Where the strength is between off and on.
    pub fade: Fade,
}

/// What decided an effect on or off.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Why {
    /// The option is `off`.
    OffByOption,
    /// The option is `on`.
    OnByOption,
    /// The option is `on`, but the effect was not prepared for the run (glare
    /// without its weights).
    NotAnalysed,
    /// The option is `auto` and the rule wants the effect.
    Needed(Rule),
    /// The option is `auto` and the rule does not.
    NotNeeded(Rule),
}

/// The measure an `auto` rule decided on (docs/science.md §4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Rule {
    /// Glare: the world's dynamic range, ln units (pcond: the veil needs ≥ 4.5).
    WorldRange {
        /// ln of the histogram's range.
        range_ln: f64,
    },
    /// Colour loss: the 5th-percentile luminance as the cones see it
    /// (colour fades below 5.62 cd/m²).
    ConeLuminance {
        /// cd/m².
        l5_cd_m2: f64,
    },
    /// Acuity: what the eye resolves against what the display shows.
    Resolution {
        /// The eye's resolvable frequency, cycles per degree.
        eye_cpd: f64,
        /// The display's, cycles per degree.
        display_cpd: f64,
    },
}

/// An effect's strength between its states.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Fade {
    /// At 0 or 1, where the decision wants it.
    #[default]
    Settled,
    /// Rising toward 1.
    In,
    /// Falling toward 0 (the rule no longer wants it).
    Out,
}

impl fmt::Display for Rule {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Rule::WorldRange { range_ln } => {
                write!(f, "world range {range_ln:.2} ln units (veil needs ≥ {GLARE_MIN_RANGE_LN})")
            }
            Rule::ConeLuminance { l5_cd_m2 } => write!(
                f,
                "5th-percentile luminance {l5_cd_m2:.3e} cd/m² as the cones see it (colour loss below {PHOTOPIC_MIN_CD_M2})"
            ),
            Rule::Resolution { eye_cpd, display_cpd } => {
                write!(f, "eye resolves {eye_cpd:.1} cycles/degree, display shows {display_cpd:.1}")
            }
        }
    }
}

impl fmt::Display for Why {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Why::OffByOption => f.write_str("off by option"),
            Why::OnByOption => f.write_str("on by option"),
            Why::NotAnalysed => f.write_str("not analysed"),
            Why::Needed(r) => write!(f, "needed: {r}"),
            Why::NotNeeded(r) => write!(f, "not needed: {r}"),
        }
    }
}

impl fmt::Display for EffectDecision {
    /// The decision in words: `fading in; needed: world range …`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.fade {
            Fade::Settled => write!(f, "{}", self.why),
            Fade::In => write!(f, "fading in; {}", self.why),
            Fade::Out => write!(f, "fading out; {}", self.why),
        }
    }
}

/// How an effect decision is written: its values and, for people and for
/// scripts written against earlier reports, `reason` in words. A report of
/// an eyetone from before `why` and `fade` has only the words, which are
/// read back ([`parse_reason`]).
#[derive(Serialize, Deserialize)]
struct DecisionRecord {
    strength: f64,
    ran: bool,
    reason: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    why: Option<Why>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    fade: Option<Fade>,
}

/// The fade and the decision of `reason` as [`EffectDecision`]'s
/// `Display` writes it (numbers at the precision written).
fn parse_reason(reason: &str) -> Option<(Fade, Why)> {
    let (fade, rest) = if let Some(r) = reason.strip_prefix("fading in; ") {
        (Fade::In, r)
    } else if let Some(r) = reason.strip_prefix("fading out; ") {
        (Fade::Out, r)
    } else {
        (Fade::Settled, reason)
    };
    let num = |text: &str, after: &str, until: &str| -> Option<f64> {
        let from = text.find(after)? + after.len();
        let to = from + text[from..].find(until)?;
        text[from..to].trim().parse().ok()
    };
    let rule = |text: &str| -> Option<Rule> {
        if text.starts_with("world range") {
            Some(Rule::WorldRange { range_ln: num(text, "world range", "ln units")? })
        } else if text.starts_with("5th-percentile") {
            Some(Rule::ConeLuminance { l5_cd_m2: num(text, "luminance", "cd/m²")? })
        } else if text.starts_with("eye resolves") {
            let eye_cpd = num(text, "eye resolves", "cycles/degree")?;
            let display_cpd = text.rsplit("display shows").next()?.trim().parse().ok()?;
            Some(Rule::Resolution { eye_cpd, display_cpd })
        } else {
            None
        }
    };
    let why = match rest {
        "off by option" => Why::OffByOption,
        "on by option" => Why::OnByOption,
        "not analysed" => Why::NotAnalysed,
        _ => match rest.strip_prefix("not needed: ") {
            Some(r) => Why::NotNeeded(rule(r)?),
            None => Why::Needed(rule(rest.strip_prefix("needed: ")?)?),
        },
    };
    Some((fade, why))
}

impl From<EffectDecision> for DecisionRecord {
    fn from(d: EffectDecision) -> DecisionRecord {
        DecisionRecord {
            reason: d.to_string(),
            strength: d.strength,
            ran: d.ran,
            why: Some(d.why),
            fade: Some(d.fade),
        }
    }
}

impl TryFrom<DecisionRecord> for EffectDecision {
    type Error = String;
    fn try_from(r: DecisionRecord) -> Result<EffectDecision, String> {
        let (fade, why) = match (r.fade, r.why) {
            (Some(fade), Some(why)) => (fade, why),
            _ => {
                parse_reason(&r.reason).ok_or_else(|| format!("unrecognised effect reason {:?}", r.reason))?
            }
        };
        Ok(EffectDecision { strength: r.strength, ran: r.ran, why, fade })
    }
}

/// How a frame's tone curve came about.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CurveMode {
    /// Ward 97, by the path its builder took.
    Ward97(Ward97Mode),
    /// Ward 97 in a sequence: the linear fallback blended with the last
    /// histogram curve, while the ceilings leave little of the histogram.
    Ward97Blend {
        /// The path of this frame's own Ward 97 build.
        mode: Ward97Mode,
        /// The histogram curve's weight, 0 … 1.
        histogram_weight: f64,
    },
    /// Ward 1994's contrast-based scale factor.
    Ward94,
    /// Tumblin–Rushmeier 1999.
    Tumblin99,
    /// A linear scale of the log-mean.
    Linear,
}

impl CurveMode {
    /// Whether the curve is the histogram curve alone.
    pub fn is_histogram(&self) -> bool {
        matches!(self, CurveMode::Ward97(Ward97Mode::Histogram))
    }
}

impl fmt::Display for CurveMode {
    /// `histogram`, `linear_fits`, …, `linear_gave_up (blend, histogram
    /// weight 0.53)`, or the operator's name: the report's `mode`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CurveMode::Ward97(m) => f.write_str(m.name()),
            CurveMode::Ward97Blend { mode, histogram_weight } => {
                write!(f, "{} (blend, histogram weight {histogram_weight:.2})", mode.name())
            }
            CurveMode::Ward94 => f.write_str("ward94"),
            CurveMode::Tumblin99 => f.write_str("tumblin99"),
            CurveMode::Linear => f.write_str("linear"),
        }
    }
}

/// One effect's on/off state and strength, carried from frame to frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub(super) struct Track {
    on: bool,
    strength: f64,
}

/// The three effects' tracks.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(from = "[Track; 3]", into = "[Track; 3]")]
pub(super) struct Tracks {
    pub(super) glare: Track,
    pub(super) scotopic: Track,
    pub(super) acuity: Track,
}

impl From<[Track; 3]> for Tracks {
    fn from([glare, scotopic, acuity]: [Track; 3]) -> Tracks {
        Tracks { glare, scotopic, acuity }
    }
}

impl From<Tracks> for [Track; 3] {
    fn from(t: Tracks) -> [Track; 3] {
        [t.glare, t.scotopic, t.acuity]
    }
}

/// Moves `value` linearly toward `target`, covering 0 → 1 in [`EFFECT_FADE_S`].
pub(super) fn fade(value: f64, target: f64, dt_s: f64) -> f64 {
    let step = dt_s.max(0.0) / EFFECT_FADE_S;
    if value < target {
        (value + step).min(target)
    } else {
        (value - step).max(target)
    }
}

/// One effect's decision with hysteresis and a linear fade of its strength.
/// `wants(was_on)` is the `auto` rule, measured as `rule`.
pub(super) fn decide(
    track: &mut Track,
    mode: EffectMode,
    available: bool,
    wants: impl Fn(bool) -> bool,
    reset: bool,
    dt_s: f64,
    rule: Rule,
) -> EffectDecision {
    let (target_on, why) = match mode {
        EffectMode::Off => (false, Why::OffByOption),
        EffectMode::On if available => (true, Why::OnByOption),
        EffectMode::On => (false, Why::NotAnalysed),
        EffectMode::Auto => {
            let on = available && wants(track.on && !reset);
            (on, if on { Why::Needed(rule) } else { Why::NotNeeded(rule) })
        }
    };
    track.on = target_on;
    let target = if target_on { 1.0 } else { 0.0 };
    track.strength =
        if reset || mode != EffectMode::Auto { target } else { fade(track.strength, target, dt_s) };
    let ran = track.strength > 0.0;
    let fade = if ran && !target_on {
        Fade::Out
    } else if ran && track.strength < 1.0 {
        Fade::In
    } else {
        Fade::Settled
    };
    EffectDecision { strength: track.strength, ran, why, fade }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decisions_read_as_before_and_round_trip() {
        let mut t = Track::default();
        let rule = Rule::WorldRange { range_ln: 6.0 };
        let d = decide(&mut t, EffectMode::Auto, true, |_| true, false, 0.25, rule);
        assert_eq!((d.fade, d.strength), (Fade::In, 0.5));
        assert_eq!(d.to_string(), "fading in; needed: world range 6.00 ln units (veil needs ≥ 4.5)");
        let json = serde_json::to_value(&d).unwrap();
        assert_eq!(json["reason"], d.to_string());
        assert_eq!(json["why"]["needed"]["world_range"]["range_ln"], 6.0);
        assert_eq!(serde_json::from_value::<EffectDecision>(json).unwrap(), d);
        let d = decide(&mut t, EffectMode::Auto, true, |_| false, false, 0.1, rule);
        assert_eq!(d.to_string(), "fading out; not needed: world range 6.00 ln units (veil needs ≥ 4.5)");
        let d = decide(&mut t, EffectMode::Off, true, |_| true, false, 0.25, rule);
        assert_eq!((d.ran, d.to_string()), (false, "off by option".into()));
        let d = decide(&mut t, EffectMode::On, false, |_| true, false, 0.25, rule);
        assert_eq!((d.ran, d.why), (false, Why::NotAnalysed));
        let c = Rule::ConeLuminance { l5_cd_m2: 0.5 };
        assert_eq!(
            c.to_string(),
            "5th-percentile luminance 5.000e-1 cd/m² as the cones see it (colour loss below 5.62)"
        );
    }

    #[test]
    fn reasons_of_earlier_reports_are_read_back() {
        for (text, fade, why) in [
            ("off by option", Fade::Settled, Why::OffByOption),
            ("fading in; on by option", Fade::In, Why::OnByOption),
            (
                "fading out; not needed: world range 4.10 ln units (veil needs ≥ 4.5)",
                Fade::Out,
                Why::NotNeeded(Rule::WorldRange { range_ln: 4.1 }),
            ),
            (
                "needed: 5th-percentile luminance 1.234e-1 cd/m² as the cones see it (colour loss below 5.62)",
                Fade::Settled,
                Why::Needed(Rule::ConeLuminance { l5_cd_m2: 0.1234 }),
            ),
            (
                "needed: eye resolves 12.5 cycles/degree, display shows 24.0",
                Fade::Settled,
                Why::Needed(Rule::Resolution { eye_cpd: 12.5, display_cpd: 24.0 }),
            ),
        ] {
            let old = serde_json::json!({ "strength": 1.0, "ran": true, "reason": text });
            let d: EffectDecision = serde_json::from_value(old).unwrap();
            assert_eq!((d.fade, d.why), (fade, why), "{text}");
            assert_eq!(d.to_string(), text);
        }
        let bad = serde_json::json!({ "strength": 1.0, "ran": true, "reason": "because" });
        assert!(serde_json::from_value::<EffectDecision>(bad).is_err());
    }

    #[test]
    fn curve_modes_read_as_the_report_names_them() {
        let b = CurveMode::Ward97Blend { mode: Ward97Mode::LinearGaveUp, histogram_weight: 0.534 };
        assert_eq!(b.to_string(), "linear_gave_up (blend, histogram weight 0.53)");
        assert_eq!(CurveMode::Ward97(Ward97Mode::LinearFits).to_string(), "linear_fits");
        assert!(CurveMode::Ward97(Ward97Mode::Histogram).is_histogram() && !b.is_histogram());
        let tracks: Tracks = serde_json::from_str(
            r#"[{"on":true,"strength":1.0},{"on":false,"strength":0.0},{"on":false,"strength":0.5}]"#,
        )
        .unwrap();
        assert_eq!(tracks.acuity.strength, 0.5);
        assert!(tracks.glare.on);
    }
}
