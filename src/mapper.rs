//! Frames mapped one at a time, in memory: for a pipeline that holds its
//! frames already (a compositor, a renderer's callback, Python). Each push
//! is what `map` does to one frame (statistics, the eye's fold, rendering
//! to codes), so frames pushed in order give the bytes `map` writes for the
//! same frames read from files. The state between pushes is plain data
//! ([`MapperState`]) and carries the eye across processes.

use crate::adapt::Model;
use crate::buffers::Buffers;
use crate::colour::{Chromaticities, FileSpace, InputColour};
use crate::config::Config;
use crate::error::{Error, FrameLabel, OptionError, Result};
use crate::input::{AlphaMode, Frame};
use crate::plan::{Fold, FramePlan, PlanState};
use crate::quantise::{BitDepth, Codes};
use crate::report::{FrameColour, FrameReport, StageTimes};
use crate::stats::Analyser;
use serde::{Deserialize, Serialize};

/// Version of the [`MapperState`] format.
pub const MAPPER_STATE_VERSION: u32 = 1;

/// Maps frames pushed one by one (see the module documentation).
#[derive(Debug, Clone)]
pub struct Mapper {
    config: Config,
    fps: f64,
    bit_depth: BitDepth,
    /// Set up by the first frame pushed: its size fixes the view.
    run: Option<Run>,
    /// A resumed state, taken up by the first frame pushed.
    resumed: Option<MapperState>,
    /// Frames pushed so far, resumed ones included.
    pushed: u64,
}

#[derive(Debug, Clone)]
struct Run {
    analyser: Analyser,
    fold: Fold,
    last_number: Option<i64>,
}

/// Everything a [`Mapper`] needs to continue in another process.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MapperState {
    /// Format version ([`MAPPER_STATE_VERSION`]).
    pub version: u32,
    /// [`crate::OUTPUT_VERSION`] of the eyetone that made it.
    pub output_version: u32,
    /// The mapper's options.
    pub config: Config,
    /// Frames per second.
    pub fps: f64,
    /// Code depth.
    pub bit_depth: BitDepth,
    /// Frame size, pixels (0 × 0 before the first push).
    pub width: usize,
    /// Frame height, pixels.
    pub height: usize,
    /// Frames pushed so far.
    pub pushed: u64,
    /// The number of the last frame pushed.
    pub last_number: Option<i64>,
    /// The eye's fold after it (`None` before the first push).
    pub state: Option<PlanState>,
}

impl Mapper {
    /// A mapper of frames shown `fps` times a second, rendering to
    /// `bit_depth` codes. Shot pooling (`--adaptation shot`) and a pre-roll
    /// need frames ahead of the one pushed, so they are refused here.
    pub fn new(config: Config, fps: f64, bit_depth: BitDepth) -> Result<Mapper> {
        config.validate()?;
        if !(fps > 0.0 && fps.is_finite()) {
            return Err(OptionError::OutOfRange {
                setting: crate::error::Setting::Fps,
                valid: "a positive number of frames a second",
                value: fps,
            }
            .into());
        }
        if config.adaptation.model == Model::Shot || config.preroll_frames > 1 {
            return Err(OptionError::NeedsWholeShot.into());
        }
        Ok(Mapper { config, fps, bit_depth, run: None, resumed: None, pushed: 0 })
    }

    /// A mapper that continues from `state` ([`Mapper::state`]): its next
    /// push gives the bytes an uninterrupted mapper gives.
    pub fn resume(state: MapperState) -> Result<Mapper> {
        if state.version != MAPPER_STATE_VERSION || state.output_version != crate::OUTPUT_VERSION {
            return Err(OptionError::StateVersion {
                found: state.version,
                output_version: state.output_version,
            }
            .into());
        }
        let mut m = Mapper::new(state.config.clone(), state.fps, state.bit_depth)?;
        m.pushed = state.pushed;
        m.resumed = state.state.is_some().then_some(state);
        Ok(m)
    }

    /// The state after the frames pushed so far.
    pub fn state(&self) -> MapperState {
        let (width, height, last_number, state) = match (&self.run, &self.resumed) {
            (Some(r), _) => {
                (r.analyser.view.width, r.analyser.view.height, r.last_number, Some(r.fold.state()))
            }
            (None, Some(s)) => (s.width, s.height, s.last_number, s.state.as_ref()),
            (None, None) => (0, 0, None, None),
        };
        MapperState {
            version: MAPPER_STATE_VERSION,
            output_version: crate::OUTPUT_VERSION,
            config: self.config.clone(),
            fps: self.fps,
            bit_depth: self.bit_depth,
            width,
            height,
            pushed: self.pushed,
            last_number,
            state: state.cloned(),
        }
    }

