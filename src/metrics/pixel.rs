//! M2, per pixel: the temporal noise of pixels whose input held still, with
//! the pixels near a change of the input left out.

use super::*;

/// Mean of the central 90 % of `v` (5 % trimmed at each end), with
/// `scratch` as working room. The central part by two selections, O(n),
/// not a sort (docs/bench.md, `flicker` on 1080p).
pub(super) fn trimmed_mean(v: &[f32], scratch: &mut Vec<f32>) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    scratch.clear();
    scratch.extend_from_slice(v);
    let s = &mut scratch[..];
    let k = s.len() / 20;
    let mid = if k == 0 {
        s
    } else {
        s.select_nth_unstable_by(k - 1, |a, b| a.total_cmp(b));
        let upper = &mut s[k..];
        let keep = upper.len() - k;
        upper.select_nth_unstable_by(keep, |a, b| a.total_cmp(b));
        &mut upper[..keep]
    };
    mid.iter().map(|&x| x as f64).sum::<f64>() / mid.len().max(1) as f64
}

/// Per-pixel accumulators of one shot for M2.
pub(super) struct PixelFlicker {
    /// The two frames before, as L*.
    pub(super) prev: [Option<Vec<f32>>; 2],
    /// What the run's curve explains of them ([`super::explain`]), if known.
    pub(super) prev_explained: [Option<Vec<f32>>; 2],
    /// Whether the step into each of those frames was static.
    pub(super) prev_steady: [bool; 2],
    /// Per pixel, the sum of squared non-smooth steps.
    pub(super) sum_sq: Vec<f64>,
    /// Steps summed so far (the same for every pixel).
    pub(super) count: usize,
    /// The step that added most over the pixels not yet moved: its frame
    /// index in the shot and what it added.
    pub(super) worst: (usize, f64),
    /// Frames pushed so far.
    pub(super) frames: usize,
    /// Per pixel, whether its input moved by more than [`STATIC_PIXEL_LN`]
    /// on some static step. A pixel is static when none within `reach_px`
    /// did: the union is widened once, at the end ([`near_any`]).
    pub(super) moved: Vec<bool>,
    /// Pixels per row.
    pub(super) width: usize,
    /// [`STATIC_REACH_CELLS`] in pixels.
    pub(super) reach_px: usize,
}

impl PixelFlicker {
    /// Accumulators for `n` pixels, `width` a row, whose static pixels keep
    /// `reach_px` away from any input change.
    pub(super) fn new(n: usize, width: usize, reach_px: usize) -> PixelFlicker {
        PixelFlicker {
            prev: [None, None],
            prev_explained: [None, None],
            prev_steady: [false, false],
            sum_sq: vec![0.0; n],
            count: 0,
            worst: (0, 0.0),
            frames: 0,
            moved: vec![false; n],
            width,
            reach_px,
        }
    }

    /// Takes the next frame's L*, what the run's curve explains of it (if
    /// known) and whether the step into it was static; gives back the
    /// buffers of the frame it no longer needs.
    pub(super) fn push(
        &mut self,
        lstar: Vec<f32>,
        explained: Option<Vec<f32>>,
        steady: bool,
    ) -> Vec<Vec<f32>> {
        if let [Some(p2), Some(p1)] = &self.prev {
            if steady && self.prev_steady[1] {
                let mut added = 0.0;
                // Each step less the step the curve explains, where it is
                // known for all three frames.
                let ex = match (&self.prev_explained, &explained) {
                    ([Some(e2), Some(e1)], Some(e0)) => Some((e2, e1, e0)),
                    _ => None,
                };
                for (i, ((((s, &a), &m), &c), &moved)) in
                    self.sum_sq.iter_mut().zip(p2).zip(p1).zip(&lstar).zip(&self.moved).enumerate()
                {
                    // A pixel held at the display's white for two frames has
                    // no level to judge its first step out by: its light was
                    // over the peak, clipped (gamut mapping keeps such pixels
                    // white where clipping per channel let them sag), so that
                    // step is not read as flicker.
                    if a >= WHITE_LSTAR && m >= WHITE_LSTAR {
                        continue;
                    }
                    let (da, dc) = match ex {
                        Some((e2, e1, e0)) => {
                            let dead = super::explain::dead_band;
                            (dead((m - a) - (e1[i] - e2[i])), dead((c - m) - (e0[i] - e1[i])))
                        }
                        None => (m - a, c - m),
                    };
                    let d = non_smooth_step(da as f64, dc as f64).powi(2);
                    *s += d;
                    added += if moved { 0.0 } else { d };
                }
                self.count += 1;
                if added > self.worst.1 {
                    // The step that reads the frame after is the one into it.
                    self.worst = (self.frames, added);
                }
            }
        }
        self.frames += 1;
        let done = [self.prev[0].take(), self.prev_explained[0].take()];
        self.prev = [self.prev[1].take(), Some(lstar)];
        self.prev_explained = [self.prev_explained[1].take(), explained];
        self.prev_steady = [self.prev_steady[1], steady];
        done.into_iter().flatten().collect()
    }

