//! Bilinear upsampling of a foveal cell grid to pixels, as pcond interpolates
//! its per-cell quantities (veil, acuity rate): cell centres sit at
//! `(x + 0.5)/W · nx − 0.5`, with linear extrapolation in the outer half cell.
//! Separable and row by row, so a pixel costs one multiply-add.

/// Index and fraction of a continuous cell coordinate, extrapolating at the borders.
#[inline]
fn cell_coord(f: f32, n: usize) -> (usize, f32) {
    if n < 2 {
        return (0, 0.0);
    }
    let i = (f.floor().max(0.0) as usize).min(n - 2);
    (i, f - i as f32)
}

/// Upsamples `nx × ny` cell grids to `width × height` pixels.
#[derive(Debug, Clone)]
pub struct CellUpsampler {
    nx: usize,
    ny: usize,
    height: usize,
    /// Per pixel column: the weight of the second of the two cells it lies between.
    col_t: Vec<f32>,
    /// Runs of columns between the same two cells: `(first cell, second
    /// cell, end column)`, in order, so a run is one contiguous lerp.
    runs: Vec<(u32, u32, u32)>,
}

impl CellUpsampler {
    /// An upsampler for `nx × ny` cells over a `width × height` image.
    pub fn new(nx: usize, ny: usize, width: usize, height: usize) -> CellUpsampler {
        let sx = nx as f32 / width as f32;
        let mut col_t = Vec::with_capacity(width);
        let mut runs: Vec<(u32, u32, u32)> = Vec::new();
        for x in 0..width {
            let (i, t) = cell_coord((x as f32 + 0.5) * sx - 0.5, nx);
            let (i0, i1) = (i as u32, (i + 1).min(nx - 1) as u32);
            col_t.push(t);
            match runs.last_mut() {
                Some(r) if (r.0, r.1) == (i0, i1) => r.2 = x as u32 + 1,
                _ => runs.push((i0, i1, x as u32 + 1)),
            }
        }
        CellUpsampler { nx, ny, height, col_t, runs }
    }

    /// The grid interpolated at every pixel of row `y`, into `out` (resized
    /// to the width); `cells` is working space for the row's `nx` values.
    /// Reusing both across rows keeps rendering free of per-row allocation.
    /// Column runs between the same two cells make the horizontal lerp a
    /// contiguous loop the compiler vectorises (no gather per pixel).
    #[inline(always)] // into the AVX2 render too (src/simd.rs)
    pub fn fill_row(&self, grid: &[f32], y: usize, cells: &mut Vec<f32>, out: &mut Vec<f32>) {
        let (nx, ny) = (self.nx, self.ny);
        let (y0, ty) = cell_coord((y as f32 + 0.5) * (ny as f32 / self.height as f32) - 0.5, ny);
        let y1 = (y0 + 1).min(ny - 1);
        let (a, b) = (&grid[y0 * nx..(y0 + 1) * nx], &grid[y1 * nx..(y1 + 1) * nx]);
        cells.clear();
        cells.extend(a.iter().zip(b).map(|(&a, &b)| a + (b - a) * ty));
        out.resize(self.col_t.len(), 0.0);
        let mut x0 = 0;
        for &(i0, i1, end) in &self.runs {
            let (a, b, end) = (cells[i0 as usize], cells[i1 as usize], end as usize);
            for (o, &t) in out[x0..end].iter_mut().zip(&self.col_t[x0..end]) {
                *o = a + (b - a) * t;
            }
            x0 = end;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Calls `f(x, y, value, the row's cells)` for every pixel of the
    /// `w × h` upsampling of the `nx × ny` `grid`.
    fn each_pixel(
        nx: usize,
        ny: usize,
        (w, h): (usize, usize),
        grid: &[f32],
        mut f: impl FnMut(usize, usize, f32, &[f32]),
    ) {
        let up = CellUpsampler::new(nx, ny, w, h);
        let (mut cells, mut row) = (Vec::new(), Vec::new());
        for y in 0..h {
            up.fill_row(grid, y, &mut cells, &mut row);
            assert_eq!(row.len(), w);
            for (x, &v) in row.iter().enumerate() {
                f(x, y, v, &cells);
            }
        }
    }

    #[test]
    fn reproduces_a_linear_ramp_and_extrapolates_it() {
        // A grid linear in both axes upsamples to the same plane, edges included.
        let (nx, ny, w, h) = (4, 3, 40, 30);
        let f = |x: f32, y: f32| 2.0 * x - 0.5 * y + 1.0;
        let grid: Vec<f32> = (0..ny).flat_map(|j| (0..nx).map(move |i| f(i as f32, j as f32))).collect();
        each_pixel(nx, ny, (w, h), &grid, |x, y, v, _| {
            let (cx, cy) = (
                (x as f32 + 0.5) * nx as f32 / w as f32 - 0.5,
                (y as f32 + 0.5) * ny as f32 / h as f32 - 0.5,
            );
            assert!((v - f(cx, cy)).abs() < 1e-4, "{x} {y}");
        });
        each_pixel(1, 1, (5, 5), &[7.0], |_, _, v, _| assert_eq!(v, 7.0));
    }

    #[test]
    fn runs_give_the_per_pixel_lerp_bit_for_bit() {
        // Grids narrower and wider than the image, odd sizes, one column.
        for (nx, ny, w, h) in [(42, 23, 1920, 1080), (5, 3, 7, 4), (1, 2, 9, 3), (8, 8, 3, 3), (2, 2, 1, 1)] {
            let grid: Vec<f32> = (0..nx * ny).map(|i| ((i * 7919) % 101) as f32 * 0.37 - 9.0).collect();
            each_pixel(nx, ny, (w, h), &grid, |x, y, v, cells| {
                let (i, t) = cell_coord((x as f32 + 0.5) * (nx as f32 / w as f32) - 0.5, nx);
                let (a, b) = (cells[i], cells[(i + 1).min(nx - 1)]);
                assert_eq!(v.to_bits(), (a + (b - a) * t).to_bits(), "{nx}x{ny} over {w}x{h} at {x},{y}");
            });
        }
    }
}
