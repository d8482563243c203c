//! The foveal adaptation image (Ward Larson et al. 1997 §4.1): the frame
//! box-filtered so that each cell covers 1° of visual angle, plus pcond's
//! full-resolution point samples (16 per cell) at positions fixed for the
//! whole sequence, so that sampling itself cannot flicker (docs/science.md §3.2).

use crate::view::View;

/// Samples per foveal cell (pcond: n = 16 × foveal cells).
pub const SAMPLES_PER_CELL: usize = 16;

/// Fixed full-resolution sample positions and their histogram weights.
#[derive(Debug, Clone)]
pub struct SamplePattern {
    /// Pixel index of each sample.
    pub index: Vec<u32>,
    /// Weight of each sample (a foveal cell weighs 1; the samples of a cell sum to 1).
    pub weight: Vec<f64>,
    /// `(pixel index, position in the pattern)` of each sample, by pixel
    /// index: the order a frame's rows reach them.
    pub by_index: Vec<(u32, u32)>,
}

fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl SamplePattern {
    /// Stratified positions: each cell is split into 4 × 4 strata and one
    /// pixel is drawn in each from a fixed seed. A cell with 16 pixels or
    /// fewer uses all of them. The samples carry as much weight as the cells.
    pub fn new(view: &View) -> SamplePattern {
        let mut index = Vec::with_capacity(view.cells() * SAMPLES_PER_CELL);
        let mut weight = Vec::with_capacity(view.cells() * SAMPLES_PER_CELL);
        let side = (SAMPLES_PER_CELL as f64).sqrt() as usize;
        for cy in 0..view.cells_y {
            let (y0, y1) = view.cell_rows(cy);
            for cx in 0..view.cells_x {
                let (x0, x1) = view.cell_cols(cx);
                let (cw, ch) = (x1 - x0, y1 - y0);
                let cell = (cy * view.cells_x + cx) as u64;
                if cw * ch <= SAMPLES_PER_CELL {
                    let w = 1.0 / (cw * ch).max(1) as f64;
                    for y in y0..y1 {
                        for x in x0..x1 {
                            index.push((y * view.width + x) as u32);
                            weight.push(w);
                        }
                    }
                    continue;
                }
                for sy in 0..side {
                    for sx in 0..side {
                        let h = splitmix64(cell.wrapping_mul(1_000_003) ^ (sy * side + sx) as u64);
                        let u = (h & 0xffff_ffff) as f64 / 4_294_967_296.0;
                        let v = (h >> 32) as f64 / 4_294_967_296.0;
                        let x = x0 + (((sx as f64 + u) * cw as f64 / side as f64) as usize).min(cw - 1);
                        let y = y0 + (((sy as f64 + v) * ch as f64 / side as f64) as usize).min(ch - 1);
                        index.push((y * view.width + x) as u32);
                        weight.push(1.0 / SAMPLES_PER_CELL as f64);
                    }
                }
            }
        }
        let mut by_index: Vec<(u32, u32)> = index.iter().enumerate().map(|(k, &i)| (i, k as u32)).collect();
        by_index.sort_unstable();
        SamplePattern { index, weight, by_index }
    }
}

/// The foveal image from each cell's `sums` (`Σ L` over its pixels): their means.
pub fn cell_means(view: &View, sums: &[f64]) -> Vec<f32> {
    sums.iter().enumerate().map(|(i, &s)| (s / view.cell_pixels(i).max(1) as f64) as f32).collect()
}

/// Where each cell's light lies in it, from each cell's `sums` (`Σ L` over
/// its pixels) and `moments` (`Σ L·x`, `Σ L·y`, pixel centres): the
/// centroid's offset from the cell's centre across and down, in cell widths
/// and heights, at most ½, quantised to ±127 at ±½ (see
/// [`FrameStats::fovea_offsets`](crate::stats::FrameStats::fovea_offsets));
/// 0 for a dark cell.
pub fn centroid_offsets(view: &View, sums: &[f64], moments: &[[f64; 2]]) -> Vec<i8> {
    let mut out = Vec::with_capacity(2 * sums.len());
    for (i, (&s, m)) in sums.iter().zip(moments).enumerate() {
        let cells = [view.cell_cols(i % view.cells_x), view.cell_rows(i / view.cells_x)];
        for (m, (p0, p1)) in m.iter().zip(cells) {
            let off = if s > 0.0 && p1 > p0 {
                ((m / s - (p0 + p1) as f64 / 2.0) / (p1 - p0) as f64).clamp(-0.5, 0.5)
            } else {
                0.0
            };
            out.push((off * 254.0).round() as i8);
        }
    }
    out
}

