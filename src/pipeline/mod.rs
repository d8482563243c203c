//! The `map` job: a run's setup (the sequence, the output lock, resume)
//! over the thread engine (`engine`), the only code with threads
//! (docs/architecture.md).
//!
//! ```text
//! read (1, in order) ──▶ decode + analyse (a worker) ──▶ plan (1, in order)
//!     ──▶ render + encode (a worker) ──▶ write (1, in order)
//! ```
//! One pool of workers (one per core) runs both heavy stages, each worker
//! taking a planned frame before a file to decode. Stages are joined by
//! bounded crossbeam channels, and a fixed pool of
//! permits (one per frame in flight, returned when a frame is written)
//! bounds memory however long the sequence: a 10,000-frame shot holds no
//! more frames than a 10-frame one. Decoded frames travel with their
//! statistics, so each file is read once; a file byte-identical to the one
//! before (a held frame) is not decoded or analysed again. Work is tagged
//! with the frame's index and put back in order with small `BTreeMap`s.

mod engine;
mod fault;

pub use engine::{analyse_frames, run_memory, stream, PlanFn, WrittenFn};

use crate::config::Config;
use crate::error::Result;
use crate::input::sequence::OutputPattern;
use crate::input::{probe_frame, FrameRange, Sequence, SequenceFrame};
use crate::input::{Calibration, CalibrationSource};
use crate::output::lock::{remove_stale_temporaries, OutputLock};
use crate::output::EncodeOptions;
use crate::plan::frame_time_s;
use crate::report::{absolute, FrameReport, Report, Resumed, RunCalibration, StageTimes};
use crate::resume::{Checkpoint, ResumeFiles, Saver, CHECKPOINT_VERSION};
use crate::stats::{Analyser, FrameStats};
use std::path::Path;

/// Told about a run's progress (the binary draws a progress bar with it).
pub trait Progress: Sync {
    /// The run will write `frames` frames.
    fn begin(&self, _frames: usize) {}
    /// Frame `number` was written to `path`.
    fn frame_written(&self, _number: Option<i64>, _path: &Path) {}
    /// The whole run is read with `calibration`, decided by its first frame `first`.
    fn calibration(&self, _first: &Path, _calibration: &Calibration) {}
    /// Whether to stop: asked before each frame is read. The run then ends
    /// with [`crate::Error::Cancelled`] once the frames in flight are
    /// dropped; every frame written is whole, and `--resume` continues.
    fn cancelled(&self) -> bool {
        false
    }
}

/// A [`Progress`] that ignores everything.
pub struct NoProgress;
impl Progress for NoProgress {}

/// One `eyetone map` job.
#[derive(Debug, Clone)]
pub struct MapJob {
    /// Input pattern, folder or file.
    pub input: String,
    /// Output pattern, folder or file.
    pub output: String,
    /// Frames to map.
    pub range: Option<FrameRange>,
    /// Treat missing frames as elapsed time instead of an error.
    pub allow_gaps: bool,
    /// What to compute.
    pub config: Config,
    /// How to encode.
    pub encode: EncodeOptions,
    /// Worker threads, which decode and render (`None` = rayon's thread count).
    pub threads: Option<usize>,
    /// Continue a killed run: frames whose PNG exists are not rendered again;
    /// their statistics are folded into the eye's state first, so the result
    /// is byte-identical to an uninterrupted run.
    pub resume: bool,
}

