//! Flicker and temporal-coherence metrics of a written PNG sequence, for
//! eyetone's output or any other tone mapper's (docs/science.md §6).
//!
//! Flicker is the part of the output's change that the input does not
//! explain *and* that is not smooth. An intended light change is content,
//! and so is the eye's smooth recovery after it, so every metric but M3
//! looks only where the input is static (its log-mean moved less than
//! [`JUMP_STATIC_EV`] from frame to frame), and at the non-smooth part of
//! the change:
//!
//! - **M1** global flicker, on the mean L* `b(t)`: `GBF_hf`, the RMS of `b`
//!   minus a local quadratic fit over ±0.25 s, over frames whose whole
//!   window is static; `GBF_jump`, the largest non-smooth step of `b` on
//!   static input ([`non_smooth_step`]: an oscillation's size, or the part
//!   of a step beyond twice the step before; a one-frame step of `h` reads
//!   `h`, an adaptation settling reads nothing);
//! - **M2** per-pixel flicker: over pixels whose input is static (and
//!   every input within [`STATIC_REACH_CELLS`] of them: a moving light's
//!   glare moves with it), the 95th percentile of the RMS non-smooth step
//!   of each pixel's L* on static input (a smooth global change scores
//!   nothing; a whole-frame pump scores in every pixel; a pixel's first
//!   step off a two-frame plateau at the display's white is not read, as
//!   its light was clipped there); without the input it is computed over
//!   all pixels and says so;
//! - **M3** brightness reversals: the fraction of frames where the input key
//!   moves > 0.1 EV, by no less than on the frame before (easing-off frames
//!   are left out: there a lagging eye legitimately catches up), and the
//!   output key moves the other way by > 0.02 EV; with a report, frames
//!   where the eye's adaptation outran the input's level (the eye catching
//!   up as it speeds up) are left out as well;
//! - **M4** curve jitter: on static input, the largest step in time of the
//!   tone curve's display value (clipped to [0, 1]) that undoes the step
//!   before ([`turn_back`]), at the luminances present, in display JNDs
//!   (needs the run's `--report`).
//!
//! Static input is judged on a robust input level (the 5 %-trimmed mean of
//! `ln L` with `--input`, else the report's adaptation target), so a small
//! light toggling does not make the frame a light change.
//!
//! All are computed per shot; shots follow the report's cuts and `--cuts`.
//! The kernels are pure functions over slices so they can be tested on
//! sequences with known answers.

pub mod check;
pub mod svg;

use crate::buffers::Recycler;
use crate::colour::display::Transfer;
use crate::colour::{lstar, srgb_eotf};
use crate::curve::tvi::tvi_cd_m2;
use crate::error::{Error, FrameLabel, Result, SequenceError};
use crate::input::{decode_frame_streamed, ReadOptions, Sequence, SequenceFrame};
use crate::report::Report;
use serde::{Deserialize, Serialize};
use std::path::Path;

mod explain;
mod kernels;
pub use kernels::{gbf_hf, gbf_jump, non_smooth_step, p95, reversals, static_steps, turn_back, EyeTrack};

mod load;
use load::{next_loaded, LoadPools, Loaded, LoadedInput, VeilModel};

mod pixel;
pub use pixel::near_any;
use pixel::{static_reach_px, trimmed_mean, PixelFlicker};

mod jitter;
use jitter::curve_jitter;

mod measures;
pub use measures::{FlickerReport, FrameMeasure, M2Scope, ShotMetrics};

