//! The `--report` file: what ran, per frame — statistics, the eye's state,
//! the tone curve sampled on the global grid, which effects ran and why,
//! and the time each stage took.

use crate::colour::{Chromaticities, InputColour, SpaceSource, WhiteBalance};
use crate::config::Config;
use crate::grid::{grid_ln_max, grid_ln_min};
use crate::input::BadPixels;
use crate::plan::{CurveMode, EffectDecision, FramePlan};
use crate::stats::FrameStats;
use serde::{Deserialize, Serialize};

/// Report format version.
pub const REPORT_VERSION: u32 = 1;
/// The tone curve is sampled every this many ln units on the global grid.
pub const CURVE_STEP_LN: f64 = 0.25;

/// Milliseconds spent per stage on one frame.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct StageTimes {
    /// Decoding the input file, with the per-row statistics that `map`
    /// takes while the rows are in cache (the luminance sums and samples).
    pub decode_ms: f64,
    /// Statistics: what is left once every row is in (the foveal image's
    /// histograms, the veil).
    pub analyse_ms: f64,
    /// The plan step.
    pub plan_ms: f64,
    /// Effects and tone mapping.
    pub render_ms: f64,
    /// PNG encoding.
    pub encode_ms: f64,
    /// Writing the file (by a worker, beside its place) and renaming it
    /// into place (by the writer, in order).
    pub write_ms: f64,
    /// The writer's own time on the frame, in order: the rename, the
    /// resume journal and checkpoint. The run's serial part.
    #[serde(default)]
    pub commit_ms: f64,
    /// The input file was byte-identical to the frame before's: decoding and
    /// statistics were skipped and the frame before's were used.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub repeat: bool,
}

/// One frame of the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameReport {
    /// Frame number.
    pub frame: Option<i64>,
    /// Input file.
    pub input: String,
    /// Output file.
    pub output: String,
    /// Geometric mean of the foveal image, cd/m².
    pub log_mean_cd_m2: f64,
    /// The adaptation target `G`, cd/m²: the trimmed histogram log-mean the
    /// eye steps toward (the untrimmed one for `--adaptation none` and `shot`).
    pub target_cd_m2: f64,
    /// Smallest pixel luminance, cd/m².
    pub lum_min_cd_m2: f32,
    /// Largest pixel luminance, cd/m².
    pub lum_max_cd_m2: f32,
    /// Pixels sanitised on input.
    pub bad_pixels: BadPixels,
    /// Curve mode in words (`histogram`, `linear_fits`, `linear_gave_up`, …).
    pub mode: String,
    /// The same as a value ([`CurveMode`]); absent in reports of eyetone 0.x
    /// before the field.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub curve_mode: Option<CurveMode>,
    /// Whether a linear fallback was used.
    pub fallback: bool,
    /// Combined adaptation luminance of the model, cd/m².
    pub adaptation_cd_m2: f64,
    /// The adaptation level the frame was displayed for, cd/m²: the
    /// model's, unless `--max-speed` held it back.
    #[serde(default)]
    pub display_adaptation_cd_m2: f64,
    /// Cone adaptation, cd/m².
    pub cone_cd_m2: f64,
    /// Rod adaptation, cd/m².
    pub rod_cd_m2: f64,
    /// Unbleached cone fraction.
    pub cone_bleach: f64,
    /// Unbleached rod fraction.
    pub rod_bleach: f64,
    /// The adaptation model's state after this frame (receptor levels and
    /// bleaching), from which the next frame is planned.
    #[serde(default)]
    pub eye_state: Option<crate::adapt::State>,
    /// A cut starts here.
    pub cut: bool,
    /// Structural change score used by cut detection.
    pub cut_score: f64,
    /// Veiling glare decision.
    pub glare: EffectDecision,
    /// Colour-loss decision.
    pub scotopic: EffectDecision,
    /// Acuity decision.
    pub acuity: EffectDecision,
    /// Display value (1 = Ldmax) at `ln L = curve_ln_start + k · CURVE_STEP_LN`.
    pub curve: Vec<f32>,
    /// Stage times.
    pub times: StageTimes,
    /// The input file's own calibration (cd/m² per unit: an EXR's
    /// `whiteLuminance`, Radiance's 179), if it has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file_nits_per_unit: Option<f64>,
    /// The input's alpha was all zero over a frame with light in it, and was
    /// left out: the frame was written opaque.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub alpha_ignored: bool,
    /// The frame had no valid sample (NaN, infinite or negative where it was
    /// not black): shown black, and the eye held its state through it.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub eye_held: bool,
    /// How the frame's colour was read and brought to the display (`None`
    /// for a frame replayed from a checkpoint).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub colour: Option<FrameColour>,
}

