//! M4: the run's own tone curves, read from its report, against what its
//! eye explains (docs/science.md §6).

use super::*;

/// M4 from the report's curves: per shot, the largest [`turn_back`] in
/// time of the display value (clipped to [0, 1], in cd/m² of the display)
/// over the luminances the frame holds, in display JNDs, on static input.
pub(super) fn curve_jitter(r: &Report, cuts: &[i64], shots: &mut [ShotMetrics]) {
    let ld_max = r.config.display.ld_max_cd_m2;
    let ld_min = r.config.display.ld_min_cd_m2();
    let starts = |f: &crate::report::FrameReport| f.cut || f.frame.is_some_and(|n| cuts.contains(&n));
    let still = |a: &crate::report::FrameReport, b: &crate::report::FrameReport| {
        (b.target_cd_m2.max(1e-7) / a.target_cd_m2.max(1e-7)).log2().abs() < JUMP_STATIC_EV
    };
    // The shot of each frame: how many shots started after the first frame.
    let shot_of: Vec<usize> = r
        .frames
        .iter()
        .enumerate()
        .scan(0usize, |n, (k, f)| {
            *n += (k > 0 && starts(f)) as usize;
            Some(*n)
        })
        .collect();
    for (k, w) in r.frames.windows(3).enumerate() {
        if starts(&w[1]) || starts(&w[2]) || !(still(&w[0], &w[1]) && still(&w[1], &w[2])) {
            continue;
        }
        let shot = shot_of[k];
        let (lo, hi) = (w[1].lum_min_cd_m2.max(1e-7) as f64, w[1].lum_max_cd_m2.max(1e-7) as f64);
        let mut worst = 0.0f64;
        for (j, ((&a, &b), &c)) in w[0].curve.iter().zip(&w[1].curve).zip(&w[2].curve).enumerate() {
            let lw = (r.curve_ln_start + j as f64 * r.curve_ln_step).exp();
            if lw < lo || lw > hi {
                continue;
            }
            let v = |x: f32| (x as f64).clamp(0.0, 1.0) * ld_max;
            let (la, lb, lc) = (v(a), v(b), v(c));
            let jnd = tvi_cd_m2(lb.max(ld_min));
            worst = worst.max(turn_back(lb - la, lc - lb) / jnd);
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