/// Input key change below which a frame counts as "input static" for `GBF_jump`, EV.
pub const JUMP_STATIC_EV: f64 = 0.05;
/// Input key change that makes a frame a candidate for a reversal, EV.
pub const REVERSAL_INPUT_EV: f64 = 0.1;
/// Output key change the other way that makes it a reversal, EV.
pub const REVERSAL_OUTPUT_EV: f64 = 0.02;
/// A pixel is static when its input never changes by more than this (ln units) between frames.
pub const STATIC_PIXEL_LN: f32 = 0.01;
/// Nor does a pixel count as static for M2 when an input change lies within
/// this many foveal cells of it: the veil is made per cell and interpolated
/// between cell centres, so a light that moves carries its own glare that
/// far (content, as the light's motion is), and most strongly right there.
pub const STATIC_REACH_CELLS: f64 = 2.0;
/// Lowest display luminance (relative) entering the output key; about the first 8-bit code.
const KEY_FLOOR: f64 = 1e-4;

/// L* at or above which a pixel is at the display's white (M2).
const WHITE_LSTAR: f32 = 99.99;

/// What to measure against.
#[derive(Debug, Clone, Default)]
pub struct FlickerOptions {
    /// Input sequence (pattern, folder or file) for the input key and static pixels.
    pub input: Option<String>,
    /// How to read the input.
    pub read: ReadOptions,
    /// The run's report (curves, cuts, input log-means, adaptation).
    pub report: Option<Report>,
    /// Frames per second (default: the report's, else 24).
    pub fps: Option<f64>,
    /// Extra cut frames.
    pub cuts: Vec<i64>,
    /// Only these frames of the output and the input (default: all).
    pub frames: Option<crate::input::FrameRange>,
}

/// The M1, M2 and M3 metrics of the shot `f` (its per-pixel accumulator `px`).
fn shot_metrics(f: &[FrameMeasure], px: &PixelFlicker, fps: f64, pixel_gated: bool) -> ShotMetrics {
    // The output's brightness, less what the run's curve explains where
    // every frame of the shot has it.
    let explained: Option<Vec<f64>> = f.iter().map(|m| m.explained_lstar).collect();
    let b: Vec<f64> = match &explained {
        Some(e) => explain::dead_banded(&f.iter().zip(e).map(|(m, e)| m.mean_lstar - e).collect::<Vec<_>>()),
        None => f.iter().map(|m| m.mean_lstar).collect(),
    };
    let out_ev: Vec<f64> = f.iter().map(|m| m.output_key_ev).collect();
    let in_ev: Option<Vec<f64>> = f.iter().map(|m| m.input_key_ev).collect();
    let level: Option<Vec<f64>> = f.iter().map(|m| m.input_level_ev).collect();
    let steady = static_steps(level.as_deref(), f.len());
    let half = (0.25 * fps).round() as usize;
    let (jump, jt) = gbf_jump(&b, &steady);
    let (hf, hf_t) = gbf_hf(&b, &steady, half);
    let adaptation: Option<Vec<f64>> = f.iter().map(|m| m.adaptation_ev).collect();
    let eye = level
        .as_deref()
        .zip(adaptation.as_deref())
        .map(|(level_ev, adaptation_ev)| EyeTrack { level_ev, adaptation_ev });
    let (m3, hits) = match &in_ev {
        Some(k) => reversals(k, &out_ev, eye),
        None => (0.0, vec![]),
    };
    let (m2, m2_pixels) = px.finish(pixel_gated);
    ShotMetrics {
        first: f.first().and_then(|m| m.frame),
        last: f.last().and_then(|m| m.frame),
        gbf_hf: hf,
        gbf_hf_frame: hf_t.and_then(|t| f[t].frame),
        gbf_jump: jump,
        gbf_jump_frame: jt.and_then(|t| f[t].frame),
        m2,
        m2_pixels,
        m2_scope: if pixel_gated { M2Scope::StaticPixels } else { M2Scope::AllPixels },
        m2_frames: m2.and(f.first().and_then(|m| m.frame).zip(f.last().and_then(|m| m.frame))),
        m2_frame: m2.and(px.worst_frame()).and_then(|t| f.get(t)).and_then(|m| m.frame),
        m3,
        m3_frames: hits.iter().filter_map(|&t| f[t].frame).collect(),
        m4: None,
        m4_frame: None,
    }
}

