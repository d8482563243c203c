//! Veiling glare (Moon & Spencer 1945, as used by Ward Larson et al. 1997
//! §5.1): light scattered in the eye adds a veil
//! `Lv(j) = k Σ_{i≠j} Lf(i) w(θij) / Σ_{i≠j} w(θij)` to each foveal cell.
//!
//! For sequences the sum is taken so that a light smaller than a cell
//! moves the veil smoothly: `Lf(i)` is the cell's light over the mean
//! cell's area, shared with its neighbours by where its centroid lies
//! ([`crate::stats::fovea::veil_source`]), and the normalisation weighs
//! each cell by its real area `a_i` (cell edges are whole pixels):
//! `Σ_{i≠j} a_i w(θij)`. Evenly lit cells give pcond's value.
//!
//! Constants: eyetone uses pcond's `k = 0.08`, adapted image `0.92 Lf + Lv`
//! and weight `w = cos θ / (2 (1 − cos θ))` (the paper's `cos θ / θ²` for
//! small θ), skipping θ ≥ 90°. The paper's 0.087/0.913 differ by under 1 %
//! of the veil; pcond's are the ones the reference data were made with.
//! The weights depend only on the view, so they are computed once per
//! sequence and a frame costs one F × F matrix–vector product (F ≈ 1000).

use crate::stats::{FrameStats, HistPart};
use crate::view::View;
use rayon::prelude::*;

/// Fraction of a cell's light scattered into the veil (pcond).
pub const VEIL_K: f32 = 0.08;
/// Fraction of a cell's own light kept (pcond; `1 − VEIL_K`).
pub const VEIL_KEEP: f32 = 0.92;

/// Largest foveal grid whose weights are precomputed (64 MB of f32); larger
/// grids (very wide views) compute the weights on the fly each frame.
pub const MAX_PRECOMPUTED_CELLS: usize = 4096;

/// Normalised glare weights for every pair of foveal cells.
#[derive(Debug, Clone)]
pub struct VeilWeights {
    cells: usize,
    /// Row-major `cells × cells`: `w[j][i] = k · w(θij) / Σ_i a_i w(θij)`,
    /// `a_i` the cell's area over the mean cell's
    /// (empty when the grid is too large to store).
    w: Vec<f32>,
    /// Cell directions, for grids computed on the fly.
    dirs: Vec<[f64; 3]>,
    /// Cell areas over the mean cell's, for grids computed on the fly.
    areas: Vec<f64>,
}

/// [`View::relative_cell_area`] of every cell.
fn relative_areas(view: &View) -> Vec<f64> {
    (0..view.cells()).map(|i| view.relative_cell_area(i)).collect()
}

/// pcond's weight `cos θ / (2 (1 − cos θ))`, 0 at and beyond 90° and for the cell itself.
#[inline]
fn weight(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let c = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    if c <= 0.0 || c >= 1.0 {
        0.0
    } else {
        c / (2.0 * (1.0 - c))
    }
}

impl VeilWeights {
    /// Precomputes the weights of a view.
    pub fn new(view: &View) -> VeilWeights {
        let n = view.cells();
        let dirs: Vec<[f64; 3]> = (0..view.cells_y)
            .flat_map(|cy| (0..view.cells_x).map(move |cx| (cx, cy)))
            .map(|(cx, cy)| view.cell_direction(cx, cy))
            .collect();
        let areas = relative_areas(view);
        if n > MAX_PRECOMPUTED_CELLS {
            return VeilWeights { cells: n, w: Vec::new(), dirs, areas };
        }
        // Rows in parallel: made once, before the first frame.
        let mut w = vec![0.0f32; n * n];
        w.par_chunks_mut(n.max(1)).enumerate().for_each(|(j, row)| {
            let mut sum = 0.0f64;
            let mut tmp = vec![0.0f64; n];
            for i in 0..n {
                if i != j {
                    tmp[i] = weight(&dirs[i], &dirs[j]);
                    sum += areas[i] * tmp[i];
                }
            }
            if sum > 0.0 {
                for (r, t) in row.iter_mut().zip(&tmp) {
                    *r = (VEIL_K as f64 * t / sum) as f32;
                }
            }
        });
        VeilWeights { cells: n, w, dirs: Vec::new(), areas: Vec::new() }
    }

    /// The veil (cd/m²) on each foveal cell from `source_cd_m2`: each cell's
    /// light over the mean cell's area ([`crate::stats::fovea::veil_source`]).
    /// The weights are normalised over the cells' real areas, so evenly lit
    /// cells give `k` times their luminance whatever their sizes.
    pub fn veil(&self, source_cd_m2: &[f32]) -> Vec<f32> {
        let n = self.cells;
        if self.w.is_empty() {
            return (0..n)
                .map(|j| {
                    let (mut s, mut sw) = (0.0f64, 0.0f64);
                    for (i, &l) in source_cd_m2.iter().enumerate() {
                        if i != j {
                            let wt = weight(&self.dirs[j], &self.dirs[i]);
                            s += wt * l as f64;
                            sw += self.areas[i] * wt;
                        }
                    }
                    if sw > 0.0 {
                        (VEIL_K as f64 * s / sw) as f32
                    } else {
                        0.0
                    }
                })
                .collect();
        }
        (0..n).map(|j| crate::simd::dot_f64(&self.w[j * n..(j + 1) * n], &source_cd_m2[..n]) as f32).collect()
    }
}

/// A frame's foveal cells as veiling glare leaves them.
pub struct Veiled {
    /// The veil `Lv` on each cell, cd/m².
    pub veil_cd_m2: Vec<f32>,
    /// Histogram part of the veiled cells, `0.92 Lf + Lv` (pcond).
    pub part: HistPart,
}

impl Veiled {
    /// The veil of `stats`' cells under `weights`, and their veiled
    /// histogram part.
    pub fn of(weights: &VeilWeights, view: &View, stats: &FrameStats) -> Veiled {
        let source = crate::stats::fovea::veil_source(view, &stats.fovea_cd_m2, &stats.fovea_offsets);
        let veil_cd_m2 = weights.veil(&source);
        let veiled = stats.fovea_cd_m2.iter().zip(&veil_cd_m2).map(|(&l, &lv)| (VEIL_KEEP * l + lv) as f64);
        Veiled { part: HistPart::of_unit_samples(veiled), veil_cd_m2 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn veil_falls_off_with_angle_and_vanishes_without_a_source() {
        let view = View::new(320, 180, 40.0);
        let vw = VeilWeights::new(&view);
        let mut f = vec![0.0f32; view.cells()];
        let src = 11 * view.cells_x + 21;
        f[src] = 1e5;
        let v = vw.veil(&f);
        let near = v[src + 1];
        let far = v[src + 10];
        assert!(near > far && far > 0.0, "{near} {far}");
        assert_eq!(v[src], 0.0, "a cell does not veil itself");
        let none = vw.veil(&vec![0.0; view.cells()]);
        assert!(none.iter().all(|&x| x == 0.0));
        // A uniform field (each cell's light over the mean cell's area: its
        // luminance times its relative area) gets a veil of k times itself,
        // with cells of unequal pixel sizes too (320 px over 42 cells).
        let even: Vec<f32> = relative_areas(&view).iter().map(|&a| (10.0 * a) as f32).collect();
        assert!(relative_areas(&view).iter().any(|&a| (a - 1.0).abs() > 0.05), "cells of unequal size");
        let u = vw.veil(&even);
        assert!(u.iter().all(|&x| (x - 0.8).abs() < 1e-4), "{:?}", &u[..8]);
    }
}