/// The foveal cells as veiling glare's source (docs/science.md §4): the
/// foveal image `fov` (cd/m²) with its cells' centroid `offsets`
/// ([`centroid_offsets`]; none: pcond's source, the cells themselves).
///
/// pcond scatters each cell's mean from the cell's centre, so a light
/// smaller than a cell jumps a cell at each cell edge, and weighs a third
/// more in a cell one pixel narrower than the rest (at 3 pixels a cell): a
/// lamp panning past makes the frame pulse. Here a cell's light is taken
/// over the mean cell's area (its mean times its area over the mean
/// cell's), and shared with its neighbours by a bilinear splat from its
/// centroid: the share moves with the light and crosses cell edges
/// continuously. An evenly lit cell keeps its light; at the view's border,
/// a share with no neighbour stays.
pub fn veil_source(view: &View, fov: &[f32], offsets: &[i8]) -> Vec<f32> {
    let (nx, ny) = (view.cells_x, view.cells_y);
    if offsets.len() != 2 * fov.len() || fov.len() != nx * ny {
        return fov.to_vec();
    }
    let mut out = vec![0.0f64; fov.len()];
    for (i, (&l, o)) in fov.iter().zip(offsets.chunks_exact(2)).enumerate() {
        let (cx, cy) = (i % nx, i / nx);
        let l = l as f64 * view.relative_cell_area(i);
        let (u, v) = (o[0] as f64 / 254.0, o[1] as f64 / 254.0);
        // The neighbour toward the offset on each axis (the cell itself at
        // the border).
        let step = |c: usize, t: f64, n: usize| {
            if t > 0.0 && c + 1 < n {
                c + 1
            } else if t < 0.0 && c > 0 {
                c - 1
            } else {
                c
            }
        };
        let (bx, by) = (step(cx, u, nx), step(cy, v, ny));
        let (u, v) = (u.abs(), v.abs());
        out[cy * nx + cx] += l * (1.0 - u) * (1.0 - v);
        out[cy * nx + bx] += l * u * (1.0 - v);
        out[by * nx + cx] += l * (1.0 - u) * v;
        out[by * nx + bx] += l * u * v;
    }
    out.into_iter().map(|l| l as f32).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pcond_grid_is_42_by_23() {
        let v = View::new(320, 180, 40.0);
        assert_eq!((v.cells_x, v.cells_y), (42, 23));
        assert!((v.fov_y_deg - 23.1).abs() < 0.05);
        // tests/data/pcond/README.md: 7.7 cycles/degree at 320 x 180 and 40°.
        assert!((v.display_cycles_per_degree() - 7.7).abs() < 0.05);
    }

    /// The veil source of a `view`-sized image with pixels from `lum`.
    fn source(view: &View, lum: impl Fn(usize, usize) -> f64) -> Vec<f32> {
        let (sums, moments): (Vec<f64>, Vec<[f64; 2]>) = (0..view.cells())
            .map(|i| {
                let ((x0, x1), (y0, y1)) =
                    (view.cell_cols(i % view.cells_x), view.cell_rows(i / view.cells_x));
                let (mut s, mut m) = (0.0, [0.0, 0.0]);
                for y in y0..y1 {
                    for x in x0..x1 {
                        let l = lum(x, y);
                        s += l;
                        m = [m[0] + l * (x as f64 + 0.5), m[1] + l * (y as f64 + 0.5)];
                    }
                }
                (s, m)
            })
            .unzip();
        let fov = cell_means(view, &sums);
        veil_source(view, &fov, &centroid_offsets(view, &sums, &moments))
    }

    #[test]
    fn the_veil_source_keeps_even_cells_and_moves_a_point_smoothly() {
        // 42 × 23 cells of 3 or 4 pixels: unequal, as pixel edges make them.
        let v = View::new(160, 90, 40.0);
        let mean_area = (160 * 90) as f64 / v.cells() as f64;
        let even = source(&v, |_, _| 5.0);
        for (i, &s) in even.iter().enumerate() {
            let want = 5.0 * v.cell_pixels(i) as f64 / mean_area;
            assert!((s as f64 - want).abs() < 1e-5, "an evenly lit cell keeps its light: {s} vs {want}");
        }
        // One lit pixel moving along a row: the light is all there at every
        // step, and no step moves more than a third of it, what a step
        // moves inside a 3-pixel cell (a cell mean moved it all at once at
        // each cell edge).
        let mut last: Option<Vec<f32>> = None;
        for x in 0..160 {
            let s = source(&v, |px, py| if (px, py) == (x, 41) { 1e4 } else { 0.0 });
            let total: f64 = s.iter().map(|&c| c as f64).sum::<f64>() * mean_area;
            assert!((total - 1e4).abs() < 1e-2, "x = {x}: light {total}");
            if let Some(l) = &last {
                let moved: f64 =
                    s.iter().zip(l).map(|(&a, &b)| (a - b).abs() as f64).sum::<f64>() * mean_area / 2.0;
                assert!(moved <= 0.34 * 1e4, "x = {x}: {moved} of the light moved in one pixel");
            }
            last = Some(s);
        }
    }

    #[test]
    fn every_pixel_in_exactly_one_cell() {
        let v = View::new(100, 37, 40.0);
        let mut count = vec![0; 100 * 37];
        for cy in 0..v.cells_y {
            let (y0, y1) = v.cell_rows(cy);
            for cx in 0..v.cells_x {
                let (x0, x1) = v.cell_cols(cx);
                for y in y0..y1 {
                    for x in x0..x1 {
                        count[y * 100 + x] += 1;
                    }
                }
            }
        }
        assert!(count.iter().all(|&c| c == 1));
    }

    #[test]
    fn samples_are_fixed_and_weigh_as_much_as_the_cells() {
        let v = View::new(320, 180, 40.0);
        let a = SamplePattern::new(&v);
        let b = SamplePattern::new(&v);
        assert_eq!(a.index, b.index);
        assert_eq!(a.index.len(), 16 * 42 * 23);
        let total: f64 = a.weight.iter().sum();
        assert!((total - v.cells() as f64).abs() < 1e-9);
        let small = View::new(8, 4, 40.0);
        let s = SamplePattern::new(&small);
        assert!((s.weight.iter().sum::<f64>() - small.cells() as f64).abs() < 1e-9);
    }
}
