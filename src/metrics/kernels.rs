//! The flicker metrics over a shot's per-frame values: GBF_hf and GBF_jump
//! (global brightness against a smooth trend), M3 (reversals) and their
//! helpers. Pure functions of the series, so they are tested on their own.

use super::*;

/// Whether each frame's input is static: its key moved less than
/// [`JUMP_STATIC_EV`] from the frame before (the first frame has no step
/// and counts as static). All static when the input is unknown.
pub fn static_steps(input_ev: Option<&[f64]>, n: usize) -> Vec<bool> {
    match input_ev {
        Some(k) => (0..n).map(|t| t == 0 || (k[t] - k[t - 1]).abs() < JUMP_STATIC_EV).collect(),
        None => vec![true; n],
    }
}

/// The residual at `t` of a least-squares quadratic through `b[lo..=hi]`.
pub(super) fn quadratic_residual(b: &[f64], lo: usize, hi: usize, t: usize) -> f64 {
    // Centred abscissae keep the normal equations well conditioned.
    let c = t as f64;
    let (mut s, mut m) = ([0.0f64; 5], [0.0f64; 3]);
    for (i, &v) in b.iter().enumerate().take(hi + 1).skip(lo) {
        let x = i as f64 - c;
        let mut p = 1.0;
        for (k, sk) in s.iter_mut().enumerate() {
            *sk += p;
            if k < 3 {
                m[k] += p * v;
            }
            p *= x;
        }
    }
    // Solve [s0 s1 s2; s1 s2 s3; s2 s3 s4] a = m for a0 (the fit at t).
    let det3 = |a: [[f64; 3]; 3]| {
        a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
            + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])
    };
    let mat = [[s[0], s[1], s[2]], [s[1], s[2], s[3]], [s[2], s[3], s[4]]];
    let d = det3(mat);
    if d.abs() < 1e-12 {
        let mean = b[lo..=hi].iter().sum::<f64>() / (hi - lo + 1) as f64;
        return b[t] - mean;
    }
    let a0 = det3([[m[0], s[1], s[2]], [m[1], s[2], s[3]], [m[2], s[3], s[4]]]) / d;
    b[t] - a0
}

/// M1 `GBF_hf`: RMS of `b` minus its local quadratic fit over `±half`
/// frames, over the frames whose whole window is static (`steady[t]`: the
/// step into frame `t` was static), with the index of the largest residual.
/// 0 when no window is.
pub fn gbf_hf(b: &[f64], steady: &[bool], half: usize) -> (f64, Option<usize>) {
    let n = b.len();
    let (mut sum, mut count, mut worst) = (0.0, 0usize, (0.0f64, None));
    for t in 0..n {
        let (lo, hi) = (t.saturating_sub(half), (t + half).min(n - 1));
        if hi - lo < 3 || !steady[lo + 1..=hi].iter().all(|&s| s) {
            continue;
        }
        let r = quadratic_residual(b, lo, hi, t);
        if r.abs() > worst.0 {
            worst = (r.abs(), Some(t));
        }
        sum += r.powi(2);
        count += 1;
    }
    if count > 0 {
        ((sum / count as f64).sqrt(), worst.1)
    } else {
        (0.0, None)
    }
}

/// The non-smooth part of the step `next` that follows the step `prev`.
/// A change that turns back reads the smaller of the two steps (an
/// oscillation's size); one that goes on in the same direction reads what
/// it has more than doubled its speed by, so a step from rest of `h` reads
/// `h`, while an adaptation settling or smoothly changing speed (a kink of
/// the threshold curve, a luminance entering the display's range) reads
/// nothing. ±h on alternate frames reads `2h`.
#[inline]
pub fn non_smooth_step(prev: f64, next: f64) -> f64 {
    if prev * next < 0.0 {
        prev.abs().min(next.abs())
    } else {
        (next.abs() - 2.0 * prev.abs()).max(0.0)
    }
}

/// The part of the step `next` that undoes the step `prev`: the smaller of
/// the two where they go opposite ways, else 0. M4 counts only this: the
/// tone curve follows a fast model (Pattanaik's cones settle in 0.3 s) at
/// speeds that change severalfold from frame to frame where a luminance
/// leaves the display's white or a bin meets its ceiling, but a curve that
/// follows the eye does not go back and forth.
#[inline]
pub fn turn_back(prev: f64, next: f64) -> f64 {
    if prev * next < 0.0 {
        prev.abs().min(next.abs())
    } else {
        0.0
    }
}

/// M1 `GBF_jump`: the largest [`non_smooth_step`] of `b` over frames whose
/// steps in and out are static, with the index of that frame (the one the
/// step leads into).
pub fn gbf_jump(b: &[f64], steady: &[bool]) -> (f64, Option<usize>) {
    let mut best = (0.0, None);
    for t in 1..b.len().saturating_sub(1) {
        if !(steady[t] && steady[t + 1]) {
            continue;
        }
        let d = non_smooth_step(b[t] - b[t - 1], b[t + 1] - b[t]);
        if d > best.0 {
            best = (d, Some(t + 1));
        }
    }
    best
}

/// The eye's state beside the input, for M3: per frame, log2 of the level
/// the eye steps toward and of its adaptation (both from a run's report).
#[derive(Debug, Clone, Copy)]
pub struct EyeTrack<'a> {
    /// log2 of the input's robust level, cd/m².
    pub level_ev: &'a [f64],
    /// log2 of the model's adaptation luminance, cd/m².
    pub adaptation_ev: &'a [f64],
}

/// M3: indices of frames with a brightness reversal, and their fraction of the
/// frames that have a predecessor. With the eye's track, a frame where the
/// adaptation moved the input's way by more than the input's level did is
/// left out too: the eye caught up on the scene (Krawczyk's τ shortens as the
/// light rises, Pattanaik's slower rods hand over to the cones), so the
/// frame is darker relative to the scene for the model's reason, smoothly.
pub fn reversals(input_ev: &[f64], output_ev: &[f64], eye: Option<EyeTrack>) -> (f64, Vec<usize>) {
    let mut hits = Vec::new();
    for t in 1..input_ev.len() {
        let din = input_ev[t] - input_ev[t - 1];
        let prev = if t >= 2 { input_ev[t - 1] - input_ev[t - 2] } else { 0.0 };
        let dout = output_ev[t] - output_ev[t - 1];
        let moving = din.abs() > REVERSAL_INPUT_EV;
        let not_easing = din.abs() >= prev.abs() || prev.signum() != din.signum();
        let opposite = dout.signum() == -din.signum() && dout.abs() > REVERSAL_OUTPUT_EV;
        let caught_up = eye.is_some_and(|e| {
            let dlevel = e.level_ev[t] - e.level_ev[t - 1];
            let da = e.adaptation_ev[t] - e.adaptation_ev[t - 1];
            da.signum() == din.signum() && da.abs() > dlevel.abs() && dlevel.signum() == din.signum()
        });
        if moving && not_easing && opposite && !caught_up {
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
