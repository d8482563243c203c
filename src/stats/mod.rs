//! Per-frame statistics: the foveal adaptation image, the log-luminance
//! histogram on the global grid (foveal cells plus fixed full-resolution
//! samples, 50 % / 50 % as in pcond), log-means and sanitisation counts.
//!
//! A [`FrameStats`] is all the temporal stage ever sees of a frame
//! (docs/architecture.md), so it is deterministic for a given frame and
//! options and serialisable (`eyetone analyze`).

pub mod fovea;
pub mod histogram;
pub mod structure;

use crate::grid::{LUM_MAX_CD_M2, LUM_MIN_CD_M2};
use crate::input::{BadPixels, Frame};
use crate::simd::{dot_f64, min_max, sum_f64};
use crate::view::View;
use fovea::SamplePattern;
use histogram::LogHistogram;
use serde::{Deserialize, Serialize};
use structure::Structure;

/// One part of a frame's histogram with its exact range and log sum.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct HistPart {
    /// Weights on the global grid.
    pub hist: LogHistogram,
    /// Smallest `ln L` of the samples that entered (≥ ln 1e-7), `None` if empty.
    pub ln_min: Option<f64>,
    /// Largest `ln L` (≤ ln 1e7).
    pub ln_max: Option<f64>,
    /// `Σ w ln L`.
    pub sum_w_ln: f64,
    /// `Σ w`.
    pub sum_w: f64,
}

impl HistPart {
    /// The part of unit-weight samples `lum_cd_m2` (for example a foveal
    /// image as veiling glare leaves it).
    pub fn of_unit_samples(lum_cd_m2: impl IntoIterator<Item = f64>) -> HistPart {
        let mut part = HistPart::default();
        for l in lum_cd_m2 {
            part.add(l, 1.0);
        }
        part
    }

    fn add(&mut self, lum_cd_m2: f64, w: f64) {
        // Below the visible range a sample is black and is left out (pcond).
        if !(lum_cd_m2 >= LUM_MIN_CD_M2) {
            return;
        }
        let l = lum_cd_m2.min(LUM_MAX_CD_M2).ln();
        self.hist.add(l, w);
        self.ln_min = Some(self.ln_min.map_or(l, |m| m.min(l)));
        self.ln_max = Some(self.ln_max.map_or(l, |m| m.max(l)));
        self.sum_w_ln += w * l;
        self.sum_w += w;
    }
}

/// What the temporal stage knows of one frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameStats {
    /// Frame number.
    pub number: Option<i64>,
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Foveal image: mean luminance per 1° cell, cd/m², row-major.
    pub fovea_cd_m2: Vec<f32>,
    /// Where each cell's light lies in it, for glare's veil source
    /// ([`fovea::veil_source`]): the centroid's offset from the cell's
    /// centre across and down, in steps of 1/254 of the cell's width and
    /// height (±½ at ±127), two a cell, row-major. Empty in statistics
    /// made without it (the veil then comes from the cells' centres).
    #[serde(default, with = "structure::hex")]
    pub fovea_offsets: Vec<i8>,
    /// Histogram part of the foveal cells, unveiled.
    pub fovea: HistPart,
    /// Histogram part of the full-resolution samples (never veiled, as in pcond).
    pub samples: HistPart,
    /// Geometric mean of the foveal cells (floored at 1e-7), cd/m².
    pub fovea_log_mean_cd_m2: f64,
    /// Smallest pixel luminance, cd/m².
    pub lum_min_cd_m2: f32,
    /// Largest pixel luminance, cd/m².
    pub lum_max_cd_m2: f32,
    /// Pixels sanitised to 0 on input.
    pub bad: BadPixels,
    /// High-pass log luminance on a grid finer than the cells, for cut detection.
    #[serde(default)]
    pub structure: Structure,
    /// Scotopic over photopic luminance of the frame (geometric mean over
    /// the histogram's samples; 1 for grey): what drives the rods.
    #[serde(default = "one")]
    pub scotopic_ratio: f64,
    /// XXH3-64 of the frame's file ([`Frame::content_hash`]), so a plan can
    /// tell its input apart from a changed one.
    #[serde(default)]
    pub content_hash: u64,
}

fn one() -> f64 {
    1.0
}