/// A frame's colour pipeline: the input space and where it came from, the
/// adaptation of its white, and how much of it the gamut mapping moved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameColour {
    /// The input space's name (`rec709`, `aces2065-1`, …, `radiance`, or `custom`).
    pub input_space: String,
    /// Where the space came from: `file`, `option`, `assumed` (the format's
    /// standard), or `unusable` (the file's could not be used: the standard).
    pub input_source: SpaceSource,
    /// The input's primaries and white, CIE xy.
    pub chromaticities: Chromaticities,
    /// The adaptation of the input's white to the display's D65.
    pub white_balance: WhiteBalance,
    /// Fraction of the frame's pixels the gamut mapping moved (0 … 1).
    pub gamut_mapped_fraction: f64,
}

impl FrameColour {
    /// The colour of a frame read as `colour`, of `pixels` pixels of which
    /// gamut mapping moved `moved`.
    pub fn new(colour: &InputColour, moved: u64, pixels: usize) -> FrameColour {
        FrameColour {
            input_space: colour.space_name().into(),
            input_source: colour.source,
            chromaticities: colour.primaries,
            white_balance: colour.white_balance,
            gamut_mapped_fraction: moved as f64 / pixels.max(1) as f64,
        }
    }
}

impl FrameReport {
    /// Builds the report entry of a frame.
    pub fn new(
        stats: &FrameStats,
        plan: &FramePlan,
        input: &str,
        output: &str,
        times: StageTimes,
    ) -> FrameReport {
        let n = ((grid_ln_max() - grid_ln_min()) / CURVE_STEP_LN).floor() as usize + 1;
        let curve = (0..n)
            .map(|k| plan.curve.display_value((grid_ln_min() + k as f64 * CURVE_STEP_LN).exp()) as f32)
            .collect();
        FrameReport {
            frame: stats.number,
            input: input.into(),
            output: output.into(),
            log_mean_cd_m2: stats.fovea_log_mean_cd_m2,
            target_cd_m2: plan.target_cd_m2,
            lum_min_cd_m2: stats.lum_min_cd_m2,
            lum_max_cd_m2: stats.lum_max_cd_m2,
            bad_pixels: stats.bad,
            fallback: !plan.curve.is_histogram(),
            mode: plan.mode.to_string(),
            curve_mode: Some(plan.mode),
            adaptation_cd_m2: plan.eye.adaptation_cd_m2,
            display_adaptation_cd_m2: plan.display_adaptation_cd_m2,
            cone_cd_m2: plan.eye.cone_cd_m2,
            rod_cd_m2: plan.eye.rod_cd_m2,
            cone_bleach: plan.eye.cone_bleach,
            rod_bleach: plan.eye.rod_bleach,
            eye_state: plan.eye_state.clone(),
            cut: plan.cut,
            cut_score: plan.cut_score,
            glare: plan.glare.clone(),
            scotopic: plan.scotopic.clone(),
            acuity: plan.acuity.clone(),
            curve,
            times,
            file_nits_per_unit: None,
            alpha_ignored: false,
            eye_held: plan.eye_held,
            colour: None,
        }
    }
}

