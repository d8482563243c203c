//! Scotopic colour loss (Ward Larson et al. 1997 §5.2, pcond): under
//! mesopic light the rods take over and colour fades toward the scotopic
//! grey, linearly in photopic luminance between 5.62e-3 and 5.62 cd/m².

/// Below this luminance vision is fully scotopic, cd/m².
pub const SCOTOPIC_MAX_CD_M2: f32 = 5.62e-3;
/// Above this luminance vision is fully photopic, cd/m².
pub const PHOTOPIC_MIN_CD_M2: f32 = 5.62;

/// Fraction of colour kept at luminance `lum_cd_m2`:
/// `c = clamp((L − 5.62e-3)/(5.62 − 5.62e-3), 0, 1)`.
#[inline]
pub fn colour_fraction(lum_cd_m2: f32) -> f32 {
    ((lum_cd_m2 - SCOTOPIC_MAX_CD_M2) / (PHOTOPIC_MIN_CD_M2 - SCOTOPIC_MAX_CD_M2)).clamp(0.0, 1.0)
}

/// Blends a pixel toward its scotopic grey: `RGB' = c RGB + (1 − c) Ys (1, 1, 1)`,
/// where `c` is [`colour_fraction`] of `lum_for_c` and `Ys = w · RGB` with the
/// frame's normalised scotopic weights `w`; `strength` ∈ [0, 1] fades the effect.
#[inline]
pub fn apply(px: [f32; 3], lum_for_c: f32, weights: &[f32; 3], strength: f32) -> [f32; 3] {
    let c = 1.0 - strength * (1.0 - colour_fraction(lum_for_c));
    let ys = weights[0] * px[0] + weights[1] * px[1] + weights[2] * px[2];
    let g = (1.0 - c) * ys.max(0.0);
    [c * px[0] + g, c * px[1] + g, c * px[2] + g]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn photopic_keeps_colour_and_scotopic_is_grey() {
        let w = [0.1, 0.6, 0.3];
        let px = [50.0, 10.0, 2.0];
        assert_eq!(apply(px, 100.0, &w, 1.0), px);
        let dark = apply([0.002, 0.0005, 0.0001], 1e-3, &w, 1.0);
        assert!((dark[0] - dark[1]).abs() < 1e-9 && (dark[1] - dark[2]).abs() < 1e-9);
        assert_eq!(apply(px, 1e-3, &w, 0.0), px, "strength 0 does nothing");
        assert!((colour_fraction(0.5) - 0.088).abs() < 1e-3, "pcond: 9 % at 0.5 cd/m²");
    }
}
