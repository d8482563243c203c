//! Splitting a shot across processes or machines: `analyze` (per-frame
//! statistics of any frame range), `plan` (the sequential fold over all the
//! pieces, small and fast) and `render` (any chunk, independently). Because
//! the eye's state depends only on statistics (docs/architecture.md), the
//! three give the same bytes as one `map`.
//!
//! Both files are versioned JSON. A state file records what it was made from
//! (input, size, options), a content hash of every frame's file and a
//! fingerprint of its statistics, so `render` refuses a changed file, a
//! different input, size or option set.

use crate::config::{Config, EffectMode};
use crate::error::{Error, OptionError, Result, SequenceError};
use crate::input::sequence::OutputPattern;
use crate::input::{probe_frame, FrameRange, Sequence};
use crate::output::EncodeOptions;
use crate::pipeline::{analyse_frames, stream, Progress};
use crate::plan::{frame_time_s, Fold, FramePlan};
use crate::report::{absolute, Report, RunCalibration};
use crate::stats::{Analyser, FrameStats};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Version of the statistics file format: 2 added the cells' centroid
/// offsets ([`FrameStats::fovea_offsets`]) glare's veil is made from,
/// without which a plan would not give `map`'s bytes.
pub const STATS_VERSION: u32 = 2;
/// Version of the state file format.
pub const STATE_VERSION: u32 = 3;

/// What an `analyze` run measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StatsFile {
    /// Format version ([`STATS_VERSION`]).
    pub version: u32,
    /// eyetone's version.
    pub eyetone: String,
    /// The input as given.
    pub input: String,
    /// Frame width, pixels.
    pub width: usize,
    /// Frame height, pixels.
    pub height: usize,
    /// The first frame's `framesPerSecond` attribute.
    pub file_fps: Option<f64>,
    /// Options the statistics depend on (and the rest, for the record).
    pub config: Config,
    /// Per frame, in frame order.
    pub frames: Vec<FrameStats>,
}

/// What a plan was made from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MadeFrom {
    /// The input as given to `analyze`.
    pub input: String,
    /// Frame width, pixels.
    pub width: usize,
    /// Frame height, pixels.
    pub height: usize,
    /// Every option of the run.
    pub config: Config,
}

/// One frame of a state file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StateFrame {
    /// Everything rendering needs.
    pub plan: FramePlan,
    /// Foveal log-mean of the analysed frame, cd/m² (for the record, and
    /// for `render`'s reports).
    pub fingerprint_cd_m2: f64,
    /// Smallest and largest pixel luminance of the analysed frame, cd/m²
    /// (for `render`'s reports).
    #[serde(default)]
    pub lum_range_cd_m2: [f32; 2],
    /// XXH3-64 of the frame's file when it was analysed: `render` hashes the
    /// bytes it reads and refuses a changed file.
    pub content_hash: u64,
}

/// The output of `plan`: per-frame plans for a whole shot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StateFile {
    /// Format version ([`STATE_VERSION`]).
    pub version: u32,
    /// eyetone's version.
    pub eyetone: String,
    /// [`crate::OUTPUT_VERSION`] of the eyetone that planned it (0: a state
    /// from before it was recorded): `render` refuses another, as its
    /// chunks would not give `map`'s bytes.
    #[serde(default)]
    pub output_version: u32,
    /// What it was made from.
    pub made_from: MadeFrom,
    /// Frames per second used.
    pub fps: f64,
    /// Per frame, in frame order.
    pub frames: Vec<StateFrame>,
}

/// Measures the statistics of `input` (optionally a frame range).
pub fn analyze(
    input: &str,
    range: Option<FrameRange>,
    allow_gaps: bool,
    config: &Config,
) -> Result<StatsFile> {
    config.validate()?;
    let seq = Sequence::discover(input, range, allow_gaps)?;
    let first = probe_frame(&seq.frames[0].path, seq.frames[0].number, &config.read)?;
    let mut config = config.clone();
    config.resolve_view(first.view.as_ref());
    config.validate()?;
    let config = &config;
    let analyser = Analyser::new(first.width, first.height, config.fov_deg);
    let frames = analyse_frames(&seq.frames, config, &analyser)?;
    Ok(StatsFile {
        version: STATS_VERSION,
        eyetone: env!("CARGO_PKG_VERSION").into(),
        input: input.into(),
        width: first.width,
        height: first.height,
        file_fps: first.fps,
        config: config.clone(),
        frames,
    })
}

