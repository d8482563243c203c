//! Flicker and temporal-coherence metrics of a written PNG sequence
//! (SCIENCE.md §6), for eyetone's output or any other tone mapper's.
//!
//! - **M1** global flicker: `GBF_hf`, the RMS of the mean L* `b(t)` around
//!   its ±0.25 s moving average, and `GBF_jump`, the largest `|b(t) − b(t−1)|`
//!   while the input's log-mean moved < 0.05 EV;
//! - **M2** per-pixel flicker: over pixels whose input is static, the 95th
//!   percentile of the RMS frame-to-frame ΔL*;
//! - **M3** brightness reversals: the fraction of frames where the input key
//!   moves > 0.1 EV, by no less than on the frame before (easing-off frames
//!   are left out: there a lagging eye legitimately catches up), and the
//!   output key moves the other way by > 0.02 EV;
//! - **M4** the largest frame-to-frame tone-curve change at the luminances
//!   present, in display JNDs (needs the run's `--report`).
//!
//! All are computed per shot. The kernels are pure functions over slices so
//! they can be tested on sequences with known answers.

pub mod svg;

use crate::colour::{lstar, srgb_eotf};
use crate::curve::tvi::tvi_cd_m2;
use crate::error::{Error, FrameLabel, Result};
use crate::input::{read_frame, ReadOptions, Sequence};
use crate::report::Report;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Input key change below which a frame counts as "input static" for `GBF_jump`, EV.
pub const JUMP_STATIC_EV: f64 = 0.05;
/// Input key change that makes a frame a candidate for a reversal, EV.
pub const REVERSAL_INPUT_EV: f64 = 0.1;
/// Output key change the other way that makes it a reversal, EV.
pub const REVERSAL_OUTPUT_EV: f64 = 0.02;
/// A pixel is static when its input never changes by more than this (ln units) between frames.
pub const STATIC_PIXEL_LN: f32 = 0.01;
/// Lowest display luminance (relative) entering the output key; about the first 8-bit code.
const KEY_FLOOR: f64 = 1e-4;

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
    /// log2 of the eye's adaptation luminance from the report, if known.
    pub adaptation_ev: Option<f64>,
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
    /// M1: RMS of mean L* around its ±0.25 s moving average, L*.
    pub gbf_hf: f64,
    /// M1: largest mean-L* step while the input was static, L*.
    pub gbf_jump: f64,
    /// Frame of the largest step.
    pub gbf_jump_frame: Option<i64>,
    /// M2: 95th percentile of per-pixel RMS ΔL* over static pixels.
    pub m2: Option<f64>,
    /// Number of pixels M2 was computed over.
    pub m2_pixels: usize,
    /// M3: fraction of frames with a brightness reversal.
    pub m3: f64,
    /// Frames with a reversal.
    pub m3_frames: Vec<i64>,
    /// M4: largest tone-curve step in display JNDs (with a report).
    pub m4: Option<f64>,
    /// Frame of the largest curve step.
    pub m4_frame: Option<i64>,
}