/// The calibration a run was read with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunCalibration {
    /// cd/m² per unit of input.
    pub nits_per_unit: f64,
    /// Where it came from: `option`, `file` or `assumed`.
    pub source: crate::input::CalibrationSource,
    /// The frame that decided it (the first).
    pub first_frame: String,
    /// Frames whose own calibration differs from the first's (read with the
    /// first's all the same).
    pub disagreeing_frames: Vec<i64>,
}

/// What `--resume` found and did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Resumed {
    /// Frames whose PNG was on disk, not rendered again.
    pub on_disk: usize,
    /// Of those, frames the checkpoint covered (neither decoded nor planned).
    pub from_checkpoint: usize,
    /// Frames on disk past the checkpoint: decoded and planned, not rendered.
    pub reanalysed: usize,
    /// Frames decoded and rendered in this run.
    pub rendered: usize,
}

/// The whole report. Its paths (`input`, `output`, and each frame's) are
/// absolute, so that `eyetone report` finds the files from any folder; a
/// report from before that is read relative to the current folder, then to
/// the report's own.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// Format version.
    pub version: u32,
    /// eyetone's version.
    pub eyetone: String,
    /// The run's input pattern, folder or file (absent in reports from
    /// before the field).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub input: String,
    /// The run's output pattern, in the `####` form, or its one file.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub output: String,
    /// The calibration the input was read with.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<RunCalibration>,
    /// The configuration that ran.
    pub config: Config,
    /// The field of view used and where it came from (absent in reports
    /// from before the field).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub view: Option<crate::config::RunView>,
    /// What `--resume` did (absent without it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resumed: Option<Resumed>,
    /// Frames per second used.
    pub fps: f64,
    /// `ln L` of the first curve sample.
    pub curve_ln_start: f64,
    /// ln units between curve samples.
    pub curve_ln_step: f64,
    /// Frame numbers where a shot starts.
    pub cuts: Vec<i64>,
    /// Per frame, in order.
    pub frames: Vec<FrameReport>,
}

impl Report {
    /// The report of a run from its frames' reports, in order.
    pub fn of_run(
        config: &Config,
        (input, output): (&str, &str),
        calibration: Option<RunCalibration>,
        fps: f64,
        resumed: Option<Resumed>,
        frames: Vec<FrameReport>,
    ) -> Report {
        Report {
            version: REPORT_VERSION,
            eyetone: env!("CARGO_PKG_VERSION").into(),
            input: input.into(),
            output: output.into(),
            calibration,
            config: config.clone(),
            view: None,
            resumed,
            fps,
            curve_ln_start: grid_ln_min(),
            curve_ln_step: CURVE_STEP_LN,
            cuts: frames.iter().filter(|r| r.cut).filter_map(|r| r.frame).collect(),
            frames,
        }
    }

