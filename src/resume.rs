//! `map --resume`: a checkpoint of the plan's state, written beside the
//! output as frames are written (in order, so "the state after the last
//! frame written" is well defined), from which a killed run continues
//! without decoding or rendering the frames already on disk; and a journal
//! of the written frames' reports, so that a resumed run's report covers
//! every frame. Both are named after the output pattern, so two runs into
//! one folder keep their own.

use crate::config::Config;
use crate::error::{Error, Result, RunDifference};
use crate::input::sequence::OutputPattern;
use crate::input::{Sequence, SequenceFrame};
use crate::output::EncodeOptions;
use crate::plan::{Fold, PlanState};
use crate::report::FrameReport;
use crate::stats::FrameStats;
use crate::view::View;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Version of the checkpoint format.
pub const CHECKPOINT_VERSION: u32 = 1;

/// What `map` leaves beside its output after each frame it writes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// Format version ([`CHECKPOINT_VERSION`]).
    pub version: u32,
    /// [`crate::OUTPUT_VERSION`] of the eyetone that wrote the frames (0:
    /// one from before it was recorded).
    #[serde(default)]
    pub output_version: u32,
    /// The input as given.
    pub input: String,
    /// The output as given.
    pub output: String,
    /// The run's frame numbers, in order.
    pub frames: Vec<Option<i64>>,
    /// Every option of the run (the calibration resolved).
    pub config: Config,
    /// How frames were encoded.
    pub encode: EncodeOptions,
    /// Frames `0..written` of the run are on disk.
    pub written: usize,
    /// The plan's state after frame `written − 1`.
    pub state: PlanState,
}

/// The files a run keeps beside its output, named after its output pattern
/// (`out/.f.####.png.eyetone-checkpoint.json` for `out/f.%04d.png`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ResumeFiles {
    /// The checkpoint ([`Checkpoint`]).
    pub checkpoint: PathBuf,
    /// The written frames' reports, a JSON line each, in order.
    pub journal: PathBuf,
}

impl ResumeFiles {
    /// The files of the run writing `pattern` (an output in the `####` form,
    /// or its one file).
    pub fn of(pattern: &Path) -> ResumeFiles {
        let dir = pattern.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        let name = pattern.file_name().map_or_else(|| "frames".into(), |n| n.to_string_lossy().into_owned());
        ResumeFiles {
            checkpoint: dir.join(format!(".{name}.eyetone-checkpoint.json")),
            journal: dir.join(format!(".{name}.eyetone-frames.jsonl")),
        }
    }
}

/// The first `n` reports of a journal, if it holds them for `frames`' first
/// `n` frames (a journal cut short or of other frames gives none).
pub fn read_journal(path: &Path, n: usize, frames: &[Option<i64>]) -> Option<Vec<FrameReport>> {
    let text = std::fs::read_to_string(path).ok()?;
    let reports: Vec<FrameReport> =
        text.lines().take(n).map(serde_json::from_str).collect::<std::result::Result<_, _>>().ok()?;
    let same = reports.len() == n && reports.iter().zip(frames).all(|(r, &f)| r.frame == f);
    same.then_some(reports)
}

/// A `map` run as resume sees it.
pub(crate) struct Run<'a> {
    /// `--resume` was given.
    pub(crate) resume: bool,
    /// The input and output as given.
    pub(crate) input: &'a str,
    pub(crate) output: &'a str,
    pub(crate) seq: &'a Sequence,
    pub(crate) out: &'a OutputPattern,
    pub(crate) config: &'a Config,
    pub(crate) encode: &'a EncodeOptions,
    pub(crate) files: &'a ResumeFiles,
}

/// Where a run starts.
pub(crate) struct Start {
    /// Frames whose PNG is on disk already (a prefix: frames are written in
    /// order). They are not rendered again.
    pub(crate) on_disk: usize,
    /// The checkpoint covering the first `kept.len()` of them, whose
    /// reports the journal holds: those are not decoded again either.
    pub(crate) checkpoint: Option<Checkpoint>,
    pub(crate) kept: Vec<FrameReport>,
}

