//! The view: image size, field of view and the grid of 1° cells (Ward
//! Larson et al. 1997 §4.1) that statistics, glare and acuity share. A leaf
//! module, so the stages that use it do not depend on one another.

use serde::{Deserialize, Serialize};

/// Most 1° cells on one axis.
pub const MAX_CELLS: usize = 180;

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

    /// Pixels in cell `i` (row-major), by [`View::cell_cols`] and [`View::cell_rows`].
    pub fn cell_pixels(&self, i: usize) -> usize {
        let ((x0, x1), (y0, y1)) = (self.cell_cols(i % self.cells_x), self.cell_rows(i / self.cells_x));
        (x1 - x0) * (y1 - y0)
    }

    /// Cell `i`'s pixels over the mean cell's (`W·H / cells`): whole-pixel
    /// edges make a cell up to a column and a row off the mean.
    pub fn relative_cell_area(&self, i: usize) -> f64 {
        self.cell_pixels(i) as f64 / ((self.width * self.height) as f64 / self.cells() as f64)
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