    /// The index in the shot of the frame whose step added most, if any did.
    pub(super) fn worst_frame(&self) -> Option<usize> {
        (self.worst.1 > 0.0).then_some(self.worst.0)
    }

    /// Marks the pixels whose input moved on a static step.
    pub(super) fn input_step(&mut self, prev: &[f32], cur: &[f32]) {
        for ((m, &a), &b) in self.moved.iter_mut().zip(prev).zip(cur) {
            *m |= (b - a).abs() > STATIC_PIXEL_LN;
        }
    }

    /// M2 and the number of pixels it covers (`gated`: only static pixels).
    pub(super) fn finish(&self, gated: bool) -> (Option<f64>, usize) {
        if self.count == 0 {
            return (None, 0);
        }
        let n = self.count as f64;
        let near = if gated { near_any(&self.moved, self.width, self.reach_px) } else { Vec::new() };
        let mut rms: Vec<f64> = self
            .sum_sq
            .iter()
            .enumerate()
            .filter(|&(i, _)| !gated || !near[i])
            .map(|(_, v)| (v / n).sqrt())
            .collect();
        let len = rms.len();
        (p95(&mut rms), len)
    }
}

/// Whether any of `mask` (rows of `width`) is set within `reach` pixels of
/// each pixel, on both axes (a square of side `2 reach + 1`, cut at the
/// edges): running counts along each row, then down the columns a whole
/// row at a time (so memory is read in order), so any reach costs the same.
pub fn near_any(mask: &[bool], width: usize, reach: usize) -> Vec<bool> {
    if reach == 0 || width == 0 {
        return mask.to_vec();
    }
    let height = mask.len() / width;
    // Along each row: how many set within `reach` of each column.
    let mut across = vec![0u32; mask.len()];
    for (src, dst) in mask.chunks_exact(width).zip(across.chunks_exact_mut(width)) {
        let mut count: u32 = src[..reach.min(width)].iter().map(|&m| m as u32).sum();
        for x in 0..width {
            if x + reach < width {
                count += src[x + reach] as u32;
            }
            if x > reach {
                count -= src[x - reach - 1] as u32;
            }
            dst[x] = count;
        }
    }
    // Down the columns: the rows within `reach` of each row, summed.
    let row = |y: usize| &across[y * width..(y + 1) * width];
    let mut count = vec![0u32; width];
    for y in 0..reach.min(height) {
        count.iter_mut().zip(row(y)).for_each(|(c, &a)| *c += a);
    }
    let mut out = vec![false; mask.len()];
    for (y, dst) in out.chunks_exact_mut(width).enumerate() {
        if y + reach < height {
            count.iter_mut().zip(row(y + reach)).for_each(|(c, &a)| *c += a);
        }
        if y > reach {
            count.iter_mut().zip(row(y - reach - 1)).for_each(|(c, &a)| *c -= a);
        }
        dst.iter_mut().zip(&count).for_each(|(d, &c)| *d = c > 0);
    }
    out
}

/// [`STATIC_REACH_CELLS`] in pixels for frames of `width × height` seen over
/// `fov_deg` (the larger side of a foveal cell, [`crate::view::View`]).
pub(super) fn static_reach_px(width: usize, height: usize, fov_deg: f64) -> usize {
    let view = crate::view::View::new(width, height, fov_deg);
    let cell = (width as f64 / view.cells_x as f64).max(height as f64 / view.cells_y as f64);
    (STATIC_REACH_CELLS * cell).ceil() as usize
}