impl Run<'_> {
    /// Where the run starts: without `--resume`, at the first frame. A
    /// checkpoint made with other options or input is refused; shot pooling
    /// uses none, as it needs the whole shot.
    pub(crate) fn start(&self) -> Result<Start> {
        if !self.resume {
            return Ok(Start { on_disk: 0, checkpoint: None, kept: Vec::new() });
        }
        let on_disk = self.seq.frames.iter().take_while(|f| self.out.path(f.number).exists()).count();
        let path = &self.files.checkpoint;
        let c = Checkpoint::read(path)?;
        if let Some(c) = &c {
            c.check_matches(path, self.input, self.output, self.seq, self.config, self.encode)?;
        }
        let usable = self.config.adaptation.model != crate::adapt::Model::Shot;
        let numbers: Vec<Option<i64>> = self.seq.frames.iter().map(|f| f.number).collect();
        let covered = c.filter(|c| usable && c.written <= on_disk).and_then(|c| {
            let kept = read_journal(&self.files.journal, c.written, &numbers)?;
            Some((c, kept))
        });
        Ok(match covered {
            Some((c, kept)) => Start { on_disk, checkpoint: Some(c), kept },
            None => Start { on_disk, checkpoint: None, kept: Vec::new() },
        })
    }

    /// The fold before the first frame to plan: the checkpoint's state, or
    /// a new fold primed with the statistics `analyse` gives of the frames
    /// it needs up front ([`Fold::primer_len`]).
    pub(crate) fn fold(
        &self,
        view: View,
        dt_s: f64,
        start: &mut Start,
        analyse: &dyn Fn(&[SequenceFrame]) -> Result<Vec<FrameStats>>,
    ) -> Result<Fold> {
        if let Some(c) = start.checkpoint.take() {
            let prev = start.kept.len().checked_sub(1).and_then(|i| self.seq.frames[i].number);
            return Ok(Fold::resume(self.config, view, dt_s, c.state, prev));
        }
        let k = Fold::primer_len(self.config, self.seq.frames.len());
        let primer = if k == 0 { Vec::new() } else { analyse(&self.seq.frames[..k])? };
        Ok(Fold::new(self.config, view, dt_s, &primer))
    }
}

/// After each frame written, appends its report to the journal and saves
/// the checkpoint of the plan's state after it (atomically). The journal
/// line comes first, so the checkpoint never covers a frame the journal
/// lacks.
pub(crate) struct Saver<'a> {
    files: &'a ResumeFiles,
    /// The checkpoint but for `written` and `state`.
    head: Checkpoint,
    /// The plan's state after each frame planned and not yet written, by
    /// index in the streamed frames ([`Saver::planned`]).
    states: Mutex<BTreeMap<usize, PlanState>>,
    /// Frames of the run before the streamed ones (on disk already).
    offset: usize,
    journal: Mutex<std::fs::File>,
}

