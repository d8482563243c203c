//! What the metrics give: per frame, per shot and for a whole sequence.

use super::*;

/// Per-frame measurements.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameMeasure {
    /// Frame number.
    pub frame: Option<i64>,
    /// Mean L* of the output (display luminance relative to white).
    pub mean_lstar: f64,
    /// log2 of the output's geometric-mean display luminance.
    pub output_key_ev: f64,
    /// log2 of the input's geometric-mean luminance (cd/m²), if known.
    pub input_key_ev: Option<f64>,
    /// Mean of the pixels' L* that the run's tone curve explains: each
    /// pixel's input through this frame's reported curve (with the run's
    /// report and its input only; docs/science.md §6).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub explained_lstar: Option<f64>,
    /// log2 of the input's robust level (cd/m²: the 5 %-trimmed geometric
    /// mean, or the report's adaptation target), which decides whether
    /// the input is static.
    #[serde(default)]
    pub input_level_ev: Option<f64>,
    /// log2 of the eye's adaptation luminance from the report, if known.
    pub adaptation_ev: Option<f64>,
    /// log2 of the cones' adaptation (cd/m²) from the report, if known.
    #[serde(default)]
    pub cone_ev: Option<f64>,
    /// log2 of the rods' adaptation (scotopic cd/m²) from the report, if known.
    #[serde(default)]
    pub rod_ev: Option<f64>,
    /// This frame starts a shot.
    pub cut: bool,
}

/// The metrics of one shot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShotMetrics {
    /// First frame number.
    pub first: Option<i64>,
    /// Last frame number.
    pub last: Option<i64>,
    /// M1: RMS of mean L* around its local quadratic trend over ±0.25 s,
    /// on static input, L*.
    pub gbf_hf: f64,
    /// Frame furthest from the local trend (the largest residual in GBF_hf).
    #[serde(default)]
    pub gbf_hf_frame: Option<i64>,
    /// M1: largest second difference of mean L* on static input, L*.
    pub gbf_jump: f64,
    /// Frame of the largest step.
    pub gbf_jump_frame: Option<i64>,
    /// M2: 95th percentile of the per-pixel RMS non-smooth ΔL*.
    pub m2: Option<f64>,
    /// Number of pixels M2 was computed over.
    pub m2_pixels: usize,
    /// Which pixels M2 covers: the static ones (with `--input`) or all.
    #[serde(default)]
    pub m2_scope: M2Scope,
    /// The first and last frame of the shot M2 is from (in a whole run's
    /// worst, the worst shot's), where it has frame numbers.
    #[serde(default)]
    pub m2_frames: Option<(i64, i64)>,
    /// The frame whose step in contributes most to M2 (over the pixels
    /// whose input has not moved so far).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub m2_frame: Option<i64>,
    /// M3: fraction of frames with a brightness reversal.
    pub m3: f64,
    /// Frames with a reversal.
    pub m3_frames: Vec<i64>,
    /// M4: largest back-and-forth step of the tone curve on static input,
    /// in display JNDs (with a report).
    pub m4: Option<f64>,
    /// Frame of the largest curve step.
    pub m4_frame: Option<i64>,
}

/// Which pixels M2 was computed over.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum M2Scope {
    /// Pixels whose input is static (the input was given).
    #[default]
    StaticPixels,
    /// Every pixel: without the input, static pixels cannot be told.
    AllPixels,
}

/// The metrics of a whole sequence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlickerReport {
    /// Frames per second used for the local fits.
    pub fps: f64,
    /// Whether every frame's input key was known (from `--input` or the
    /// report), so the metrics could be limited to static input. When
    /// false they count light changes as flicker.
    #[serde(default)]
    pub gated: bool,
    /// Per shot.
    pub shots: Vec<ShotMetrics>,
    /// Per frame.
    pub frames: Vec<FrameMeasure>,
}

impl FlickerReport {
    /// The worst value of each metric over the shots.
    pub fn worst(&self) -> ShotMetrics {
        let mut w = ShotMetrics {
            first: self.frames.first().and_then(|f| f.frame),
            last: self.frames.last().and_then(|f| f.frame),
            gbf_hf: 0.0,
            gbf_hf_frame: None,
            gbf_jump: 0.0,
            gbf_jump_frame: None,
            m2: None,
            m2_pixels: 0,
            m2_scope: M2Scope::StaticPixels,
            m2_frames: None,
            m2_frame: None,
            m3: 0.0,
            m3_frames: vec![],
            m4: None,
            m4_frame: None,
        };
        for s in &self.shots {
            if s.gbf_hf >= w.gbf_hf {
                w.gbf_hf = s.gbf_hf;
                w.gbf_hf_frame = s.gbf_hf_frame;
            }
            if s.gbf_jump >= w.gbf_jump {
                w.gbf_jump = s.gbf_jump;
                w.gbf_jump_frame = s.gbf_jump_frame;
            }
            if let Some(m) = s.m2 {
                if w.m2.is_none_or(|x| m > x) {
                    w.m2 = Some(m);
                    w.m2_frames = s.m2_frames;
                    w.m2_frame = s.m2_frame;
                }
                w.m2_pixels += s.m2_pixels;
                w.m2_scope = s.m2_scope;
            }
            w.m3 = w.m3.max(s.m3);
            w.m3_frames.extend(&s.m3_frames);
            if let Some(m) = s.m4 {
                if w.m4.is_none_or(|x| m > x) {
                    w.m4 = Some(m);
                    w.m4_frame = s.m4_frame;
                }
            }
        }
        w
    }
}