/// A frame's input key and level (log2 cd/m²) as its report gives them.
fn report_levels(rep: Option<&crate::report::FrameReport>) -> (Option<f64>, Option<f64>) {
    (rep.map(|r| r.log_mean_cd_m2.max(1e-7).log2()), rep.map(|r| r.target_cd_m2.max(1e-7).log2()))
}

const SIZE_CHANGED: &str = "frame size differs from the previous frame";

/// The input sequence, when the options give one: as many frames as the output.
fn input_sequence(seq: &Sequence, opts: &FlickerOptions) -> Result<Option<Sequence>> {
    let Some(i) = &opts.input else { return Ok(None) };
    let inp = Sequence::discover(i, opts.frames, true)?;
    if inp.frames.len() != seq.frames.len() {
        return Err(
            SequenceError::LengthMismatch { input: inp.frames.len(), output: seq.frames.len() }.into()
        );
    }
    Ok(Some(inp))
}

/// `opts` reading the input with the run's calibration unless they say otherwise.
fn with_run_calibration(opts: &FlickerOptions) -> FlickerOptions {
    let run_nits = opts.report.as_ref().and_then(|r| r.calibration.as_ref()).map(|c| c.nits_per_unit);
    let read = ReadOptions { nits_per_unit: opts.read.nits_per_unit.or(run_nits), ..opts.read.clone() };
    FlickerOptions { read, ..opts.clone() }
}