/// Precomputed, per-view state for analysing the frames of one sequence.
#[derive(Debug, Clone)]
pub struct Analyser {
    /// The view.
    pub view: View,
    samples: SamplePattern,
    /// The structure grid: blocks per cell across and down (2 where the
    /// frame has the pixels, else 1), so a cell is a union of blocks.
    fine: (usize, usize),
    /// Column edges of the structure grid's blocks, `nx + 1` of them.
    col_edges: Vec<usize>,
    /// Row edges of the structure grid's blocks, `ny + 1` of them.
    row_edges: Vec<usize>,
    /// Each column's centre, `x + ½` pixels: the weights of a row's first
    /// moment.
    col_centres: Vec<f32>,
}

impl FrameStats {
    /// Whether the frame holds no light but sanitised pixels (NaN,
    /// infinite or negative, read as 0): a failed render, nothing to adapt
    /// to. A frame that is black and has no bad pixel is darkness.
    pub fn has_no_valid_samples(&self) -> bool {
        let bad = self.bad.nan + self.bad.inf + self.bad.negative;
        bad > 0 && self.lum_max_cd_m2 <= 0.0
    }

    /// A frame's identity (number, size, sanitised pixels, content hash)
    /// with no statistics, for a stage whose plans were made from the
    /// frame's statistics elsewhere (the farm's `render`).
    pub fn unmeasured(frame: &Frame) -> FrameStats {
        FrameStats {
            number: frame.number,
            width: frame.width,
            height: frame.height,
            fovea_cd_m2: Vec::new(),
            fovea_offsets: Vec::new(),
            fovea: HistPart::default(),
            samples: HistPart::default(),
            fovea_log_mean_cd_m2: 0.0,
            lum_min_cd_m2: 0.0,
            lum_max_cd_m2: 0.0,
            bad: frame.bad,
            structure: Structure::default(),
            scotopic_ratio: 1.0,
            content_hash: frame.content_hash,
        }
    }
}

impl Analyser {
    /// An analyser for `width × height` frames with horizontal field
    /// `fov_x_deg`.
    pub fn new(width: usize, height: usize, fov_x_deg: f64) -> Analyser {
        let view = View::new(width, height, fov_x_deg);
        let k = |cells: usize, px: usize| if 2 * cells <= px { 2 } else { 1 };
        let fine = (k(view.cells_x, width), k(view.cells_y, height));
        // Block edges at ceil(b · W / n), as the cells' (View::cell_cols):
        // with n twice the cells, every other edge is a cell edge.
        let edges = |n: usize, px: usize| (0..=n).map(|b| (b * px).div_ceil(n.max(1))).collect::<Vec<_>>();
        Analyser {
            samples: SamplePattern::new(&view),
            col_edges: edges(fine.0 * view.cells_x, width),
            row_edges: edges(fine.1 * view.cells_y, height),
            col_centres: (0..width).map(|x| x as f32 + 0.5).collect(),
            fine,
            view,
        }
    }

    /// Statistics of one frame (which must match the analyser's size), from
    /// its luminance plane.
    pub fn analyse(&self, frame: &Frame) -> FrameStats {
        let w = self.view.width;
        let mut rows = self.rows();
        let planes = frame.rgb.iter().all(|p| p.len() == frame.lum_cd_m2.len());
        for (y, row) in frame.lum_cd_m2.chunks_exact(w.max(1)).enumerate() {
            let at = y * w..(y + 1) * w;
            let rgb =
                planes.then(|| [&frame.rgb[0][at.clone()], &frame.rgb[1][at.clone()], &frame.rgb[2][at]]);
            rows.row(y, row, rgb);
        }
        rows.finish(frame)
    }