impl<'a> Saver<'a> {
    /// Starts the journal with `kept` (the reports of the frames on disk)
    /// and makes the saver for the frames after them.
    pub(crate) fn start(files: &'a ResumeFiles, head: Checkpoint, kept: &[FrameReport]) -> Result<Saver<'a>> {
        let mut lines = Vec::new();
        for r in kept {
            lines.extend(
                serde_json::to_vec(r)
                    .map_err(|e| Error::StateFile { path: files.journal.clone(), reason: e.to_string() })?,
            );
            lines.push(b'\n');
        }
        crate::output::write_atomic(&files.journal, &lines, None)?;
        let journal = std::fs::OpenOptions::new()
            .append(true)
            .open(&files.journal)
            .map_err(|e| Error::io(&files.journal, e))?;
        Ok(Saver {
            files,
            head,
            states: Mutex::new(BTreeMap::new()),
            offset: kept.len(),
            journal: Mutex::new(journal),
        })
    }

    /// Streamed frame `i` was planned, leaving the fold in `state`: the
    /// checkpoint to save once it is written.
    pub(crate) fn planned(&self, i: usize, state: &PlanState) {
        if let Ok(mut m) = self.states.lock() {
            m.insert(i, state.clone());
        }
    }

    /// Streamed frame `i` was written: its report goes to the journal, the
    /// plan's state after it to the checkpoint. Gives the checkpoint it
    /// replaced, still open: closing it frees its blocks, slow on a file
    /// system that discards them, so the pipeline leaves that to its
    /// workers.
    pub(crate) fn frame_written(&self, i: usize, report: &FrameReport) -> Result<Option<std::fs::File>> {
        let bad =
            |path: &Path, e: serde_json::Error| Error::StateFile { path: path.into(), reason: e.to_string() };
        let mut line = serde_json::to_vec(report).map_err(|e| bad(&self.files.journal, e))?;
        line.push(b'\n');
        if let Ok(mut j) = self.journal.lock() {
            j.write_all(&line).map_err(|e| Error::io(&self.files.journal, e))?;
        }
        let state = self.states.lock().ok().and_then(|mut m| {
            let s = m.remove(&i);
            m.retain(|&k, _| k > i);
            s
        });
        let Some(state) = state else { return Ok(None) };
        let c = Checkpoint { written: self.offset + i + 1, state, ..self.head.clone() };
        let bytes = serde_json::to_vec(&c).map_err(|e| bad(&self.files.checkpoint, e))?;
        crate::output::Temporary::write(&self.files.checkpoint, &bytes, report.frame)?.commit()
    }
}

impl Checkpoint {
    /// Reads the checkpoint at `path`, if there is one.
    pub fn read(path: &Path) -> Result<Option<Checkpoint>> {
        match std::fs::read(path) {
            Ok(bytes) => serde_json::from_slice(&bytes).map(Some).map_err(|e| Error::StateFile {
                path: path.into(),
                reason: format!("not a checkpoint: {e}"),
            }),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(Error::io(path, e)),
        }
    }

    /// Refuses a checkpoint made for another run, saying what differs.
    pub fn check_matches(
        &self,
        path: &Path,
        input: &str,
        output: &str,
        seq: &Sequence,
        config: &Config,
        encode: &EncodeOptions,
    ) -> Result<()> {
        let frames: Vec<Option<i64>> = seq.frames.iter().map(|f| f.number).collect();
        let differs = if self.version != CHECKPOINT_VERSION {
            Some(RunDifference::Version { found: self.version, expected: CHECKPOINT_VERSION })
        } else if self.output_version != crate::OUTPUT_VERSION {
            Some(RunDifference::OutputVersion { was: self.output_version, now: crate::OUTPUT_VERSION })
        } else if self.input != input {
            Some(RunDifference::Input { was: self.input.clone(), now: input.into() })
        } else if self.output != output {
            Some(RunDifference::Output { was: self.output.clone(), now: output.into() })
        } else if self.frames != frames {
            Some(RunDifference::Frames { was: self.frames.len(), now: frames.len() })
        } else if &self.encode != encode {
            Some(RunDifference::Encoding)
        } else if &self.config != config {
            let (a, b) = (serde_json::to_value(&self.config).ok(), serde_json::to_value(config).ok());
            let names: Vec<String> = match (a, b) {
                (Some(serde_json::Value::Object(a)), Some(serde_json::Value::Object(b))) => {
                    a.iter().filter(|(k, v)| b.get(*k) != Some(v)).map(|(k, _)| k.clone()).collect()
                }
                _ => vec![],
            };
            Some(RunDifference::Options(names))
        } else {
            None
        };
        match differs {
            Some(differs) => Err(Error::StaleCheckpoint { path: path.into(), differs }),
            None => Ok(()),
        }
    }
}
