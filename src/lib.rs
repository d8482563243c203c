//! # eyetone
//!
//! Tone maps HDR frame sequences the way a human eye would see them over
//! time: Ward Larson, Rushmeier & Piatko 1997 histogram adjustment with
//! veiling glare, scotopic colour loss and acuity loss, driven by temporal
//! models of eye adaptation (Pattanaik et al. 2000, Krawczyk et al. 2005,
//! Irawan et al. 2005).
//!
//! The data's way through, one module per stage:
//! [`input`] (sequences, EXR/HDR) → [`stats`] (foveal image, histogram) →
//! [`plan`] (the sequential fold, using [`adapt`] and [`curve`]) →
//! [`render`] (with [`effects`]) → [`output`] (PNG); [`metrics`] measures
//! flicker of what was written; [`pipeline`] runs it all on threads,
//! recycling each frame's buffers through [`buffers`].
//!
//! ```
//! use eyetone::curve::{Display, ward97};
//! use eyetone::stats::histogram::LogHistogram;
//! // A scene of two decades fits the default 100:1 display: linear fallback.
//! let mut h = LogHistogram::default();
//! for l in [1.0f64, 10.0, 50.0] { h.add(l.ln(), 1.0); }
//! let w = ward97::build(&ward97::Ward97Input {
//!     global: &h.bins, ln_min: 1f64.ln(), ln_max: 50f64.ln(), lwa_cd_m2: 8.0,
//!     ceiling: ward97::Ceiling::Linear, display: Display::default(),
//!     world_threshold: &eyetone::curve::tvi::tvi_cd_m2, stop_fraction: ward97::TOLERANCE, may_give_up: true,
//! });
//! assert_eq!(w.mode, ward97::Ward97Mode::LinearFits);
//! ```

// No `unsafe` but the calls into wider-instruction code behind run-time
// detection and the decoders' SIMD kernels (src/simd.rs says which).
#![deny(unsafe_code)]
#![warn(missing_docs)]
// `!(x >= t)` is how eyetone writes a guard that NaN must also fail.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod adapt;
pub mod buffers;
pub mod colour;
pub mod config;
pub mod curve;
pub mod effects;
pub mod error;
pub mod farm;
pub mod html;
pub mod input;
pub mod metrics;
pub mod output;
pub mod pipeline;
pub mod plan;
pub mod quantise;
pub mod render;
pub mod report;
pub mod resume;
pub mod rows;
mod simd;
pub mod stats;
#[cfg(test)]
mod testing;
pub mod view;

/// The version of what eyetone writes: under one output version, the same
/// input and options give the same bytes. It goes up with every change
/// that moves them (the change that re-blesses `tests/golden.rs`'s hashes,
/// which checks the two go together). Checkpoints and farm state files
/// record it, so that neither a resumed run nor a farm's chunks mix
/// frames of two versions.
pub const OUTPUT_VERSION: u32 = 4;

pub use error::{Error, OptionError, Result, RunDifference, SequenceError, Setting};