/// Measures a written PNG sequence.
pub fn measure(output: &str, opts: &FlickerOptions) -> Result<FlickerReport> {
    let opts = &with_run_calibration(opts);
    let seq = Sequence::discover_in(output, opts.frames, &["png"])?;
    let fps = opts.fps.or(opts.report.as_ref().map(|r| r.fps)).unwrap_or(24.0);
    let input = input_sequence(&seq, opts)?;
    let by_number: std::collections::HashMap<Option<i64>, &crate::report::FrameReport> =
        opts.report.iter().flat_map(|r| r.frames.iter().rev().map(|f| (f.frame, f))).collect();
    let mut frames: Vec<FrameMeasure> = Vec::with_capacity(seq.frames.len());
    let mut shots: Vec<ShotMetrics> = Vec::new();
    let mut shot_start = 0usize;
    let mut px: Option<PixelFlicker> = None;
    let mut prev_in: Option<Vec<f32>> = None;
    let pixel_gated = input.is_some();
    // The view the run was mapped with, for the foveal cell's size.
    let fov_deg = opts.report.as_ref().map_or(crate::config::Config::default().fov_deg, |r| r.config.fov_deg);
    let mut loaded: std::collections::VecDeque<Loaded> = std::collections::VecDeque::new();
    let pools = LoadPools::new(2 * rayon::current_num_threads().max(1));
    // With the run's report and its input, what its glare does to the input.
    let veil: Option<VeilModel> = (opts.report.is_some() && input.is_some()).then(VeilModel::new);
    for (i, sf) in seq.frames.iter().enumerate() {
        let Loaded { png: d, input: inp } =
            next_loaded(&mut loaded, i, (&seq, input.as_ref()), opts, &pools, veil.as_ref())?;
        let rep = by_number.get(&sf.number).copied();
        let cut = i > 0 && (rep.is_some_and(|r| r.cut) || sf.number.is_some_and(|n| opts.cuts.contains(&n)));
        // The input's key and level: the input's own, else the report's.
        let (mut input_key_ev, mut input_level_ev) = report_levels(rep);
        let (mut in_ln, mut veil_cells) = (None, None);
        if let Some(LoadedInput { ln, key_ev, level_ev, veil_cells: v }) = inp {
            if ln.len() != d.lstar.len() {
                let f = input.as_ref().map_or(&sf.path, |s| &s.frames[i].path);
                return Err(Error::decode(f, sf.number, "input and output frames differ in size"));
            }
            (input_key_ev, input_level_ev, in_ln, veil_cells) = (Some(key_ev), Some(level_ev), Some(ln), v);
        }
        if cut {
            if let Some(p) = &px {
                shots.push(shot_metrics(&frames[shot_start..i], p, fps, pixel_gated));
            }
            shot_start = i;
            px = None;
            prev_in = None;
        }
        if px.as_ref().is_some_and(|p| p.sum_sq.len() != d.lstar.len()) {
            return Err(Error::Png {
                path: sf.path.clone(),
                frame: FrameLabel(sf.number),
                reason: SIZE_CHANGED.into(),
            });
        }
        // The step into the frame is static when the input's level held.
        let steady = match (frames.last(), input_level_ev) {
            (Some(p), Some(k)) if i > shot_start => {
                p.input_level_ev.is_some_and(|pk| (k - pk).abs() < JUMP_STATIC_EV)
            }
            _ => true,
        };
        // With the run's curve and the input, what the curve explains.
        let model = veil.as_ref().and_then(|v| v.get()).and_then(|m| m.as_ref());
        let explained = explain::Explained::of(rep, opts.report.as_ref(), in_ln.as_deref())
            .and_then(|e| e.with_veil(veil_cells.as_deref(), model).explain(d.width, pools.rows.take()));
        let explained_lstar = explained.as_ref().map(|(_, m)| *m);
        let acc = px.get_or_insert_with(|| {
            let (w, n) = (d.width, d.lstar.len());
            PixelFlicker::new(n, w, static_reach_px(w, n / w.max(1), fov_deg))
        });
        if let (Some(pi), Some(ci), true) = (&prev_in, &in_ln, steady) {
            acc.input_step(pi, ci);
        }
        let done = acc.push(d.lstar, explained.map(|(e, _)| e), steady);
        for row in done.into_iter().chain(std::mem::replace(&mut prev_in, in_ln)) {
            pools.rows.give(row);
        }
        frames.push(FrameMeasure {
            frame: sf.number,
            mean_lstar: d.mean_lstar,
            explained_lstar,
            output_key_ev: d.key_ev,
            input_key_ev,
            input_level_ev,
            adaptation_ev: rep.map(|r| r.adaptation_cd_m2.max(1e-7).log2()),
            cone_ev: rep.map(|r| r.cone_cd_m2.max(1e-7).log2()),
            rod_ev: rep.map(|r| r.rod_cd_m2.max(1e-7).log2()),
            cut,
        });
    }
    if let Some(p) = &px {
        shots.push(shot_metrics(&frames[shot_start..], p, fps, pixel_gated));
    }
    if let Some(r) = &opts.report {
        curve_jitter(r, &opts.cuts, &mut shots);
    }
    Ok(FlickerReport { fps, gated: frames.iter().all(|f| f.input_level_ev.is_some()), shots, frames })
}

#[cfg(test)]
mod tests {
    use super::kernels::quadratic_residual;

    #[test]
    fn m2_leaves_a_pixels_first_step_off_the_white_unread_but_not_flicker_at_white() {
        // Pixel 0 sits at white, then the curve brings it down smoothly;
        // pixel 1 flickers between white and grey.
        let frames: [[f32; 2]; 7] = [
            [100.0, 100.0],
            [100.0, 80.0],
            [100.0, 100.0],
            [95.0, 80.0],
            [92.0, 100.0],
            [90.0, 80.0],
            [89.0, 100.0],
        ];
        let mut px = PixelFlicker::new(2, 2, 0);
        for f in frames {
            px.push(f.to_vec(), None, true);
        }
        let rms = |i: usize| (px.sum_sq[i] / px.count as f64).sqrt();
        assert_eq!(rms(0), 0.0, "leaving the white plateau is not flicker");
        assert!(rms(1) > 10.0, "white/grey flicker still is: {}", rms(1));
        // Without the plateau the same step is read.
        let mut px = PixelFlicker::new(1, 1, 0);
        for v in [99.0f32, 99.0, 94.0, 91.0] {
            px.push(vec![v], None, true);
        }
        assert!(px.sum_sq[0] > 0.0);
    }

