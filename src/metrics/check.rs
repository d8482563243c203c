//! What `flicker` prints and what `check` decides: the per-shot table, the
//! notes on what could not be measured, and the thresholds (with their
//! defaults, which the README documents).

use super::{FlickerReport, M2Scope, ShotMetrics};
use serde::{Deserialize, Serialize};

/// `check`'s limits. The defaults pass eyetone's own output for every light
/// transition under every temporal model and fail injected flicker
/// (tests/check.rs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Thresholds {
    /// Largest GBF_hf, L*.
    pub max_gbf_hf: f64,
    /// Largest GBF_jump, L*.
    pub max_gbf_jump: f64,
    /// Largest fraction of frames with a brightness reversal (M3).
    pub max_reversals: f64,
    /// Largest M4, display JNDs.
    pub max_m4: f64,
    /// Largest M2, L*.
    pub max_m2: f64,
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds { max_gbf_hf: 0.5, max_gbf_jump: 1.0, max_reversals: 0.0, max_m4: 1.0, max_m2: 0.5 }
    }
}

/// A limit that a shot exceeded.
#[derive(Debug, Clone, PartialEq)]
pub struct Exceeded {
    /// What was exceeded, in words naming the worst frame where there is one.
    pub text: String,
    /// The metric's worst frame, where the metric has one (all but M2, a
    /// per-pixel measure over a shot, whose text names the shot's frames).
    pub frame: Option<i64>,
}

impl Thresholds {
    /// Each limit that `s` exceeds, in table order.
    pub fn failures(&self, s: &ShotMetrics) -> Vec<Exceeded> {
        let at = |f: Option<i64>| f.map_or(String::new(), |f| format!(" (worst at frame {f})"));
        let mut failed = Vec::new();
        let mut fail = |text: String, frame: Option<i64>| failed.push(Exceeded { text, frame });
        if s.gbf_hf > self.max_gbf_hf {
            let text = format!("GBF_hf {:.3} L* > {}{}", s.gbf_hf, self.max_gbf_hf, at(s.gbf_hf_frame));
            fail(text, s.gbf_hf_frame);
        }
        if s.gbf_jump > self.max_gbf_jump {
            let text =
                format!("GBF_jump {:.3} L* > {}{}", s.gbf_jump, self.max_gbf_jump, at(s.gbf_jump_frame));
            fail(text, s.gbf_jump_frame);
        }
        if s.m3 > self.max_reversals {
            let text = format!("reversals {:.3} > {} (frames {:?})", s.m3, self.max_reversals, s.m3_frames);
            fail(text, s.m3_frames.first().copied());
        }
        if let Some(m4) = s.m4.filter(|m| *m > self.max_m4) {
            fail(format!("M4 {m4:.3} JND > {}{}", self.max_m4, at(s.m4_frame)), s.m4_frame);
        }
        if let Some(m2) = s.m2.filter(|m| *m > self.max_m2) {
            let shot = s.m2_frames.map_or(String::new(), |(a, b)| format!(" (the shot of frames {a}-{b}"));
            let worst = match (s.m2_frame, shot.is_empty()) {
                (Some(f), true) => format!(" (worst at frame {f})"),
                (Some(f), false) => format!("{shot}, worst at frame {f})"),
                (None, false) => format!("{shot})"),
                (None, true) => String::new(),
            };
            fail(format!("M2 {m2:.3} L* > {}{worst}", self.max_m2), s.m2_frame);
        }
        failed
    }
}

/// The per-shot metrics as a markdown table (what `flicker` prints).
pub fn markdown_table(r: &FlickerReport) -> String {
    let fmt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.3}"));
    let mut out = String::from(
        "| shot | frames | GBF_hf (L*) | GBF_jump (L*) | M2 p95 (L*) | M3 reversals | M4 (JND) |\n|---|---|---|---|---|---|---|\n",
    );
    for (i, s) in r.shots.iter().enumerate() {
        out += &format!(
            "| {} | {}-{} | {:.3} | {:.3}{} | {} | {:.3} | {}{} |\n",
            i + 1,
            s.first.unwrap_or(0),
            s.last.unwrap_or(0),
            s.gbf_hf,
            s.gbf_jump,
            s.gbf_jump_frame.map_or(String::new(), |f| format!(" @{f}")),
            fmt(s.m2),
            s.m3,
            fmt(s.m4),
            s.m4_frame.filter(|_| s.m4.is_some_and(|m| m > 0.0)).map_or(String::new(), |f| format!(" @{f}")),
        );
    }
    out
}

