//! Threshold-versus-intensity: the smallest visible luminance difference
//! `ΔLt(La)` for an observer adapted to `La` (Ferwerda, Pattanaik, Shirley &
//! Greenberg 1996, rods and cones combined; the table of docs/science.md §3), and
//! Blackwell's JND used by Ward 1994 (docs/science.md §1).

/// `ΔLt(La)` in cd/m² (Ferwerda et al. 1996). Each power is evaluated only
/// inside its own branch, where its base is positive.
pub fn tvi_cd_m2(la_cd_m2: f64) -> f64 {
    10f64.powf(log10_tvi(la_cd_m2.max(1e-12).log10()))
}

/// `log10 ΔLt` as a function of `x = log10 La` (the table itself).
#[inline]
pub fn log10_tvi(x: f64) -> f64 {
    if x < -3.94 {
        -2.86
    } else if x < -1.44 {
        (0.405 * x + 1.6).powf(2.18) - 2.86
    } else if x < -0.0184 {
        x - 0.395
    } else if x < 1.9 {
        (0.249 * x + 0.65).powf(2.7) - 0.72
    } else {
        x - 1.255
    }
}

/// Blackwell's just-noticeable difference (Ward 1994):
/// `ΔL(La) = 0.0594 (1.219 + La^0.4)^2.5` cd/m².
pub fn blackwell_jnd_cd_m2(la_cd_m2: f64) -> f64 {
    0.0594 * (1.219 + la_cd_m2.max(0.0).powf(0.4)).powf(2.5)
}

/// Naka–Rushton exponent of the photoreceptor response (Pattanaik 2000).
const RESPONSE_N: f64 = 0.73;

/// Irawan et al. 2005: how much worse than the steadily adapted observer a
/// mal-adapted eye (adaptation `a`, steady state `g`) sees contrast at `lw`.
///
/// The threshold of an eye adapted to `X` viewing `L` is taken as
/// `ΔLt(X) · R'(X; X) / R'(L; X)` with the Naka–Rushton response
/// `R = Lⁿ/(Lⁿ + Xⁿ)`, `n = 0.73` (Pattanaik 2000). The penalty is that
/// threshold at `a` over the one at `g`, never below 1: in the steady state
/// it is exactly 1 and Ward 97's ceiling is unchanged.
pub fn maladapted_penalty(lw: f64, a: f64, g: f64) -> f64 {
    if (a / g - 1.0).abs() < 1e-12 {
        return 1.0;
    }
    let n = RESPONSE_N;
    let ln_thr = |x: f64| {
        // ln[ ΔLt(X)/X · (Lⁿ + Xⁿ)² / (L^(n−1) Xⁿ) ]  (constant factors cancel)
        let ln_l = lw.max(crate::grid::LUM_MIN_CD_M2).ln();
        let ln_x = x.max(crate::grid::LUM_MIN_CD_M2).ln();
        let ln_sum = {
            let (p, q) = (n * ln_l, n * ln_x);
            let m = p.max(q);
            m + ((p - m).exp() + (q - m).exp()).ln()
        };
        tvi_cd_m2(x).ln() - ln_x + 2.0 * ln_sum - (n - 1.0) * ln_l - n * ln_x
    };
    (ln_thr(a) - ln_thr(g)).exp().max(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn log_tvi(x: f64) -> f64 {
        tvi_cd_m2(10f64.powf(x)).log10()
    }

    #[test]
    fn tvi_at_whole_decades_and_its_break_points() {
        // Ferwerda et al. 1996's curve at whole decades, cd/m², as printed
        // in a table (evaluated once by hand, not by this code): the rods'
        // absolute threshold, the rod curve, the cones' Weber range
        // (ΔL/L = 10^−1.255 = 5.56 % from 80 cd/m² up).
        for (la, want) in [
            (1e-5, 1.380e-3),
            (1e-3, 1.840e-3),
            (1e-2, 5.472e-3),
            (1e-1, 4.027e-2),
            (1.0, 0.3913),
            (10.0, 1.0719),
            (100.0, 5.559),
            (1000.0, 55.59),
        ] {
            let got = tvi_cd_m2(la);
            assert!((got / want - 1.0).abs() < 1e-3, "ΔLt({la}) = {got}, table {want}");
        }
        // The table is nearly continuous at its break points (within 0.02 log units).
        for b in [-3.94, -1.44, -0.0184, 1.9] {
            let d = (log_tvi(b - 1e-9) - log_tvi(b)).abs();
            assert!(d < 0.02, "jump {d} at {b}");
        }
        // Monotone over the whole range, finite for zero and huge inputs.
        let mut prev = 0.0;
        for i in -80..=80 {
            let v = tvi_cd_m2(10f64.powf(i as f64 / 10.0));
            assert!(v.is_finite() && v >= prev);
            prev = v;
        }
        assert!(tvi_cd_m2(0.0).is_finite());
    }

    #[test]
    fn blackwell_at_zero_and_100() {
        assert!((blackwell_jnd_cd_m2(0.0) - 0.0594 * 1.219f64.powf(2.5)).abs() < 1e-12);
        let l = 100f64;
        assert!((blackwell_jnd_cd_m2(l) - 0.0594 * (1.219 + l.powf(0.4)).powf(2.5)).abs() < 1e-9);
    }

    #[test]
    fn penalty_is_one_in_steady_state_and_grows_with_maladaptation() {
        assert_eq!(maladapted_penalty(1.0, 5.0, 5.0), 1.0);
        // Light-adapted eye (A = 100) looking at a dark scene (G = 0.1): dark contrasts vanish.
        let p_dark = maladapted_penalty(0.05, 100.0, 0.1);
        let p_near = maladapted_penalty(0.05, 0.2, 0.1);
        assert!(p_dark > 5.0 && p_near < p_dark && p_near >= 1.0, "{p_dark} {p_near}");
    }
}