    use super::*;

    #[test]
    fn the_trimmed_mean_is_the_mean_of_the_sorted_central_ninety_percent() {
        let mut x = 12345u64;
        for n in [0usize, 1, 19, 20, 21, 39, 40, 1000, 1001] {
            let v: Vec<f32> = (0..n)
                .map(|_| {
                    x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                    ((x >> 40) % 1000) as f32 / 10.0 - 50.0
                })
                .collect();
            let mut s = v.clone();
            s.sort_by(|a, b| a.total_cmp(b));
            let k = n / 20;
            let mid = &s[k..n - k];
            let want = mid.iter().map(|&x| x as f64).sum::<f64>() / mid.len().max(1) as f64;
            let got = trimmed_mean(&v, &mut Vec::new());
            assert!((got - want).abs() < 1e-9, "n {n}: {got} against {want}");
        }
    }

    #[test]
    fn near_any_marks_the_square_around_each_set_pixel_cut_at_the_edges() {
        let (w, h) = (9usize, 7usize);
        let mut mask = vec![false; w * h];
        for (x, y) in [(4, 3), (0, 6)] {
            mask[y * w + x] = true;
        }
        for reach in 0..4usize {
            let got = near_any(&mask, w, reach);
            for y in 0..h {
                for x in 0..w {
                    let want = [(4usize, 3usize), (0, 6)]
                        .iter()
                        .any(|&(cx, cy)| x.abs_diff(cx) <= reach && y.abs_diff(cy) <= reach);
                    assert_eq!(got[y * w + x], want, "reach {reach} at ({x}, {y})");
                }
            }
        }
        // One row, one column, and a reach beyond the frame.
        assert_eq!(near_any(&[false, true, false, false], 4, 1), [true, true, true, false]);
        assert_eq!(near_any(&[false, false, true], 1, 1), [false, true, true]);
        assert_eq!(near_any(&[true, false, false], 3, 10), [true; 3]);
    }

    #[test]
    fn the_static_reach_is_two_cells_of_the_view() {
        // 40° across 1920 × 1080: 42 × 23 cells of 45.7 × 47.0 pixels.
        assert_eq!(static_reach_px(1920, 1080, 40.0), 94);
        assert_eq!(static_reach_px(160, 90, 40.0), 8);
        // A narrower view has fewer, larger cells.
        assert!(static_reach_px(1920, 1080, 20.0) > 94);
    }

    #[test]
    fn constant_sequence_scores_zero() {
        let b = vec![50.0; 48];
        let steady = vec![true; 48];
        assert_eq!(gbf_hf(&b, &steady, 6).0, 0.0);
        assert_eq!(gbf_jump(&b, &steady).0, 0.0);
        let k = vec![3.0; 48];
        assert_eq!(reversals(&k, &k, None).0, 0.0);
    }

    #[test]
    fn alternation_is_flicker_and_a_smooth_recovery_is_not() {
        // ±2 on alternate frames: every step turns back, 4 L*.
        let b: Vec<f64> = (0..24).map(|t| if t % 2 == 0 { 48.0 } else { 52.0 }).collect();
        let steady = vec![true; 24];
        assert_eq!(gbf_jump(&b, &steady), (4.0, Some(2)));
        assert!(gbf_hf(&b, &steady, 6).0 > 1.5, "{}", gbf_hf(&b, &steady, 6).0);
        // An exponential recovery of 20 L* with τ = 0.08 s at 24 fps: 8 L*
        // in its first frame, settling.
        let rec: Vec<f64> = (0..48).map(|t| 40.0 - 20.0 * (-(t as f64) / (0.08 * 24.0)).exp()).collect();
        assert_eq!(gbf_jump(&rec, &[true; 48]).0, 0.0);
        let slow: Vec<f64> = (0..48).map(|t| 40.0 - 20.0 * (-(t as f64) / (0.4 * 24.0)).exp()).collect();
        assert!(gbf_hf(&slow, &[true; 48], 6).0 < 0.1, "{}", gbf_hf(&slow, &[true; 48], 6).0);
        // A one-frame step of h reads h.
        let step: Vec<f64> = (0..10).map(|t| if t < 5 { 30.0 } else { 33.0 }).collect();
        assert!((gbf_jump(&step, &[true; 10]).0 - 3.0).abs() < 1e-12);
        // The same step while the input moves is content, not a jump.
        let k: Vec<f64> = (0..10).map(|t| if t < 5 { 0.0 } else { 5.0 }).collect();
        let moving = static_steps(Some(&k), 10);
        assert_eq!(gbf_jump(&step, &moving).0, 0.0);
        assert_eq!(gbf_hf(&step, &moving, 2).0, 0.0);
    }

