//! Acuity's per-cell sampling rates (Ward Larson et al. 1997 §5.3 after
//! Shaler 1937), as pcond works them out. Two pcond details are followed
//! because the reference data need them (tests/pcond.rs; docs/science.md
//! gives the agreement with and without): pcond's rate is
//! `(π/180)/sqrt(Ω/2)/a` with `Ω` a pixel's solid angle, i.e. √2 ×
//! pixels-per-degree ([`PCOND_RATE_FACTOR`]); and the outer ring of cells
//! takes the rates of its inner neighbours ([`copy_perimeter`]).

use crate::effects::glare::VEIL_K;
use crate::view::View;

/// Highest resolvable spatial frequency, cycles/degree, at adaptation `la_cd_m2`
/// (Shaler 1937 fit): `a = 17.25 atan(1.4 log10 La + 0.35) + 25.72`.
/// `La` is floored at 1e-7 cd/m², the bottom of the visible range: below
/// about 6.6e-10 the fit would go negative.
pub fn resolvable_cpd(la_cd_m2: f64) -> f64 {
    let la = if la_cd_m2.is_nan() { 1e-7 } else { la_cd_m2.max(1e-7) };
    17.25 * (1.4 * la.log10() + 0.35).atan() + 25.72
}

/// pcond's sampling-rate factor over pixels per degree (see the module comment).
pub const PCOND_RATE_FACTOR: f64 = std::f64::consts::SQRT_2;

/// Gives the border cells of an `nx × ny` grid the values of their inner neighbours.
pub fn copy_perimeter(rate: &mut [f32], nx: usize, ny: usize) {
    if nx < 3 || ny < 3 {
        return;
    }
    for cx in 0..nx {
        rate[cx] = rate[nx + cx];
        rate[(ny - 1) * nx + cx] = rate[(ny - 2) * nx + cx];
    }
    for cy in 0..ny {
        rate[cy * nx] = rate[cy * nx + 1];
        rate[cy * nx + nx - 1] = rate[cy * nx + nx - 2];
    }
}

/// Acuity's sampling rate on each of `view`'s cells: input pixels per
/// cycle the eye resolves, pcond's rate factor over Shaler's frequency at
/// the cell's luminance as the eye sees it (`lum_scale`, the eye's
/// sensitivity), veiled by `veil` (the veil on each cell and the glare's
/// strength) when glare runs. Rates over 1 are eased toward 1 by
/// `strength` (the effect's fade); the outer ring copies its inner one.
pub fn cell_rates(
    fovea_cd_m2: &[f32],
    veil: Option<(&[f32], f32)>,
    lum_scale: f64,
    strength: f32,
    view: &View,
) -> Vec<f32> {
    let (nx, ny) = (view.cells_x, view.cells_y);
    let mut rate: Vec<f32> = (0..ny)
        .flat_map(|cy| (0..nx).map(move |cx| (cx, cy)))
        .map(|(cx, cy)| {
            let i = cy * nx + cx;
            let mut l = fovea_cd_m2[i];
            if let Some((v, glare_s)) = veil {
                l = (1.0 - glare_s * VEIL_K) * l + glare_s * v[i];
            }
            let r = (PCOND_RATE_FACTOR * view.pixels_per_degree(cx, cy)
                / resolvable_cpd(l as f64 * lum_scale)) as f32;
            if r > 1.0 {
                1.0 + strength * (r - 1.0)
            } else {
                r
            }
        })
        .collect();
    copy_perimeter(&mut rate, nx, ny);
    rate
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shaler_fit_values() {
        assert!((resolvable_cpd(100.0) - 47.5).abs() < 0.1);
        assert!((resolvable_cpd(1.0) - 31.5).abs() < 0.1);
        assert!((resolvable_cpd(0.01) - 5.3).abs() < 0.1);
    }
}