    /// A frame of `width × height` linear RGB planes, read as the mapper's
    /// options say (`nits_per_unit`, default 1: the planes are cd/m²; the
    /// input space, default Rec.709; the white balance), with a
    /// premultiplied `alpha` plane kept unless the options drop it.
    pub fn frame(&self, width: usize, height: usize, rgb: [Vec<f32>; 3], alpha: Option<Vec<f32>>) -> Frame {
        let read = &self.config.read;
        let colour = InputColour::resolve(
            FileSpace::Absent,
            Chromaticities::REC709,
            read.input_space,
            read.white_balance,
        );
        let nits = read.nits_per_unit.unwrap_or(1.0);
        let mut frame = Frame::from_rgb_in(
            None,
            "memory".into(),
            width,
            height,
            rgb,
            &colour,
            nits,
            Buffers::FRESH,
            None,
        );
        if let Some(a) = alpha.filter(|_| read.alpha == AlphaMode::Keep) {
            frame.set_alpha(a);
        }
        frame
    }

    /// Frames pushed so far.
    pub fn pushed(&self) -> u64 {
        self.pushed
    }

    /// Maps the next frame: its display codes, its report entry (input and
    /// output paths empty) and its plan. A frame without a number is
    /// numbered after the one before (the first is 1). Every frame must
    /// have the first one's size.
    pub fn push(&mut self, frame: &Frame) -> Result<(Codes, FrameReport, FramePlan)> {
        let number = frame.number.or(Some(self.last_number().map_or(self.pushed as i64 + 1, |n| n + 1)));
        let run = match self.run.take() {
            Some(r) => r,
            None => self.start(frame)?,
        };
        let run = self.run.insert(run);
        let view = &run.analyser.view;
        if (frame.width, frame.height) != (view.width, view.height) {
            return Err(Error::Decode {
                path: frame.path.clone(),
                frame: FrameLabel(number),
                reason: format!(
                    "frame is {} x {} but the frames before it are {} x {}",
                    frame.width, frame.height, view.width, view.height
                ),
            });
        }
        let mut stats = run.analyser.analyse(frame);
        stats.number = number;
        let plan = run.fold.step(number, &stats);
        run.last_number = number;
        self.pushed += 1;
        let codes = crate::render::render_codes(frame, &plan, self.bit_depth);
        let mut report = FrameReport::new(&stats, &plan, "", "", StageTimes::default());
        report.file_nits_per_unit = frame.file_nits_per_unit;
        report.alpha_ignored = frame.alpha_ignored;
        report.colour =
            Some(FrameColour::new(&frame.colour, codes.gamut_mapped_px, codes.width * codes.height));
        Ok((codes, report, plan))
    }

    fn last_number(&self) -> Option<i64> {
        match (&self.run, &self.resumed) {
            (Some(r), _) => r.last_number,
            (None, Some(s)) => s.last_number,
            (None, None) => None,
        }
    }

    /// The run's analyser and fold, set up for the first frame's size (or
    /// taken from the resumed state, whose size it must have).
    fn start(&mut self, frame: &Frame) -> Result<Run> {
        let analyser = Analyser::new(frame.width, frame.height, self.config.fov_deg);
        let view = analyser.view.clone();
        let dt_s = 1.0 / self.fps;
        let (fold, last_number) = match self.resumed.take() {
            Some(s) if (s.width, s.height) != (frame.width, frame.height) => {
                return Err(Error::Decode {
                    path: frame.path.clone(),
                    frame: FrameLabel(frame.number),
                    reason: format!(
                        "frame is {} x {} but the resumed state is of {} x {} frames",
                        frame.width, frame.height, s.width, s.height
                    ),
                });
            }
            Some(MapperState { state: Some(state), last_number, .. }) => {
                (Fold::resume(&self.config, view, dt_s, state, last_number), last_number)
            }
            _ => (Fold::new(&self.config, view, dt_s, &[]), None),
        };
        Ok(Run { analyser, fold, last_number })
    }
}