    /// An accumulator of a frame's statistics that takes its luminance a row
    /// at a time, in order, as a decoder produces it
    /// ([`crate::input::decode_frame_streamed`]): the luminance plane then
    /// never has to exist (8 MB a 1080p frame written and read back).
    pub fn rows(&self) -> RowStats<'_> {
        RowStats {
            analyser: self,
            blocks: vec![0.0; self.view.cells() * self.fine.0 * self.fine.1],
            moments: vec![[0.0; 2]; self.view.cells()],
            block_row: 0,
            values: vec![0.0; self.samples.index.len()],
            sample_rgb: vec![[0.0; 3]; self.samples.index.len()],
            rgb_rows: true,
            next_sample: 0,
            next_row: 0,
            lo: f32::INFINITY,
            hi: 0.0,
        }
    }

    /// Statistics from the foveal image `fov`, the structure grid and the
    /// accumulated parts.
    fn stats_from(
        &self,
        fov: Vec<f32>,
        structure: Structure,
        (values, sample_rgb): (&[f32], Option<&[[f32; 3]]>),
        (lum_min, lum_max): (f32, f32),
        frame: &Frame,
    ) -> FrameStats {
        let mut fovea = HistPart::default();
        let mut sum_ln = 0.0f64;
        for &l in &fov {
            fovea.add(l as f64, 1.0);
            sum_ln += (l as f64).max(LUM_MIN_CD_M2).ln();
        }
        let mut samples = HistPart::default();
        for (&v, &w) in values.iter().zip(&self.samples.weight) {
            samples.add(v as f64, w);
        }
        let scotopic_ratio = self.scotopic_ratio(values, sample_rgb, frame);
        FrameStats {
            number: frame.number,
            width: frame.width,
            height: frame.height,
            fovea_log_mean_cd_m2: (sum_ln / fov.len().max(1) as f64).exp(),
            fovea_cd_m2: fov,
            fovea_offsets: Vec::new(),
            fovea,
            samples,
            lum_min_cd_m2: if lum_min.is_finite() { lum_min } else { 0.0 },
            lum_max_cd_m2: lum_max,
            bad: frame.bad,
            structure,
            scotopic_ratio,
            content_hash: frame.content_hash,
        }
    }

    /// `exp(mean ln(Ys/Y))` over the samples with light, weighted as in the
    /// histogram, with `Ys` the normalised scotopic luminance (grey: Ys = Y),
    /// clamped to [1e-3, 1e3]; 1 without samples or planes. The samples'
    /// RGB as the rows gave them (`sample_rgb`), else from the planes: the
    /// same values, but read from a frame's planes at random they were a
    /// cache miss each (docs/bench.md).
    fn scotopic_ratio(&self, values: &[f32], sample_rgb: Option<&[[f32; 3]]>, frame: &Frame) -> f64 {
        let n = frame.width * frame.height;
        if frame.rgb.iter().any(|p| p.len() != n) {
            return 1.0;
        }
        let w = frame.scotopic_weights;
        let (mut sw, mut swl) = (0.0f64, 0.0f64);
        for (k, ((&y, &i), &wt)) in
            values.iter().zip(&self.samples.index).zip(&self.samples.weight).enumerate()
        {
            let i = i as usize;
            let [r, g, b] = match sample_rgb {
                Some(s) => s[k],
                None => [frame.rgb[0][i], frame.rgb[1][i], frame.rgb[2][i]],
            };
            let ys = w[0] * r + w[1] * g + w[2] * b;
            if (y as f64) >= LUM_MIN_CD_M2 && ys > 0.0 {
                sw += wt;
                swl += wt * (ys as f64 / y as f64).ln();
            }
        }
        if sw > 0.0 {
            (swl / sw).exp().clamp(1e-3, 1e3)
        } else {
            1.0
        }
    }
}

/// A frame's statistics taken row by row ([`Analyser::rows`]); the same
/// values as [`Analyser::analyse`], which is built on it: each cell sums
/// its rows in order, and the samples are added in the pattern's order.
#[derive(Debug)]
pub struct RowStats<'a> {
    analyser: &'a Analyser,
    /// Per block of the structure grid, the sum of its pixels so far.
    blocks: Vec<f64>,
    /// Per foveal cell, `Σ L·x` and `Σ L·y` of its pixels so far (pixel
    /// centres), for where its light lies.
    moments: Vec<[f64; 2]>,
    /// The structure grid's block row of the next pixel row.
    block_row: usize,
    /// Each histogram sample's luminance, in the pattern's order.
    values: Vec<f32>,
    /// Each sample's RGB, when every row came with its RGB (`rgb_rows`).
    sample_rgb: Vec<[f32; 3]>,
    rgb_rows: bool,
    /// The next sample of [`SamplePattern::by_index`] to take.
    next_sample: usize,
    next_row: usize,
    lo: f32,
    hi: f32,
}