    #[test]
    fn quadratic_residual_is_zero_on_a_parabola() {
        let b: Vec<f64> = (0..13).map(|t| 3.0 + 0.5 * t as f64 - 0.1 * (t * t) as f64).collect();
        for t in 0..13usize {
            assert!(quadratic_residual(&b, t.saturating_sub(6), (t + 6).min(12), t).abs() < 1e-9);
        }
    }

    #[test]
    fn a_planted_reversal_is_counted_and_easing_off_is_not() {
        // Input brightens 0.5 EV per frame; output follows except at frame 5.
        let input: Vec<f64> = (0..10).map(|t| 0.5 * t as f64).collect();
        let mut output: Vec<f64> = (0..10).map(|t| 0.1 * t as f64).collect();
        output[5] = output[4] - 0.1;
        for o in output.iter_mut().skip(6) {
            *o -= 0.2;
        }
        let (frac, hits) = reversals(&input, &output, None);
        assert_eq!(hits, vec![5]);
        assert!((frac - 1.0 / 9.0).abs() < 1e-12);
        // Easing off: the input's change shrinks, the eye catches up the other way.
        let ease = [0.0, 1.0, 1.8, 2.4, 2.8];
        let out = [0.0, 0.5, 0.9, 0.8, 0.7];
        assert!(reversals(&ease, &out, None).1.is_empty());
    }

    #[test]
    fn an_eye_that_outruns_the_scene_explains_a_reversal_and_a_lagging_one_does_not() {
        // The input rises 0.5 EV a frame; the output darkens at frame 5.
        let input: Vec<f64> = (0..10).map(|t| 0.5 * t as f64).collect();
        let mut output: Vec<f64> = (0..10).map(|t| 0.1 * t as f64).collect();
        output[5] = output[4] - 0.1;
        // The eye rose 0.6 EV into frame 5: it caught up on the scene.
        let mut fast: Vec<f64> = (0..10).map(|t| 0.5 * t as f64 - 1.0).collect();
        for a in fast.iter_mut().skip(5) {
            *a += 0.1;
        }
        let eye = EyeTrack { level_ev: &input, adaptation_ev: &fast };
        assert!(reversals(&input, &output, Some(eye)).1.is_empty());
        // The eye rose only 0.4 EV: the darkening is not the model's.
        let mut slow: Vec<f64> = (0..10).map(|t| 0.5 * t as f64 - 1.0).collect();
        for a in slow.iter_mut().skip(5) {
            *a -= 0.1;
        }
        let eye = EyeTrack { level_ev: &input, adaptation_ev: &slow };
        assert_eq!(reversals(&input, &output, Some(eye)).1, vec![5]);
        // An eye that moved against the scene explains nothing.
        let mut back = fast.clone();
        back[5] = back[4] - 0.7;
        let eye = EyeTrack { level_ev: &input, adaptation_ev: &back };
        assert_eq!(reversals(&input, &output, Some(eye)).1, vec![5]);
    }

    #[test]
    fn p95_nearest_rank() {
        let mut v: Vec<f64> = (1..=100).map(|i| i as f64).collect();
        assert_eq!(p95(&mut v), Some(95.0));
        assert_eq!(p95(&mut []), None);
    }
}