/// Tone maps a sequence and writes numbered PNGs; returns the report.
pub fn map(job: &MapJob, progress: &dyn Progress) -> Result<Report> {
    let config = &job.config;
    config.validate()?;
    let seq = Sequence::discover(&job.input, job.range, job.allow_gaps)?;
    let out = OutputPattern::parse(&job.output, seq.frames.len())?;
    out.check_against(&seq)?;
    let n = seq.frames.len();
    // The header is enough to set up: every frame, the first included, is
    // decoded once, in parallel, by the pipeline.
    let memory = run_memory(seq.frames.len(), job.threads, config, &job.encode);
    let read = config.read.for_run(memory);
    let first = probe_frame(&seq.frames[0].path, seq.frames[0].number, &read)?;
    // The first frame's calibration holds for the whole sequence.
    let calibration = first.calibration;
    progress.calibration(&seq.frames[0].path, &calibration);
    let mut run_config = config.clone();
    run_config.read.nits_per_unit = Some(calibration.nits_per_unit);
    let view = run_config.resolve_view(first.view.as_ref());
    run_config.validate()?;
    let config = &run_config;
    let dt_s = frame_time_s(config.fps, first.fps);
    let analyser = Analyser::new(first.width, first.height, config.fov_deg);
    let size = (first.width, first.height);
    crate::output::prepare_folder(&out.path(seq.frames[0].number))?;
    let span = frame_span(&seq);
    let _lock = OutputLock::acquire(&out.text(), span)?;
    remove_stale_temporaries(&out.text(), span);
    let files = ResumeFiles::of(&out.text());
    // Resume: the frames whose PNG is on disk are neither decoded nor
    // rendered again when the checkpoint and the journal cover them; those
    // past it are analysed and planned, not rendered.
    let run = crate::resume::Run {
        resume: job.resume,
        input: &job.input,
        output: &job.output,
        seq: &seq,
        out: &out,
        config,
        encode: &job.encode,
        files: &files,
    };
    let mut start = run.start()?;
    let analyse = |frames: &[SequenceFrame]| analyse_frames(frames, config, &analyser);
    let mut fold = run.fold(analyser.view.clone(), dt_s, &mut start, &analyse)?;
    let (on_disk, mut kept) = (start.on_disk, start.kept);
    let from = kept.len();
    for (k, s) in analyse_frames(&seq.frames[from..on_disk], config, &analyser)?.iter().enumerate() {
        let sf = &seq.frames[from + k];
        let plan = fold.step(sf.number, s);
        let (input, output) = (absolute(&sf.path), absolute(&out.path(sf.number)));
        kept.push(FrameReport::new(s, &plan, &input, &output, StageTimes::default()));
    }
    let resumed = job.resume.then_some(Resumed {
        on_disk,
        from_checkpoint: from,
        reanalysed: on_disk - from,
        rendered: n - on_disk,
    });
    let head = Checkpoint {
        version: CHECKPOINT_VERSION,
        output_version: crate::OUTPUT_VERSION,
        input: job.input.clone(),
        output: job.output.clone(),
        frames: seq.frames.iter().map(|f| f.number).collect(),
        config: config.clone(),
        encode: job.encode,
        written: 0,
        state: fold.state().clone(),
    };
    let saver = Saver::start(&files, head, &kept)?;
    let rest = Sequence { frames: seq.frames[on_disk..].to_vec(), gaps: seq.gaps.clone() };
    let mut plan_fn = |i: usize, stats: &FrameStats| {
        let plan = fold.step(rest.frames[i].number, stats);
        saver.planned(i, fold.state());
        Ok(plan)
    };
    let written = |i: usize, r: &FrameReport| saver.frame_written(i, r);
    let reports = if rest.frames.is_empty() {
        Vec::new()
    } else {
        let sizes = (Some(&analyser), size);
        stream(&rest, &out, config, job.encode, job.threads, sizes, &mut plan_fn, progress, &written)?
    };
    kept.extend(reports);
    let calibration = run_calibration(&seq, &calibration, &kept);
    let paths = (absolute(Path::new(&job.input)), absolute(&out.text()));
    let mut report =
        Report::of_run(config, (&paths.0, &paths.1), Some(calibration), 1.0 / dt_s, resumed, kept);
    report.view = Some(view);
    Ok(report)
}

/// The first and last frame number of a sequence (0 for unnumbered).
pub(crate) fn frame_span(seq: &Sequence) -> (i64, i64) {
    let n = |f: Option<&SequenceFrame>| f.and_then(|f| f.number).unwrap_or(0);
    (n(seq.frames.first()), n(seq.frames.last()))
}

/// The run's calibration record: the first frame's, and the frames whose
/// own calibration differs from it.
fn run_calibration(seq: &Sequence, calibration: &Calibration, reports: &[FrameReport]) -> RunCalibration {
    let first_file = reports.first().and_then(|r| r.file_nits_per_unit);
    let disagreeing_frames = match calibration.source {
        CalibrationSource::Option => Vec::new(),
        _ => reports.iter().filter(|r| r.file_nits_per_unit != first_file).filter_map(|r| r.frame).collect(),
    };
    RunCalibration {
        nits_per_unit: calibration.nits_per_unit,
        source: calibration.source,
        first_frame: absolute(&seq.frames[0].path),
        disagreeing_frames,
    }
}