/// The first option the statistics depend on that differs between `a`
/// (the statistics') and `b`, in words with both values.
fn analysis_difference(a: &Config, b: &Config) -> Option<String> {
    let words = |o: Option<String>| o.unwrap_or_else(|| "the file's own".into());
    let glare = |c: &Config| if c.effects.glare == EffectMode::Off { "off" } else { "on or auto" };
    if a.read.nits_per_unit != b.read.nits_per_unit {
        let (x, y) =
            (a.read.nits_per_unit.map(|v| v.to_string()), b.read.nits_per_unit.map(|v| v.to_string()));
        Some(format!("calibration (cd/m² per unit {} against {})", words(x), words(y)))
    } else if a.read.layer != b.read.layer {
        Some(format!("layer ({} against {})", words(a.read.layer.clone()), words(b.read.layer.clone())))
    } else if a.read.alpha != b.read.alpha {
        Some(format!("alpha mode ({:?} against {:?})", a.read.alpha, b.read.alpha))
    } else if a.fov_deg != b.fov_deg {
        Some(format!("field of view ({}° against {}°)", a.fov_deg, b.fov_deg))
    } else if glare(a) != glare(b) {
        Some(format!("glare setting ({} against {})", glare(a), glare(b)))
    } else {
        None
    }
}

/// Merges statistics pieces (any order), checks that they cover the shot
/// without gaps or overlaps, and runs the adaptation over the whole shot.
///
/// `config` holds the plan's options; the options statistics depend on
/// (calibration, layer, field of view, whether glare was analysed) must match
/// the pieces'.
pub fn plan(pieces: &[(String, StatsFile)], config: &Config, allow_gaps: bool) -> Result<StateFile> {
    config.validate()?;
    let (first_name, first) = pieces.first().ok_or(Error::InvalidOption(OptionError::NoStatistics))?;
    // The field of view `analyze` took from the pictures' own view.
    let mut config = config.clone();
    if config.fov_from_file && first.config.fov_from_file {
        config.fov_deg = first.config.fov_deg;
    }
    let config = &config;
    for (name, p) in pieces {
        let bad = |reason: String| Error::StateFile { path: name.into(), reason };
        if p.version != STATS_VERSION {
            return Err(bad(format!("statistics format {} (this eyetone reads {STATS_VERSION})", p.version)));
        }
        if (p.width, p.height) != (first.width, first.height) {
            return Err(bad(format!(
                "frames are {} x {}, {first_name} has {} x {}",
                p.width, p.height, first.width, first.height
            )));
        }
        if let Some(d) = analysis_difference(&p.config, &first.config) {
            return Err(bad(format!("analysed with another {d} than {first_name}")));
        }
        if let Some(d) = analysis_difference(&p.config, config) {
            return Err(bad(format!(
                "analysed with another {d} than this plan asks for; give plan the options analyze had"
            )));
        }
    }
    let mut frames: Vec<&FrameStats> = pieces.iter().flat_map(|(_, p)| p.frames.iter()).collect();
    frames.sort_by_key(|f| f.number);
    for w in frames.windows(2) {
        match (w[0].number, w[1].number) {
            (Some(a), Some(b)) if a == b => {
                return Err(SequenceError::StatisticsTwice { frame: a }.into());
            }
            (Some(a), Some(b)) if b != a + 1 && !allow_gaps => {
                return Err(SequenceError::StatisticsGap { first: a + 1, last: b - 1 }.into());
            }
            _ => {}
        }
    }
    let dt_s = frame_time_s(config.fps, first.file_fps);
    let view = crate::view::View::new(first.width, first.height, config.fov_deg);
    // Only shot pooling and pre-roll need the statistics up front (a copy).
    let primer: Vec<FrameStats> =
        frames[..Fold::primer_len(config, frames.len())].iter().map(|f| (*f).clone()).collect();
    let mut fold = Fold::new(config, view, dt_s, &primer);
    let mut out = Vec::with_capacity(frames.len());
    for s in frames.iter().copied() {
        out.push(StateFrame {
            plan: fold.step(s.number, s),
            fingerprint_cd_m2: s.fovea_log_mean_cd_m2,
            lum_range_cd_m2: [s.lum_min_cd_m2, s.lum_max_cd_m2],
            content_hash: s.content_hash,
        });
    }
    Ok(StateFile {
        version: STATE_VERSION,
        eyetone: env!("CARGO_PKG_VERSION").into(),
        output_version: crate::OUTPUT_VERSION,
        made_from: MadeFrom {
            input: first.input.clone(),
            width: first.width,
            height: first.height,
            config: config.clone(),
        },
        fps: 1.0 / dt_s,
        frames: out,
    })
}