/// The metrics of a whole sequence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlickerReport {
    /// Frames per second used for the moving average.
    pub fps: f64,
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
            gbf_jump: 0.0,
            gbf_jump_frame: None,
            m2: None,
            m2_pixels: 0,
            m3: 0.0,
            m3_frames: vec![],
            m4: None,
            m4_frame: None,
        };
        for s in &self.shots {
            w.gbf_hf = w.gbf_hf.max(s.gbf_hf);
            if s.gbf_jump >= w.gbf_jump {
                w.gbf_jump = s.gbf_jump;
                w.gbf_jump_frame = s.gbf_jump_frame;
            }
            if let Some(m) = s.m2 {
                w.m2 = Some(w.m2.map_or(m, |x: f64| x.max(m)));
                w.m2_pixels += s.m2_pixels;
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

/// M1 `GBF_hf`: RMS of `b` minus its centred moving average over `±half` frames
/// (truncated at the ends).
pub fn gbf_hf(b: &[f64], half: usize) -> f64 {
    if b.len() < 2 {
        return 0.0;
    }
    let n = b.len();
    let mut sum = 0.0;
    for t in 0..n {
        let lo = t.saturating_sub(half);
        let hi = (t + half).min(n - 1);
        let ma = b[lo..=hi].iter().sum::<f64>() / (hi - lo + 1) as f64;
        sum += (b[t] - ma).powi(2);
    }
    (sum / n as f64).sqrt()
}

/// M1 `GBF_jump`: the largest `|b(t) − b(t−1)|` over frames whose input key
/// moved less than [`JUMP_STATIC_EV`] (all frames when the input is unknown),
/// with the index of that frame.
pub fn gbf_jump(b: &[f64], input_ev: Option<&[f64]>) -> (f64, Option<usize>) {
    let mut best = (0.0, None);
    for t in 1..b.len() {
        if let Some(k) = input_ev {
            if (k[t] - k[t - 1]).abs() >= JUMP_STATIC_EV {
                continue;
            }
        }
        let d = (b[t] - b[t - 1]).abs();
        if d > best.0 {
            best = (d, Some(t));
        }
    }
    best
}

/// M3: indices of frames with a brightness reversal, and their fraction of the
/// frames that have a predecessor.
pub fn reversals(input_ev: &[f64], output_ev: &[f64]) -> (f64, Vec<usize>) {
    let mut hits = Vec::new();
    for t in 1..input_ev.len() {
        let din = input_ev[t] - input_ev[t - 1];
        let prev = if t >= 2 { input_ev[t - 1] - input_ev[t - 2] } else { 0.0 };
        let dout = output_ev[t] - output_ev[t - 1];
        let moving = din.abs() > REVERSAL_INPUT_EV;
        let not_easing = din.abs() >= prev.abs() || prev.signum() != din.signum();
        let opposite = dout.signum() == -din.signum() && dout.abs() > REVERSAL_OUTPUT_EV;
        if moving && not_easing && opposite {
            hits.push(t);
        }
    }
    let frac = if input_ev.len() > 1 { hits.len() as f64 / (input_ev.len() - 1) as f64 } else { 0.0 };
    (frac, hits)
}

/// 95th percentile of `v` (nearest rank), `None` when empty.
pub fn p95(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let k = ((v.len() as f64 * 0.95).ceil() as usize).clamp(1, v.len()) - 1;
    Some(v[k])
}

/// A decoded output frame: per-pixel L* and the output key.
struct Decoded {
    lstar: Vec<f32>,
    mean_lstar: f64,
    key_ev: f64,
}

fn decode_png(path: &Path, frame: Option<i64>) -> Result<Decoded> {
    let err = |reason: String| Error::Png { path: path.to_path_buf(), frame: FrameLabel(frame), reason };
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut dec = png::Decoder::new(std::io::BufReader::new(file));
    dec.set_transformations(png::Transformations::EXPAND);
    let mut reader = dec.read_info().map_err(|e| err(e.to_string()))?;
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).map_err(|e| err(e.to_string()))?;
    let ch = info.color_type.samples();
    let sixteen = info.bit_depth == png::BitDepth::Sixteen;
    let n = info.width as usize * info.height as usize;
    let sample = |i: usize| -> f64 {
        if sixteen {
            u16::from_be_bytes([buf[2 * i], buf[2 * i + 1]]) as f64 / 65535.0
        } else {
            buf[i] as f64 / 255.0
        }
    };
    let mut lstars = Vec::with_capacity(n);
    let (mut sum_l, mut sum_ln) = (0.0, 0.0);
    for p in 0..n {
        let y = match ch {
            1 | 2 => srgb_eotf(sample(p * ch)),
            _ => {
                let (r, g, b) =
                    (srgb_eotf(sample(p * ch)), srgb_eotf(sample(p * ch + 1)), srgb_eotf(sample(p * ch + 2)));
                0.2126 * r + 0.7152 * g + 0.0722 * b
            }
        };
        let l = lstar(y);
        lstars.push(l as f32);
        sum_l += l;
        sum_ln += y.max(KEY_FLOOR).log2();
    }
    Ok(Decoded { lstar: lstars, mean_lstar: sum_l / n.max(1) as f64, key_ev: sum_ln / n.max(1) as f64 })
}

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
}