/// What the metrics could not do on a run, for the user to read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Note {
    /// The input's light level is unknown (no input sequence, no run
    /// report), so light changes count as flicker.
    LevelUnknown,
    /// M2 is over every pixel: without the input sequence, the pixels
    /// that hold still in it cannot be told.
    M2OverAllPixels,
    /// M2 could not be measured in some shot (its `m2` is none, shown as
    /// `-`): no pixel's input, nor any within its reach, held still through
    /// a static stretch.
    M2Unmeasured,
}

impl std::fmt::Display for Note {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Note::LevelUnknown => {
                "the input's light level is unknown (no input sequence or run report), so light changes count as flicker"
            }
            Note::M2OverAllPixels => "M2 is over all pixels: without the input sequence, static pixels cannot be told",
            Note::M2Unmeasured => {
                "M2 is not measured where it reads -: no pixel's input held still there (render noise, a moving camera, or light changing throughout); GBF and M4 still are"
            }
        })
    }
}

/// What the metrics could not do on the run `r` measured.
pub fn notes(r: &FlickerReport) -> Vec<Note> {
    let mut notes = Vec::new();
    if !r.gated {
        notes.push(Note::LevelUnknown);
    }
    if r.shots.iter().any(|s| s.m2.is_some() && s.m2_scope == M2Scope::AllPixels) {
        notes.push(Note::M2OverAllPixels);
    }
    // A shot of three frames or more has the steps M2 needs.
    let long = |s: &ShotMetrics| s.first.zip(s.last).is_none_or(|(a, b)| b - a >= 2);
    if r.shots.iter().any(|s| s.m2.is_none() && s.m2_scope == M2Scope::StaticPixels && long(s)) {
        notes.push(Note::M2Unmeasured);
    }
    notes
}

impl FlickerReport {
    /// The metrics as a Markdown table, one row per shot and a worst row.
    pub fn markdown_table(&self) -> String {
        markdown_table(self)
    }

    /// What could not be measured, and why.
    pub fn notes(&self) -> Vec<Note> {
        notes(self)
    }

    /// The metrics through time as an SVG plot.
    pub fn svg_plot(&self, title: &str) -> String {
        super::svg::flicker_plot(self, title)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shot() -> ShotMetrics {
        ShotMetrics {
            first: Some(1),
            last: Some(10),
            gbf_hf: 0.0,
            gbf_hf_frame: None,
            gbf_jump: 0.0,
            gbf_jump_frame: None,
            m2: Some(0.1),
            m2_pixels: 10,
            m2_scope: M2Scope::StaticPixels,
            m2_frames: Some((1, 10)),
            m2_frame: None,
            m3: 0.0,
            m3_frames: vec![],
            m4: Some(0.2),
            m4_frame: Some(3),
        }
    }

    #[test]
    fn a_shot_without_static_pixels_gets_a_note_that_m2_is_unmeasured() {
        let report =
            |shots: Vec<ShotMetrics>| FlickerReport { fps: 24.0, gated: true, shots, frames: vec![] };
        assert!(notes(&report(vec![shot()])).is_empty());
        let none = ShotMetrics { m2: None, m2_pixels: 0, ..shot() };
        assert_eq!(notes(&report(vec![shot(), none.clone()])), vec![Note::M2Unmeasured]);
        // A shot of two frames has no step to measure: nothing to say.
        let short = ShotMetrics { first: Some(4), last: Some(5), ..none };
        assert!(notes(&report(vec![short])).is_empty());
    }

    #[test]
    fn each_limit_fails_on_its_own_metric_naming_the_frame() {
        let t = Thresholds::default();
        assert!(t.failures(&shot()).is_empty());
        type Case = (fn(&mut ShotMetrics), &'static str);
        let cases: [Case; 6] = [
            (|s| s.gbf_hf = 0.6, "GBF_hf 0.600 L* > 0.5"),
            (|s| (s.gbf_jump, s.gbf_jump_frame) = (2.0, Some(7)), "GBF_jump 2.000 L* > 1 (worst at frame 7)"),
            (|s| (s.m3, s.m3_frames) = (0.1, vec![4]), "reversals 0.100 > 0 (frames [4])"),
            (|s| s.m4 = Some(1.5), "M4 1.500 JND > 1 (worst at frame 3)"),
            (|s| s.m2 = Some(0.7), "M2 0.700 L* > 0.5 (the shot of frames 1-10)"),
            (
                |s| (s.m2, s.m2_frame) = (Some(0.7), Some(6)),
                "M2 0.700 L* > 0.5 (the shot of frames 1-10, worst at frame 6)",
            ),
        ];
        for (set, want) in cases {
            let mut s = shot();
            set(&mut s);
            let texts: Vec<String> = t.failures(&s).into_iter().map(|e| e.text).collect();
            assert_eq!(texts, vec![want.to_string()]);
        }
    }
}