/// Renders frames of `input` (optionally a range) with the plans of `state`.
/// Frames are decoded and not analysed (the plans carry what rendering
/// needs); the reports' statistics come from the state.
#[allow(clippy::too_many_arguments)]
pub fn render(
    input: &str,
    output: &str,
    state: &StateFile,
    state_path: &Path,
    range: Option<FrameRange>,
    encode: EncodeOptions,
    threads: Option<usize>,
    progress: &dyn Progress,
) -> Result<Report> {
    let bad = |reason: String| Error::StateFile { path: state_path.to_path_buf(), reason };
    if state.version != STATE_VERSION {
        return Err(bad(format!("state format {} (this eyetone reads {STATE_VERSION})", state.version)));
    }
    if state.output_version != crate::OUTPUT_VERSION {
        return Err(bad(format!(
            "planned by an eyetone whose output differs (output version {}; this one writes {}): \
             plan again with this eyetone, so that every chunk is one version's",
            state.output_version,
            crate::OUTPUT_VERSION
        )));
    }
    let config = &state.made_from.config;
    let seq = Sequence::discover(input, range, true)?;
    let out = OutputPattern::parse(output, seq.frames.len())?;
    out.check_against(&seq)?;
    crate::output::prepare_folder(&out.path(seq.frames[0].number))?;
    let span = crate::pipeline::frame_span(&seq);
    let _lock = crate::output::lock::OutputLock::acquire(&out.text(), span)?;
    crate::output::lock::remove_stale_temporaries(&out.text(), span);
    let plans: std::collections::HashMap<Option<i64>, &StateFrame> =
        state.frames.iter().map(|f| (f.plan.number, f)).collect();
    for f in &seq.frames {
        if !plans.contains_key(&f.number) {
            return Err(bad(format!(
                "has no plan for frame {} ({})",
                crate::error::FrameLabel(f.number),
                f.path.display()
            )));
        }
    }
    let (w, h) = (state.made_from.width, state.made_from.height);
    let numbers: Vec<Option<i64>> = seq.frames.iter().map(|f| f.number).collect();
    let paths: Vec<String> = seq.frames.iter().map(|f| f.path.display().to_string()).collect();
    // The plans carry all rendering needs, so frames are decoded and not
    // analysed; each file's content hash must be the one planned from.
    let mut plan_fn = |i: usize, stats: &FrameStats| -> Result<FramePlan> {
        let sf = plans[&numbers[i]];
        if stats.content_hash != sf.content_hash {
            return Err(Error::StateFile {
                path: state_path.to_path_buf(),
                reason: format!(
                    "frame {} ({}) is not the file this state was planned from, or it changed since (content hash {:016x}, planned from {:016x})",
                    crate::error::FrameLabel(numbers[i]),
                    paths[i],
                    stats.content_hash,
                    sf.content_hash
                ),
            });
        }
        Ok(sf.plan.clone())
    };
    let mut reports =
        stream(&seq, &out, config, encode, threads, (None, (w, h)), &mut plan_fn, progress, &|_, _| {
            Ok(None)
        })?;
    for r in &mut reports {
        let sf = plans[&r.frame];
        r.log_mean_cd_m2 = sf.fingerprint_cd_m2;
        [r.lum_min_cd_m2, r.lum_max_cd_m2] = sf.lum_range_cd_m2;
    }
    // Each frame was read with its own calibration unless the option set one.
    let calibration = config.read.nits_per_unit.map(|nits_per_unit| RunCalibration {
        nits_per_unit,
        source: crate::input::CalibrationSource::Option,
        first_frame: absolute(&seq.frames[0].path),
        disagreeing_frames: Vec::new(),
    });
    let paths = (absolute(Path::new(input)), absolute(&out.text()));
    Ok(Report::of_run(config, (&paths.0, &paths.1), calibration, state.fps, None, reports))
}
