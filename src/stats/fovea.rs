//! The foveal adaptation image (Ward Larson et al. 1997 §4.1): the frame
//! box-filtered so that each cell covers 1° of visual angle, plus pcond's
//! full-resolution point samples (16 per cell) at positions fixed for the
//! whole sequence, so that sampling itself cannot flicker (SCIENCE.md §3.2).

use serde::{Deserialize, Serialize};

/// Most 1° cells on one axis.
pub const MAX_CELLS: usize = 180;

/// Samples per foveal cell (pcond: n = 16 × foveal cells).
pub const SAMPLES_PER_CELL: usize = 16;

/// Geometry of the view: image size, field of view and the 1° cell grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct View {
    /// Image width in pixels.
    pub width: usize,
    /// Image height in pixels.
    pub height: usize,
    /// Horizontal field of view, degrees.
    pub fov_x_deg: f64,
    /// Vertical field of view, degrees (from the aspect ratio, perspective view).
    pub fov_y_deg: f64,
    /// Foveal cells across.
    pub cells_x: usize,
    /// Foveal cells down.
    pub cells_y: usize,
}

impl View {
    /// The view of a `width × height` perspective image with horizontal field `fov_x_deg`.
    ///
    /// Cells: `round(2 tan(fov/2) / (π/180))` on each axis (42 × 23 for 16:9 at 40°).
    pub fn new(width: usize, height: usize, fov_x_deg: f64) -> View {
        let tx = (fov_x_deg.to_radians() / 2.0).tan();
        let ty = tx * height as f64 / width.max(1) as f64;
        let per_deg = std::f64::consts::PI / 180.0;
        // The tangent-plane count explodes for extreme aspect ratios (a 1 × 10⁶
        // strip); no view spans more than 180 one-degree cells on an axis.
        let cells = |t: f64, px: usize| {
            ((2.0 * t / per_deg).round().min(MAX_CELLS as f64) as usize).clamp(1, px.max(1))
        };
        View {
            width,
            height,
            fov_x_deg,
            fov_y_deg: 2.0 * ty.atan().to_degrees(),
            cells_x: cells(tx, width),
            cells_y: cells(ty, height),
        }
    }

    /// Number of foveal cells.
    pub fn cells(&self) -> usize {
        self.cells_x * self.cells_y
    }

    /// Pixel column range `[x0, x1)` of cell column `cx`.
    ///
    /// Cell edges sit at `ceil(c · W / n)` on both axes, which is how pcond's
    /// foveal image (`pfilt -1 -b`, a one-pass box filter) shares out the
    /// pixels when the size is not a multiple of the cell count. With
    /// `floor` edges instead, pcond's `colour` scene (a patch chart whose
    /// rows are under two cells tall) came out 1.71 / 10.3 mean / p99 |ΔL*|
    /// from pcond; with `ceil` edges 0.04 / 0.23, and every one of the 18
    /// reference variants moved closer (tests/pcond.rs).
    pub fn cell_cols(&self, cx: usize) -> (usize, usize) {
        ((cx * self.width).div_ceil(self.cells_x), ((cx + 1) * self.width).div_ceil(self.cells_x))
    }

    /// Pixel row range `[y0, y1)` of cell row `cy` (row 0 at the top; edges
    /// as in [`View::cell_cols`]).
    pub fn cell_rows(&self, cy: usize) -> (usize, usize) {
        ((cy * self.height).div_ceil(self.cells_y), ((cy + 1) * self.height).div_ceil(self.cells_y))
    }

    /// Unit view direction of the centre of cell `(cx, cy)`.
    pub fn cell_direction(&self, cx: usize, cy: usize) -> [f64; 3] {
        let tx = (self.fov_x_deg.to_radians() / 2.0).tan();
        let ty = (self.fov_y_deg.to_radians() / 2.0).tan();
        let x = (2.0 * (cx as f64 + 0.5) / self.cells_x as f64 - 1.0) * tx;
        let y = (2.0 * (cy as f64 + 0.5) / self.cells_y as f64 - 1.0) * ty;
        let n = (x * x + y * y + 1.0).sqrt();
        [x / n, y / n, 1.0 / n]
    }

    /// Input pixels per degree at the centre of cell `(cx, cy)`: the square
    /// root of pixels per steradian in the perspective view.
    pub fn pixels_per_degree(&self, cx: usize, cy: usize) -> f64 {
        let tx = (self.fov_x_deg.to_radians() / 2.0).tan();
        let ty = (self.fov_y_deg.to_radians() / 2.0).tan();
        let x = (2.0 * (cx as f64 + 0.5) / self.cells_x as f64 - 1.0) * tx;
        let y = (2.0 * (cy as f64 + 0.5) / self.cells_y as f64 - 1.0) * ty;
        let px_per_unit = self.width as f64 / (2.0 * tx);
        px_per_unit * (1.0 + x * x + y * y).powf(0.75) * std::f64::consts::PI / 180.0
    }

    /// The display's resolution in cycles/degree (pcond's acuity skip rule):
    /// `(W/(2 tan(fovx/2)) + H/(2 tan(fovy/2))) · (π/180) / 2`.
    pub fn display_cycles_per_degree(&self) -> f64 {
        let tx = (self.fov_x_deg.to_radians() / 2.0).tan();
        let ty = (self.fov_y_deg.to_radians() / 2.0).tan();
        (self.width as f64 / (2.0 * tx) + self.height as f64 / (2.0 * ty)) * (std::f64::consts::PI / 180.0)
            / 2.0
    }
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pcond_grid_is_42_by_23() {
        let v = View::new(320, 180, 40.0);
        assert_eq!((v.cells_x, v.cells_y), (42, 23));
        assert!((v.fov_y_deg - 23.1).abs() < 0.05);
        // pcond README: 7.7 cycles/degree at 320 x 180 and 40°.
        assert!((v.display_cycles_per_degree() - 7.7).abs() < 0.05);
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
