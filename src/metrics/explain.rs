//! What the run's own tone curve explains. With the run's report and its
//! input, a pixel's expected L* at frame t is its input luminance through
//! frame t's reported curve: a static pixel that follows the eye's state
//! moves exactly that much, and that is the eye, not flicker
//! (docs/science.md §6). The metrics then read the output less what the
//! curve explains.

/// Steps of what the curve leaves unexplained below this are read as none,
/// L*: the explanation is exact only to rounding (a few thousandths of an
/// L*), and a step's sign decides how the kernels read the next one
/// ([`super::non_smooth_step`]), so such noise must not give it one. A
/// tenth of a JND.
pub const DEAD_BAND_LSTAR: f32 = 0.05;

/// `d`, or 0 inside [`DEAD_BAND_LSTAR`].
#[inline]
pub(super) fn dead_band(d: f32) -> f32 {
    if d.abs() < DEAD_BAND_LSTAR {
        0.0
    } else {
        d
    }
}

/// The series `b` rebuilt from its steps with [`dead_band`]: what the
/// curve leaves of the output's brightness, without the rounding noise.
pub(super) fn dead_banded(b: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(b.len());
    for (t, &v) in b.iter().enumerate() {
        let prev = out.last().copied();
        out.push(match prev {
            Some(p) if t > 0 => p + dead_band((v - b[t - 1]) as f32) as f64,
            _ => v,
        });
    }
    out
}

/// L* of display value `v` (1 = the display's peak), as the output's L* is
/// read.
fn lstar_of(v: f64) -> f32 {
    crate::colour::lstar(v.clamp(0.0, 1.0)) as f32
}

/// A frame's reported tone curve: display values (1 = the peak) at
/// `start_ln + k · step_ln` (ln cd/m²).
pub(super) type Curve<'a> = (&'a [f32], f64, f64);

/// The veil a run's glare put on a frame: its strength, the veil on each
/// foveal cell at full strength (cd/m²) and the view of the cells.
pub(super) type Veil<'a> = (f32, &'a [f32], &'a crate::view::View);

/// Each pixel's expected L* (rows of `width`) into `out`, returning their
/// mean: its input `in_ln` (ln cd/m²) veiled as the renderer veils it
/// (`keep · L + s · V`, the cells' veil interpolated between their centres)
/// and taken through `curve`. L* is interpolated in ln L between the
/// curve's points, a quarter of a ln unit apart.
pub(super) fn expected_lstar(
    (curve, start_ln, step_ln): Curve<'_>,
    in_ln: &[f32],
    veil: Option<Veil<'_>>,
    width: usize,
    out: &mut Vec<f32>,
) -> f64 {
    let knots: Vec<f32> = curve.iter().map(|&v| lstar_of(v as f64)).collect();
    let last = knots.len().saturating_sub(1);
    let at = |ln: f64| -> f32 {
        let x = ((ln - start_ln) / step_ln).clamp(0.0, last as f64);
        let i = (x.floor() as usize).min(last.saturating_sub(1));
        let f = (x - i as f64) as f32;
        if last == 0 {
            knots.first().copied().unwrap_or(0.0)
        } else {
            knots[i] + f * (knots[i + 1] - knots[i])
        }
    };
    out.clear();
    out.reserve(in_ln.len());
    let mut sum = 0.0f64;
    let height = in_ln.len() / width.max(1);
    let up = veil.map(|(s, cells, view)| {
        (s, cells, crate::effects::cells::CellUpsampler::new(view.cells_x, view.cells_y, width, height))
    });
    let (mut row_cells, mut row_veil) = (Vec::new(), Vec::new());
    for (y, row) in in_ln.chunks_exact(width.max(1)).enumerate() {
        match &up {
            Some((s, cells, up)) => {
                up.fill_row(cells, y, &mut row_cells, &mut row_veil);
                let keep = 1.0 - s * crate::effects::glare::VEIL_K;
                for (&ln, &v) in row.iter().zip(&row_veil) {
                    let l = keep * ln.exp() + s * v.max(0.0);
                    let e = at((l.max(1e-7) as f64).ln());
                    sum += e as f64;
                    out.push(e);
                }
            }
            None => {
                for &ln in row {
                    let e = at(ln as f64);
                    sum += e as f64;
                    out.push(e);
                }
            }
        }
    }
    sum / in_ln.len().max(1) as f64
}

/// One frame of a run as [`Explained::explain`] takes it.
pub(super) struct Explained<'a> {
    /// The frame's report entry and the run's report.
    pub(super) frame: &'a crate::report::FrameReport,
    pub(super) run: &'a crate::report::Report,
    /// Its input, ln cd/m².
    pub(super) ln: &'a [f32],
    /// The veil the run's glare would put on each cell, and the view of the cells.
    pub(super) veil_cells: Option<&'a [f32]>,
    pub(super) model: Option<&'a (crate::stats::Analyser, crate::effects::glare::VeilWeights)>,
}

impl<'a> Explained<'a> {
    /// A frame to explain, when there is a report with it and its input.
    pub(super) fn of(
        frame: Option<&'a crate::report::FrameReport>,
        run: Option<&'a crate::report::Report>,
        ln: Option<&'a [f32]>,
    ) -> Option<Explained<'a>> {
        Some(Explained { frame: frame?, run: run?, ln: ln?, veil_cells: None, model: None })
    }

    /// The same, with the veil its glare puts on the cells.
    pub(super) fn with_veil(
        self,
        veil_cells: Option<&'a [f32]>,
        model: Option<&'a (crate::stats::Analyser, crate::effects::glare::VeilWeights)>,
    ) -> Explained<'a> {
        Explained { veil_cells, model, ..self }
    }

    /// Each pixel's expected L* (into `buffer`) with their mean; `None`
    /// for a report without curves.
    pub(super) fn explain(&self, width: usize, mut buffer: Vec<f32>) -> Option<(Vec<f32>, f64)> {
        let r = self.frame;
        if r.curve.is_empty() {
            return None;
        }
        let glare = (r.glare.ran && r.glare.strength > 0.0).then_some(r.glare.strength as f32);
        let veiled = match (glare, self.veil_cells, self.model) {
            (Some(s), Some(cells), Some((an, _))) => Some((s, cells, &an.view)),
            _ => None,
        };
        let curve = (&r.curve[..], self.run.curve_ln_start, self.run.curve_ln_step);
        let mean = expected_lstar(curve, self.ln, veiled, width, &mut buffer);
        Some((buffer, mean))
    }
}