/// Measures a written PNG sequence.
pub fn measure(output: &str, opts: &FlickerOptions) -> Result<FlickerReport> {
    let seq = Sequence::discover_with(output, &["png"])?;
    let fps = opts.fps.or(opts.report.as_ref().map(|r| r.fps)).unwrap_or(24.0);
    let input = match &opts.input {
        Some(i) => Some(Sequence::discover(i, None, true)?),
        None => None,
    };
    if let Some(inp) = &input {
        if inp.frames.len() != seq.frames.len() {
            return Err(Error::Sequence(format!(
                "input has {} frames but the output {}; give the same range",
                inp.frames.len(),
                seq.frames.len()
            )));
        }
    }
    let by_frame = |n: Option<i64>| opts.report.as_ref().and_then(|r| r.frames.iter().find(|f| f.frame == n));
    let mut frames = Vec::with_capacity(seq.frames.len());
    // Per shot accumulators for M2.
    let mut shots: Vec<ShotMetrics> = Vec::new();
    let mut shot_start = 0usize;
    let mut prev_l: Option<Vec<f32>> = None;
    let mut prev_in: Option<Vec<f32>> = None;
    let mut sq: Vec<f64> = Vec::new();
    let mut count = 0usize;
    let mut is_static: Vec<bool> = Vec::new();
    let finish = |frames: &[FrameMeasure],
                  start: usize,
                  end: usize,
                  sq: &[f64],
                  count: usize,
                  st: &[bool],
                  shots: &mut Vec<ShotMetrics>| {
        let f = &frames[start..end];
        let b: Vec<f64> = f.iter().map(|m| m.mean_lstar).collect();
        let out_ev: Vec<f64> = f.iter().map(|m| m.output_key_ev).collect();
        let in_ev: Option<Vec<f64>> = f.iter().map(|m| m.input_key_ev).collect();
        let half = (0.25 * fps).round() as usize;
        let (jump, jt) = gbf_jump(&b, in_ev.as_deref());
        let (m3, hits) = match &in_ev {
            Some(k) => reversals(k, &out_ev),
            None => (0.0, vec![]),
        };
        let mut rms: Vec<f64> = if count > 0 {
            sq.iter().zip(st).filter(|(_, s)| **s).map(|(v, _)| (v / count as f64).sqrt()).collect()
        } else {
            vec![]
        };
        let m2_pixels = rms.len();
        shots.push(ShotMetrics {
            first: f.first().and_then(|m| m.frame),
            last: f.last().and_then(|m| m.frame),
            gbf_hf: gbf_hf(&b, half),
            gbf_jump: jump,
            gbf_jump_frame: jt.and_then(|t| f[t].frame),
            m2: if count > 0 { p95(&mut rms) } else { None },
            m2_pixels,
            m3,
            m3_frames: hits.iter().filter_map(|&t| f[t].frame).collect(),
            m4: None,
            m4_frame: None,
        });
    };
    for (i, sf) in seq.frames.iter().enumerate() {
        let d = decode_png(&sf.path, sf.number)?;
        let rep = by_frame(sf.number);
        let cut = i > 0 && (rep.is_some_and(|r| r.cut) || sf.number.is_some_and(|n| opts.cuts.contains(&n)));
        let mut input_key_ev = rep.map(|r| r.log_mean_cd_m2.max(1e-7).log2());
        let mut in_ln: Option<Vec<f32>> = None;
        if let Some(inp) = &input {
            let f = &inp.frames[i];
            let fr = read_frame(&f.path, f.number, &opts.read)?;
            if fr.width * fr.height != d.lstar.len() {
                return Err(Error::decode(&f.path, f.number, "input and output frames differ in size"));
            }
            let ln: Vec<f32> = fr.lum_cd_m2.iter().map(|&v| v.max(1e-7).ln()).collect();
            let mean = ln.iter().map(|&v| v as f64).sum::<f64>() / ln.len().max(1) as f64;
            input_key_ev = Some(mean / std::f64::consts::LN_2);
            in_ln = Some(ln);
        }
        if cut {
            finish(&frames, shot_start, i, &sq, count, &is_static, &mut shots);
            shot_start = i;
            prev_l = None;
            prev_in = None;
        }
        if prev_l.as_ref().is_some_and(|p| p.len() != d.lstar.len()) {
            return Err(Error::Png {
                path: sf.path.clone(),
                frame: FrameLabel(sf.number),
                reason: "frame size differs from the previous frame".into(),
            });
        }
        match &prev_l {
            None => {
                sq = vec![0.0; d.lstar.len()];
                count = 0;
                is_static = vec![true; d.lstar.len()];
            }
            Some(p) => {
                for ((s, &a), &b) in sq.iter_mut().zip(p).zip(&d.lstar) {
                    *s += ((b - a) as f64).powi(2);
                }
                count += 1;
                if let (Some(pi), Some(ci)) = (&prev_in, &in_ln) {
                    for ((s, &a), &b) in is_static.iter_mut().zip(pi).zip(ci) {
                        if (b - a).abs() > STATIC_PIXEL_LN {
                            *s = false;
                        }
                    }
                }
            }
        }
        prev_l = Some(d.lstar);
        prev_in = in_ln;
        frames.push(FrameMeasure {
            frame: sf.number,
            mean_lstar: d.mean_lstar,
            output_key_ev: d.key_ev,
            input_key_ev,
            adaptation_ev: rep.map(|r| r.adaptation_cd_m2.max(1e-7).log2()),
            cut,
        });
    }
    let n = frames.len();
    finish(&frames, shot_start, n, &sq, count, &is_static, &mut shots);
    // M4 from the report's curves.
    if let Some(r) = &opts.report {
        let ld_max = r.config.display.ld_max_cd_m2;
        let ld_min = r.config.display.ld_min_cd_m2();
        let mut shot = 0usize;
        for w in r.frames.windows(2) {
            if w[1].cut {
                shot += 1;
                continue;
            }
            let (lo, hi) = (w[1].lum_min_cd_m2.max(1e-7) as f64, w[1].lum_max_cd_m2.max(1e-7) as f64);
            let mut worst = 0.0f64;
            for (k, (&a, &b)) in w[0].curve.iter().zip(&w[1].curve).enumerate() {
                let lw = (r.curve_ln_start + k as f64 * r.curve_ln_step).exp();
                if lw < lo || lw > hi {
                    continue;
                }
                let (la, lb) = (a as f64 * ld_max, b as f64 * ld_max);
                let jnd = tvi_cd_m2(la.max(lb).max(ld_min));
                worst = worst.max((lb - la).abs() / jnd);
            }
            if let Some(s) = shots.get_mut(shot) {
                if s.m4.is_none_or(|m| worst > m) {
                    s.m4 = Some(worst);
                    s.m4_frame = w[1].frame;
                }
            }
        }
        for s in shots.iter_mut() {
            if s.m4.is_none() {
                s.m4 = Some(0.0);
            }
        }
    }
    Ok(FlickerReport { fps, shots, frames })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_sequence_scores_zero() {
        let b = vec![50.0; 48];
        assert_eq!(gbf_hf(&b, 6), 0.0);
        assert_eq!(gbf_jump(&b, None).0, 0.0);
        let k = vec![3.0; 48];
        assert_eq!(reversals(&k, &k).0, 0.0);
    }

    #[test]
    fn alternating_sequence_scores_the_formula() {
        // b alternates 40, 60; window ±1 frame.
        let b: Vec<f64> = (0..10).map(|t| if t % 2 == 0 { 40.0 } else { 60.0 }).collect();
        // Interior: 60 against (40+60+40)/3 = 46.67, or 40 against 53.33 → ±40/3;
        // the two ends average two frames (50) → ±10.
        let interior = 40.0 / 3.0;
        let want = ((8.0 * interior * interior + 2.0 * 100.0) / 10.0f64).sqrt();
        assert!((gbf_hf(&b, 1) - want).abs() < 1e-12);
        assert_eq!(gbf_jump(&b, None), (20.0, Some(1)));
        // The same steps while the input moves a whole EV are not jumps.
        let moving: Vec<f64> = (0..10).map(|t| t as f64).collect();
        assert_eq!(gbf_jump(&b, Some(&moving)).0, 0.0);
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
        let (frac, hits) = reversals(&input, &output);
        assert_eq!(hits, vec![5]);
        assert!((frac - 1.0 / 9.0).abs() < 1e-12);
        // Easing off: the input's change shrinks, the eye catches up the other way.
        let ease = [0.0, 1.0, 1.8, 2.4, 2.8];
        let out = [0.0, 0.5, 0.9, 0.8, 0.7];
        assert!(reversals(&ease, &out).1.is_empty());
    }

    #[test]
    fn p95_nearest_rank() {
        let mut v: Vec<f64> = (1..=100).map(|i| i as f64).collect();
        assert_eq!(p95(&mut v), Some(95.0));
        assert_eq!(p95(&mut []), None);
    }
}