impl RowStats<'_> {
    /// Takes luminance row `y` (cd/m², finite and ≥ 0) and, if the frame
    /// has them, the same row of its Rec.709 planes; rows come in order.
    /// A row out of order or of another width than the view's is ignored (a
    /// frame of the wrong size, which its caller rejects: see [`RowStats::complete`]).
    pub fn row(&mut self, y: usize, lum: &[f32], rgb: Option<[&[f32]; 3]>) {
        let view = &self.analyser.view;
        let w = view.width;
        if y != self.next_row || lum.len() != w || y >= view.height {
            self.next_row = usize::MAX;
            return;
        }
        self.next_row = y + 1;
        let an = self.analyser;
        while an.row_edges[self.block_row + 1] <= y {
            self.block_row += 1;
        }
        let nx = an.col_edges.len() - 1;
        let blocks = &mut self.blocks[self.block_row * nx..][..nx];
        let cells_x = an.view.cells_x;
        let moments = &mut self.moments[self.block_row / an.fine.1 * cells_x..][..cells_x];
        let centre_y = y as f64 + 0.5;
        for (b, (sum, x)) in blocks.iter_mut().zip(an.col_edges.windows(2)).enumerate() {
            let s = sum_f64(&lum[x[0]..x[1]]);
            *sum += s;
            let m = &mut moments[b / an.fine.0];
            m[0] += dot_f64(&lum[x[0]..x[1]], &an.col_centres[x[0]..x[1]]);
            m[1] += s * centre_y;
        }
        let pattern = &self.analyser.samples;
        let row_start = (y * w) as u32;
        let rgb = rgb.filter(|c| c.iter().all(|p| p.len() == w));
        self.rgb_rows &= rgb.is_some();
        while let Some(&(i, k)) = pattern.by_index.get(self.next_sample) {
            if i >= row_start + w as u32 {
                break;
            }
            let x = (i - row_start) as usize;
            self.values[k as usize] = lum[x];
            if let Some([r, g, b]) = rgb {
                self.sample_rgb[k as usize] = [r[x], g[x], b[x]];
            }
            self.next_sample += 1;
        }
        let (lo, hi) = min_max(lum);
        (self.lo, self.hi) = (self.lo.min(lo), self.hi.max(hi));
    }

    /// Whether every row of the view has been taken, in order.
    pub fn complete(&self) -> bool {
        self.next_row == self.analyser.view.height
    }

    /// The statistics of `frame`, whose every row should have been taken
    /// ([`RowStats::complete`]; rows not taken count as black). Its number,
    /// size and sanitised-pixel counts come from `frame`.
    pub fn finish(self, frame: &Frame) -> FrameStats {
        debug_assert!(self.complete(), "every row of the view taken");
        let an = self.analyser;
        let view = &an.view;
        let ((kx, ky), nx, ny) = (an.fine, an.col_edges.len() - 1, an.row_edges.len() - 1);
        let area = |x: usize, y: usize| {
            ((an.col_edges[x + 1] - an.col_edges[x]) * (an.row_edges[y + 1] - an.row_edges[y])).max(1) as f64
        };
        let means: Vec<f64> = (0..nx * ny).map(|i| self.blocks[i] / area(i % nx, i / nx)).collect();
        // Each cell's sum: its blocks', the rows of each added in order.
        let sums: Vec<f64> = (0..view.cells())
            .map(|i| {
                let (cx, cy) = (i % view.cells_x, i / view.cells_x);
                let mut sum = 0.0;
                for by in ky * cy..ky * cy + ky {
                    for bx in kx * cx..kx * cx + kx {
                        sum += self.blocks[by * nx + bx];
                    }
                }
                sum
            })
            .collect();
        let fov = fovea::cell_means(view, &sums);
        let structure = Structure::from_block_means(nx, ny, &means);
        let sample_rgb = self.rgb_rows.then_some(&self.sample_rgb[..]);
        let offsets = fovea::centroid_offsets(view, &sums, &self.moments);
        let mut stats = an.stats_from(fov, structure, (&self.values, sample_rgb), (self.lo, self.hi), frame);
        stats.fovea_offsets = offsets;
        stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reference foveal image: each cell the mean of the pixels of the
    /// whole plane `lum` it contains, summed row by row.
    fn foveal_image(lum: &[f32], view: &View) -> Vec<f32> {
        (0..view.cells())
            .map(|i| {
                let ((x0, x1), (y0, y1)) =
                    (view.cell_cols(i % view.cells_x), view.cell_rows(i / view.cells_x));
                let mut sum = 0.0f64;
                for y in y0..y1 {
                    sum += sum_f64(&lum[y * view.width + x0..y * view.width + x1]);
                }
                (sum / ((x1 - x0) * (y1 - y0)).max(1) as f64) as f32
            })
            .collect()
    }

    #[test]
    fn rows_give_the_whole_plane_statistics() {
        // The reference: the foveal image box-filtered from the whole plane
        // and the samples read off it in the pattern's order.
        for (w, h, fov_deg) in [(320usize, 180usize, 40.0), (97, 61, 30.0), (8, 3, 60.0), (1, 5, 10.0)] {
            let lum: Vec<f32> =
                (0..w * h).map(|i| ((i * 7919) % 1009) as f32 * 0.37 + (i % 3) as f32 * 1e3).collect();
            let frame = Frame::from_rgb(
                None,
                "t".into(),
                w,
                h,
                // Coloured, so each sample's scotopic luminance depends on
                // which pixel's RGB it took.
                [lum.clone(), lum.iter().map(|v| v * 0.5).collect(), lum.iter().map(|v| v * 0.25).collect()],
                &crate::colour::Chromaticities::REC709,
                1.0,
            );
            let an = Analyser::new(w, h, fov_deg);
            let stats = an.analyse(&frame);
            let fov = foveal_image(&frame.lum_cd_m2, &an.view);
            // The cells are sums of the structure grid's blocks: the same
            // pixels added in another order.
            for (a, b) in stats.fovea_cd_m2.iter().zip(&fov) {
                assert!((a - b).abs() <= 1e-6 * b.abs().max(1e-3), "{w}x{h}: {a} vs {b}");
            }
            let (nx, ny) = (an.col_edges.len() - 1, an.row_edges.len() - 1);
            let means: Vec<f64> = (0..nx * ny)
                .map(|i| {
                    let (x0, x1) = (an.col_edges[i % nx], an.col_edges[i % nx + 1]);
                    let (y0, y1) = (an.row_edges[i / nx], an.row_edges[i / nx + 1]);
                    let mut s = 0.0f64;
                    for y in y0..y1 {
                        s += sum_f64(&frame.lum_cd_m2[y * w + x0..y * w + x1]);
                    }
                    s / ((x1 - x0) * (y1 - y0)) as f64
                })
                .collect();
            let structure = Structure::from_block_means(nx, ny, &means);
            let values: Vec<f32> = an.samples.index.iter().map(|&i| frame.lum_cd_m2[i as usize]).collect();
            let mut want = an.stats_from(
                stats.fovea_cd_m2.clone(),
                structure,
                (&values, None),
                min_max(&frame.lum_cd_m2),
                &frame,
            );
            // The veil source from each cell's sum and first moments over
            // the whole plane.
            let view = &an.view;
            let (sums, moments): (Vec<f64>, Vec<[f64; 2]>) = (0..view.cells())
                .map(|i| {
                    let ((x0, x1), (y0, y1)) =
                        (view.cell_cols(i % view.cells_x), view.cell_rows(i / view.cells_x));
                    let (mut s, mut mx, mut my) = (0.0f64, 0.0f64, 0.0f64);
                    for y in y0..y1 {
                        for x in x0..x1 {
                            let l = frame.lum_cd_m2[y * w + x] as f64;
                            (s, mx, my) = (s + l, mx + l * (x as f64 + 0.5), my + l * (y as f64 + 0.5));
                        }
                    }
                    (s, [mx, my])
                })
                .unzip();
            let offsets = fovea::centroid_offsets(view, &sums, &moments);
            assert_eq!(stats.fovea_offsets.len(), offsets.len());
            for (a, b) in stats.fovea_offsets.iter().zip(&offsets) {
                assert!((*a as i32 - *b as i32).abs() <= 1, "{w}x{h}: centroid offset {a} vs {b}");
            }
            // (Cells of one pixel, as 8 × 3 at 60° has, have no offset.)
            assert!(w < 97 || offsets.iter().any(|&o| o != 0), "{w}x{h}: the cells' light is uneven");
            want.fovea_offsets = stats.fovea_offsets.clone();
            assert_eq!(stats, want, "{w}x{h}");
        }
    }

    #[test]
    fn min_max_over_lanes_and_tail() {
        assert_eq!(min_max(&[]), (f32::INFINITY, 0.0));
        // The extremes in a lane, in the tail, and at the first element.
        let mut v: Vec<f32> = (0..21).map(|i| 1.0 + (i * 7 % 11) as f32).collect();
        v[5] = 0.25;
        v[20] = 1e9;
        assert_eq!(min_max(&v), (0.25, 1e9));
        v[0] = 1e-10;
        assert_eq!(min_max(&v[..3]), (1e-10, v[1].max(v[2])));
    }
}
