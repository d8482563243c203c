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
    /// Per pixel column: the two cells it lies between and the weight of the second.
    cols: Vec<(u32, u32, f32)>,
}

impl CellUpsampler {
    /// An upsampler for `nx × ny` cells over a `width × height` image.
    pub fn new(nx: usize, ny: usize, width: usize, height: usize) -> CellUpsampler {
        let sx = nx as f32 / width as f32;
        let cols = (0..width)
            .map(|x| {
                let (i, t) = cell_coord((x as f32 + 0.5) * sx - 0.5, nx);
                (i as u32, (i + 1).min(nx - 1) as u32, t)
            })
            .collect();
        CellUpsampler { nx, ny, height, cols }
    }

    /// The grid interpolated at every pixel of row `y`, into `out` (resized
    /// to the width); `cells` is working space for the row's `nx` values.
    /// Reusing both across rows keeps rendering free of per-row allocation.
    pub fn fill_row(&self, grid: &[f32], y: usize, cells: &mut Vec<f32>, out: &mut Vec<f32>) {
        let (nx, ny) = (self.nx, self.ny);
        let (y0, ty) = cell_coord((y as f32 + 0.5) * (ny as f32 / self.height as f32) - 0.5, ny);
        let y1 = (y0 + 1).min(ny - 1);
        let (a, b) = (&grid[y0 * nx..(y0 + 1) * nx], &grid[y1 * nx..(y1 + 1) * nx]);
        cells.clear();
        cells.extend(a.iter().zip(b).map(|(&a, &b)| a + (b - a) * ty));
        out.clear();
        out.extend(self.cols.iter().map(|&(i0, i1, t)| {
            let (a, b) = (cells[i0 as usize], cells[i1 as usize]);
            a + (b - a) * t
        }));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reproduces_a_linear_ramp_and_extrapolates_it() {
        // A grid linear in both axes upsamples to the same plane, edges included.
        let (nx, ny, w, h) = (4, 3, 40, 30);
        let f = |x: f32, y: f32| 2.0 * x - 0.5 * y + 1.0;
        let grid: Vec<f32> = (0..ny).flat_map(|j| (0..nx).map(move |i| f(i as f32, j as f32))).collect();
        let up = CellUpsampler::new(nx, ny, w, h);
        let (mut cells, mut row) = (Vec::new(), Vec::new());
        for y in 0..h {
            up.fill_row(&grid, y, &mut cells, &mut row);
            assert_eq!(row.len(), w);
            for (x, v) in row.iter().enumerate() {
                let (cx, cy) = (
                    (x as f32 + 0.5) * nx as f32 / w as f32 - 0.5,
                    (y as f32 + 0.5) * ny as f32 / h as f32 - 0.5,
                );
                assert!((v - f(cx, cy)).abs() < 1e-4, "{x} {y}");
            }
        }
        let one = CellUpsampler::new(1, 1, 5, 5);
        one.fill_row(&[7.0], 3, &mut cells, &mut row);
        assert_eq!(row, [7.0; 5]);
    }
}