    /// What the stderr says of the run's colour: the input space when it is
    /// not plain Rec.709, and why; a file's unusable chromaticities.
    fn colour_notes(&self) -> Vec<String> {
        let mut notes = Vec::new();
        let coloured: Vec<(&FrameReport, &FrameColour)> =
            self.frames.iter().filter_map(|f| f.colour.as_ref().map(|c| (f, c))).collect();
        let Some((_, first)) = coloured.first() else { return notes };
        let numbers = |keep: &dyn Fn(&FrameColour) -> bool| -> String {
            let n: Vec<i64> = coloured.iter().filter(|(_, c)| keep(c)).filter_map(|(f, _)| f.frame).collect();
            frames_text(&n)
        };
        let unusable = |c: &FrameColour| c.input_source == SpaceSource::Unusable;
        if coloured.iter().any(|(_, c)| unusable(c)) {
            notes.push(format!(
                "the file's chromaticities cannot be used (not finite, or a singular or ill-conditioned matrix; {}): \
                 read as {}, the format's standard; --input-space names the right one",
                numbers(&unusable),
                coloured.iter().find(|(_, c)| unusable(c)).map_or("rec709", |(_, c)| c.input_space.as_str())
            ));
        }
        let why = |c: &FrameColour| match c.input_source {
            SpaceSource::File => "the file's own",
            SpaceSource::Option => "--input-space",
            SpaceSource::Assumed => "the format's standard: the file names none",
            SpaceSource::Unusable => "the format's standard",
        };
        let plain = first.input_space == "rec709" && first.input_source != SpaceSource::Option;
        if !plain && !unusable(first) {
            let white = match first.white_balance {
                WhiteBalance::None => "its white kept as it is (--white-balance none)".to_string(),
                wb if (first.chromaticities.white[0] - Chromaticities::REC709.white[0]).abs() < 1e-4
                    && (first.chromaticities.white[1] - Chromaticities::REC709.white[1]).abs() < 1e-4 =>
                {
                    format!("white D65 already ({} adaptation a no-op)", wb.name())
                }
                wb => format!("its white adapted to the display's D65 by {}", wb.name()),
            };
            notes.push(format!("the frames are read in {} ({}), {white}", first.input_space, why(first)));
        }
        let moved = coloured.iter().map(|(_, c)| c.gamut_mapped_fraction).fold(0.0, f64::max);
        let gamut = self.config.display.gamut;
        if moved > 0.0 && gamut != crate::colour::GamutMapping::Clip {
            let share =
                if moved < 0.001 { "under 0.1".to_string() } else { format!("up to {:.1}", 100.0 * moved) };
            notes.push(format!(
                "gamut mapping ({}) moved {share} % of a frame's pixels, colours past the {} display's \
                 peak or gamut, keeping their hue (--gamut clip clips each channel instead)",
                gamut.name(),
                self.config.display.space
            ));
        }
        notes
    }

    /// Several reports of one shot (a farm's `render --report` chunks) as
    /// one, frames in order; refused when they are not of one shot.
    pub fn merged(mut parts: Vec<(String, Report)>) -> std::result::Result<Report, String> {
        parts.sort_by_key(|(_, r)| r.frames.first().and_then(|f| f.frame));
        let mut iter = parts.into_iter();
        let (first_name, mut all) = iter.next().ok_or("no reports")?;
        for (name, r) in iter {
            if r.config != all.config || r.output != all.output {
                return Err(format!(
                    "{name} is not of the run of {first_name}: its options or output differ"
                ));
            }
            let last = all.frames.last().and_then(|f| f.frame);
            if let Some(f) = r.frames.iter().find(|f| f.frame <= last) {
                return Err(format!(
                    "{name} holds frame {}, which an earlier report holds too",
                    frame_text(f.frame)
                ));
            }
            all.frames.extend(r.frames);
        }
        all.cuts = all.frames.iter().filter(|r| r.cut).filter_map(|r| r.frame).collect();
        Ok(all)
    }

    /// One line on what a `map` run did, for the terminal. A frame "held"
    /// is a byte-identical copy of the frame before: it was not decoded
    /// again. A "linear fallback" is a frame mapped by a linear scale, as
    /// its scene fits the display or the histogram method gave up.
    pub fn summary(&self, output: &str, secs: f64) -> String {
        let n = self.frames.len();
        let rendered = self.resumed.as_ref().map_or(n, |r| r.rendered);
        let count = |f: &dyn Fn(&FrameReport) -> bool| self.frames.iter().filter(|r| f(r)).count();
        let kept = match &self.resumed {
            Some(r) => format!(" ({} of the run's {n} were on disk already)", r.on_disk),
            None => String::new(),
        };
        let plural = |k: usize, one: &str, many: &str| format!("{k} {}", if k == 1 { one } else { many });
        format!(
            "wrote {rendered} frames to {output}{kept} in {secs:.2} s ({:.1} frames/s); {}, {}, {}; \
             glare ran on {}, colour loss on {}, acuity on {} frame(s)",
            rendered as f64 / secs.max(1e-9),
            plural(
                count(&|f| f.fallback),
                "frame mapped linearly (its scene fits the display, or the histogram gave up)",
                "frames mapped linearly (their scene fits the display, or the histogram gave up)"
            ),
            plural(self.cuts.len(), "cut", "cuts"),
            plural(
                count(&|f| f.times.repeat),
                "frame identical to the one before, not decoded again",
                "frames identical to the one before, not decoded again"
            ),
            count(&|f| f.glare.ran),
            count(&|f| f.scotopic.ran),
            count(&|f| f.acuity.ran),
        )
    }

