//! # eyetone
//!
//! Tone maps HDR frame sequences the way a human eye would see them over
//! time: Ward Larson, Rushmeier & Piatko 1997 histogram adjustment with
//! veiling glare, scotopic colour loss and acuity loss, driven by temporal
//! models of eye adaptation (Pattanaik et al. 2000, Krawczyk et al. 2005,
//! Irawan et al. 2005).
//!
//! The crate root is the API: [`map`] runs a whole shot as `eyetone map`
//! does; [`Analyser`], [`Planner`], [`render`] and [`encode_png`] run its
//! stages one frame at a time; [`measure`] reads back what was written and
//! measures its flicker; [`farm`] splits a shot over machines. Everything
//! else is behind it, one module per stage of the data's way through:
//! input → statistics → the eye's fold (adaptation and tone curve) →
//! rendering with effects → PNG.
//!
//! Map a shipped sequence, then measure what was written:
//!
//! ```
//! use eyetone::{map, measure, Config, EncodeOptions, FlickerOptions, FrameRange, MapJob, NoProgress};
//!
//! let out = tempfile::tempdir().unwrap();
//! let job = MapJob {
//!     input: "sequences/sunrise".into(),
//!     output: out.path().join("f.####.png").to_string_lossy().into_owned(),
//!     range: Some(FrameRange { first: 1, last: 8 }),
//!     allow_gaps: false,
//!     config: Config::default(),
//!     encode: EncodeOptions::default(),
//!     threads: None,
//!     resume: false,
//! };
//! let report = map(&job, &NoProgress)?;
//! assert_eq!(report.frames.len(), 8);
//!
//! // With the run's report, the metrics know the tone curves and the cuts.
//! let opts = FlickerOptions {
//!     input: Some(job.input.clone()),
//!     report: Some(report),
//!     frames: job.range,
//!     ..Default::default()
//! };
//! let flicker = measure(&job.output, &opts)?;
//! assert!(flicker.worst().gbf_hf < 0.5, "{}", flicker.markdown_table());
//! # Ok::<(), eyetone::Error>(())
//! ```

// No `unsafe` but the calls into wider-instruction code behind run-time
// detection and the decoders' SIMD kernels (src/simd.rs says which).
#![deny(unsafe_code)]
#![warn(missing_docs)]
// `!(x >= t)` is how eyetone writes a guard that NaN must also fail.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

#[doc(hidden)]
pub mod internals;

#[cfg(test)]
use internals::testing;
use internals::{
    adapt, buffers, colour, config, curve, effects, error, grid, html, input, json, mapper, metrics, output,
    pipeline, plan, quantise, render, report, resume, rows, simd, stats, view,
};

/// The version of what eyetone writes: under one output version, the same
/// input and options give the same bytes. It goes up with every change
/// that moves them (the change that re-blesses `tests/golden.rs`'s hashes,
/// which checks the two go together). Checkpoints and farm state files
/// record it, so that neither a resumed run nor a farm's chunks mix
/// frames of two versions.
pub const OUTPUT_VERSION: u32 = 4;

// The façade: what a caller needs to map a shot, run its stages one by
// one, measure what was written and split a shot over a farm.

// Mapping a shot.
pub use pipeline::{map, MapJob, NoProgress, Progress};
pub use report::{FrameReport, Report};

// Settings.
pub use adapt::{Model as Adaptation, Params as AdaptationParams};
pub use colour::{Chromaticities, DisplaySpace, GamutMapping, InputSpace, WhiteBalance};
pub use config::{read_cut_list, Config, Cuts, EffectMode, Effects, FovSource, OnCut, Operator, Quality};
pub use curve::{ward97::Ceiling, Display};
pub use output::{BitDepth, Compression, EncodeOptions};

// Reading frames.
pub use input::{
    read_frame, AlphaMode, Calibration, CalibrationSource, Frame, FrameRange, ReadOptions, RunMemory,
    Sequence,
};

// The stages one by one: statistics, the eye's fold, rendering, encoding.
pub use mapper::{Mapper, MapperState};
pub use output::{encode_codes, encode_png};
pub use plan::{FramePlan, PlanState, Planner};
pub use quantise::{Codes, DisplayImage};
pub use render::{render, render_codes};
pub use stats::{Analyser, FrameStats};

// Measuring what was written.
pub use metrics::check::{Note as CheckNote, Thresholds};
pub use metrics::{measure, FlickerOptions, FlickerReport};

// Files: the shot page and the state files' JSON.
pub use html::{shot_page, PageOptions};
pub use json::{read_json, write_json};
pub use output::{prepare_folder, write_atomic};

// Errors.
pub use error::{megabytes, Error, OptionError, Result, RunDifference, SequenceError, Setting};

/// A shot over a farm: statistics per chunk, one sequential plan, then
/// chunks rendered in any order (the README's "Splitting a shot across machines").
pub mod farm {
    pub use crate::internals::farm::{analyze, plan, render, StateFile, StatsFile};
}