    /// What the user should know about the input, beyond the summary:
    /// alpha channels ignored, frames with another calibration.
    pub fn notes(&self) -> Vec<String> {
        let mut notes = self.colour_notes();
        if self.frames.iter().any(|f| f.alpha_ignored) {
            let ignored: Vec<i64> =
                self.frames.iter().filter(|f| f.alpha_ignored).filter_map(|f| f.frame).collect();
            notes.push(format!(
                "the alpha channel is all zero over an image with light in it{}: written opaque",
                if ignored.is_empty() {
                    String::new()
                } else {
                    format!(" (frames {})", frame_list(&ignored))
                }
            ));
        }
        let held: Vec<i64> = self.frames.iter().filter(|f| f.eye_held).filter_map(|f| f.frame).collect();
        if self.frames.iter().any(|f| f.eye_held) {
            notes.push(format!(
                "{} frame(s) hold no valid pixel, only NaN, infinite or negative ones ({}): shown black, \
                 and the eye held its state through them, as a failed render is missing data, not darkness",
                self.frames.iter().filter(|f| f.eye_held).count(),
                if held.is_empty() { "a single file".into() } else { frame_list(&held) }
            ));
        }
        let damaged: Vec<&FrameReport> = self
            .frames
            .iter()
            .filter(|f| !f.eye_held && f.bad_pixels.nan + f.bad_pixels.inf + f.bad_pixels.negative > 0)
            .collect();
        if !damaged.is_empty() {
            let sum = |k: fn(&BadPixels) -> u64| damaged.iter().map(|f| k(&f.bad_pixels)).sum::<u64>();
            let numbers: Vec<i64> = damaged.iter().filter_map(|f| f.frame).collect();
            notes.push(format!(
                "{} frame(s) have bad pixels ({} NaN, {} infinite, {} negative in all; {}): read as 0",
                damaged.len(),
                sum(|b| b.nan),
                sum(|b| b.inf),
                sum(|b| b.negative),
                frames_text(&numbers)
            ));
        }
        if let Some(c) = self.calibration.as_ref().filter(|c| !c.disagreeing_frames.is_empty()) {
            notes.push(format!(
                "{} frame(s) carry another calibration than the first ({}): all were read at {} cd/m² per unit",
                c.disagreeing_frames.len(),
                frame_list(&c.disagreeing_frames),
                c.nits_per_unit
            ));
        }
        notes
    }
}

/// A frame number for messages; `-` for none.
fn frame_text(n: Option<i64>) -> String {
    n.map_or("-".into(), |n| n.to_string())
}

/// `path` as an absolute path (not resolving links; as given if it cannot be made so).
pub fn absolute(path: &std::path::Path) -> String {
    std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf()).to_string_lossy().into_owned()
}

/// `frames 1, 2, 3, 4, 5, … 40`, or `a single file` for frames without numbers.
fn frames_text(frames: &[i64]) -> String {
    if frames.is_empty() {
        "a single file".into()
    } else {
        format!("frames {}", frame_list(frames))
    }
}

/// `1, 2, 3, 4, 5, … 40` for a long list of frame numbers.
pub fn frame_list(frames: &[i64]) -> String {
    let shown: Vec<String> = frames.iter().take(5).map(|f| f.to_string()).collect();
    if frames.len() > 5 {
        format!("{}, … {}", shown.join(", "), frames[frames.len() - 1])
    } else {
        shown.join(", ")
    }
}
