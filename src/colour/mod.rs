//! Colour: RGB primaries to XYZ, photopic and scotopic luminance, the sRGB
//! transfer curve and CIE L*; input spaces and chromatic adaptation
//! ([`space`]); display targets and gamut mapping ([`display`]).
//!
//! Frames are converted on input to scene-linear Rec.709 primaries with a
//! D65 white, in cd/m² (the working space), so every later stage uses the
//! Rec.709 luminance weights. The input's space (`--input-space`, the EXR
//! `chromaticities` attribute, a Radiance `PRIMARIES` line, or the format's
//! standard) decides that conversion, and its white is adapted to D65
//! (Bradford by default), so a neutral of any space is neutral on the display.
//!
//! Scotopic luminance (docs/science.md §0, §4). Deviation, on purpose: the XYZ
//! formula of Larson et al. 1997, `Ys = Y (1.33 (1 + (Y+Z)/X) − 1.68)`, is a
//! non-linear fit and lands 0.78 mean / 4.56 p99 L* from pcond on the
//! reference `colour` scene (tests/data/pcond/README.md), outside the 3.0 p99 budget.
//! Scotopic luminance is linear in the light, so eyetone uses pcond's linear
//! fit (`0.062 R + 0.608 G + 0.330 B` in Radiance primaries) carried through
//! XYZ to whatever primaries the input has, and normalised by the value of the
//! input's white, so a grey pixel keeps its luminance. For Radiance input this
//! *is* pcond's fit; [`scotopic_ratio_xyz`] stays for reference and tests.

use serde::{Deserialize, Serialize};

pub mod display;
pub mod space;

pub use display::{DisplaySpace, GamutMapping};
pub use space::{Conversion, FileSpace, InputColour, InputSpace, SpaceSource, WhiteBalance};

/// CIE xy chromaticities of three primaries and a white point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Chromaticities {
    /// Red primary, CIE xy.
    pub red: [f64; 2],
    /// Green primary, CIE xy.
    pub green: [f64; 2],
    /// Blue primary, CIE xy.
    pub blue: [f64; 2],
    /// White point, CIE xy.
    pub white: [f64; 2],
}

impl Chromaticities {
    /// ITU-R BT.709 / sRGB primaries with D65 white (the OpenEXR default).
    pub const REC709: Chromaticities = Chromaticities {
        red: [0.64, 0.33],
        green: [0.30, 0.60],
        blue: [0.15, 0.06],
        white: [0.3127, 0.3290],
    };

    /// Radiance's standard primaries with an equal-energy white.
    pub const RADIANCE: Chromaticities = Chromaticities {
        red: [0.640, 0.330],
        green: [0.290, 0.600],
        blue: [0.150, 0.060],
        white: [1.0 / 3.0, 1.0 / 3.0],
    };

    /// ITU-R BT.2020 primaries with D65 white.
    pub const REC2020: Chromaticities = Chromaticities {
        red: [0.708, 0.292],
        green: [0.170, 0.797],
        blue: [0.131, 0.046],
        white: [0.3127, 0.3290],
    };

    /// P3 primaries (SMPTE EG 432-1) with D65 white: Display P3's.
    pub const P3_D65: Chromaticities = Chromaticities {
        red: [0.680, 0.320],
        green: [0.265, 0.690],
        blue: [0.150, 0.060],
        white: [0.3127, 0.3290],
    };

    /// Whether these can be used: every coordinate finite, the white's
    /// y positive, and the RGB → XYZ matrix invertible and well conditioned
    /// (condition number under 10⁶). Positivity of the primaries is not
    /// asked: AP0's blue has y < 0, the XYZ primaries y = 0.
    pub fn is_valid(&self) -> bool {
        let all = [self.red, self.green, self.blue, self.white];
        if !all.iter().all(|c| c[0].is_finite() && c[1].is_finite()) || self.white[1] <= 1e-6 {
            return false;
        }
        let m = rgb_to_xyz_unchecked(self);
        let norm = |m: &Mat3| m.iter().map(|r| r.iter().map(|v| v.abs()).sum::<f64>()).fold(0.0, f64::max);
        invert3(&m).is_some_and(|inv| (norm(&m) * norm(&inv)).is_finite() && norm(&m) * norm(&inv) < 1e6)
    }

    /// Whether every coordinate is within 1e-4 of `other`'s.
    pub fn approx_eq(&self, other: &Chromaticities) -> bool {
        let a = [self.red, self.green, self.blue, self.white];
        let b = [other.red, other.green, other.blue, other.white];
        a.iter().zip(b.iter()).all(|(p, q)| (p[0] - q[0]).abs() < 1e-4 && (p[1] - q[1]).abs() < 1e-4)
    }

    /// The RGB → XYZ matrix (row-major), white mapping to Y = 1.
    pub fn rgb_to_xyz(&self) -> Mat3 {
        rgb_to_xyz_unchecked(self)
    }

    /// The matrix taking linear RGB in these primaries to linear Rec.709 RGB
    /// (same XYZ, no chromatic adaptation: the light is kept as it is).
    pub fn to_rec709(&self) -> Mat3 {
        let to_xyz = self.rgb_to_xyz();
        let from_xyz = invert3(&Chromaticities::REC709.rgb_to_xyz()).expect("Rec.709 invertible");
        mul3(&from_xyz, &to_xyz)
    }

    /// Whether these are (within 1e-4) the Rec.709 primaries and D65 white.
    pub fn is_rec709(&self) -> bool {
        self.approx_eq(&Self::REC709)
    }

    /// The matrix taking linear RGB in the working space (Rec.709) to these
    /// primaries (same XYZ: for displays, which share the D65 white).
    pub fn from_rec709(&self) -> Mat3 {
        let from_xyz = invert3(&self.rgb_to_xyz()).unwrap_or([[f64::NAN; 3]; 3]);
        mul3(&from_xyz, &Chromaticities::REC709.rgb_to_xyz())
    }
}

/// A 3×3 matrix, row-major.
pub type Mat3 = [[f64; 3]; 3];

fn xyz_of(c: [f64; 2]) -> [f64; 3] {
    [c[0] / c[1], 1.0, (1.0 - c[0] - c[1]) / c[1]]
}

fn rgb_to_xyz_unchecked(c: &Chromaticities) -> Mat3 {
    // A primary's XYZ up to scale; the scale is solved below, so a primary
    // on y = 0 (XYZ's X and Z) needs no division by its y.
    let (r, g, b) = if [c.red, c.green, c.blue].iter().all(|p| p[1] > 1e-6) {
        (xyz_of(c.red), xyz_of(c.green), xyz_of(c.blue))
    } else {
        let xyz = |p: [f64; 2]| [p[0], p[1], 1.0 - p[0] - p[1]];
        (xyz(c.red), xyz(c.green), xyz(c.blue))
    };
    let w = xyz_of(c.white);
    let m = [[r[0], g[0], b[0]], [r[1], g[1], b[1]], [r[2], g[2], b[2]]];
    let s = match invert3(&m) {
        Some(inv) => mul3v(&inv, &w),
        None => [f64::NAN; 3],
    };
    let mut out = [[0.0; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = m[i][j] * s[j];
        }
    }
    out
}

/// Inverse of a 3×3 matrix, `None` when singular or not finite.
pub fn invert3(m: &Mat3) -> Option<Mat3> {
    let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    if !det.is_finite() || det.abs() < 1e-12 {
        return None;
    }
    let inv_det = 1.0 / det;
    let mut r = [[0.0; 3]; 3];
    r[0][0] = (m[1][1] * m[2][2] - m[1][2] * m[2][1]) * inv_det;
    r[0][1] = (m[0][2] * m[2][1] - m[0][1] * m[2][2]) * inv_det;
    r[0][2] = (m[0][1] * m[1][2] - m[0][2] * m[1][1]) * inv_det;
    r[1][0] = (m[1][2] * m[2][0] - m[1][0] * m[2][2]) * inv_det;
    r[1][1] = (m[0][0] * m[2][2] - m[0][2] * m[2][0]) * inv_det;
    r[1][2] = (m[0][2] * m[1][0] - m[0][0] * m[1][2]) * inv_det;
    r[2][0] = (m[1][0] * m[2][1] - m[1][1] * m[2][0]) * inv_det;
    r[2][1] = (m[0][1] * m[2][0] - m[0][0] * m[2][1]) * inv_det;
    r[2][2] = (m[0][0] * m[1][1] - m[0][1] * m[1][0]) * inv_det;
    Some(r)
}

/// Matrix product `a · b`.
pub fn mul3(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut r = [[0.0; 3]; 3];
    for (i, row) in r.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    r
}

/// Matrix–vector product.
pub fn mul3v(m: &Mat3, v: &[f64; 3]) -> [f64; 3] {
    [
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    ]
}

/// Rec.709 luminance weights (`Y = 0.2126 R + 0.7152 G + 0.0722 B`).
pub const REC709_Y: [f32; 3] = [0.2126, 0.7152, 0.0722];

/// Scotopic/photopic ratio of a colour given in XYZ, by Larson et al. 1997:
/// `Ys/Y = 1.33 (1 + (Y+Z)/X) − 1.68`. Returns 0 when `X ≤ 0`.
pub fn scotopic_ratio_xyz(xyz: [f64; 3]) -> f64 {
    if xyz[0] <= 1e-12 {
        return 0.0;
    }
    (1.33 * (1.0 + (xyz[1] + xyz[2]) / xyz[0]) - 1.68).max(0.0)
}

/// pcond's scotopic fit in Radiance RGB (Larson et al. 1997; pcond `scotrans`).
const PCOND_SCOTOPIC_RADIANCE_RGB: [f64; 3] = [0.062, 0.608, 0.330];

/// Linear weights giving *normalised* scotopic luminance from linear Rec.709
/// RGB of a frame whose input had the chromaticities `input` (see the module
/// comment): a grey of the input's white keeps its luminance. `uncat` undoes
/// the chromatic adaptation the working RGB went through (XYZ → XYZ), so
/// the rods see the light as it was.
pub fn scotopic_weights(input: &Chromaticities, uncat: Option<&Mat3>) -> [f32; 3] {
    let rad_inv = invert3(&Chromaticities::RADIANCE.rgb_to_xyz()).expect("Radiance invertible");
    // Weights on XYZ: w_xyz = w_rgb · M⁻¹.
    let w_xyz: Vec<f64> =
        (0..3).map(|j| (0..3).map(|i| PCOND_SCOTOPIC_RADIANCE_RGB[i] * rad_inv[i][j]).sum()).collect();
    let white = xyz_of(input.white);
    let norm = (w_xyz[0] * white[0] + w_xyz[1] * white[1] + w_xyz[2] * white[2]) / white[1];
    let m709 = match uncat {
        Some(u) => mul3(u, &Chromaticities::REC709.rgb_to_xyz()),
        None => Chromaticities::REC709.rgb_to_xyz(),
    };
    let mut w = [0.0f32; 3];
    for (j, wj) in w.iter_mut().enumerate() {
        *wj = ((0..3).map(|i| w_xyz[i] * m709[i][j]).sum::<f64>() / norm) as f32;
    }
    w
}

/// sRGB opto-electronic transfer function (IEC 61966-2-1), input clipped to [0, 1].
#[inline]
pub fn srgb_oetf(v: f64) -> f64 {
    let v = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
    if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// Inverse of [`srgb_oetf`].
#[inline]
pub fn srgb_eotf(e: f64) -> f64 {
    if e <= 0.040_45 {
        e / 12.92
    } else {
        ((e + 0.055) / 1.055).powf(2.4)
    }
}

/// CIE 1976 L* of a relative luminance `y` (1.0 = white).
#[inline]
pub fn lstar(y: f64) -> f64 {
    const E: f64 = 216.0 / 24389.0; // (6/29)^3
    const K: f64 = 24389.0 / 27.0; // (29/3)^3
    if y > E {
        116.0 * cbrt(y) - 16.0
    } else {
        K * y.max(0.0)
    }
}

/// The cube root of a positive `y`: a first guess from its bits (the
/// exponent divided by three), then two Halley steps, each tripling the
/// correct digits (3 % → 3e-5 → 1e-14 relative); faster than `f64::cbrt`
/// (docs/bench.md, `flicker` on 1080p). Zero, subnormals, ∞ and NaN take
/// `f64::cbrt`.
#[inline]
fn cbrt(y: f64) -> f64 {
    if !(y.is_normal() && y > 0.0) {
        return y.cbrt();
    }
    let mut x = f64::from_bits(y.to_bits() / 3 + 0x2A9F_7893_782D_A1CE);
    for _ in 0..2 {
        let x3 = x * x * x;
        x *= (x3 + 2.0 * y) / (2.0 * x3 + y);
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rec709_matrix_gives_standard_luminance_weights() {
        let m = Chromaticities::REC709.rgb_to_xyz();
        assert!((m[1][0] - 0.2126).abs() < 1e-3);
        assert!((m[1][1] - 0.7152).abs() < 1e-3);
        assert!((m[1][2] - 0.0722).abs() < 1e-3);
    }

    #[test]
    fn radiance_primaries_give_pcond_luminance_weights() {
        let m = Chromaticities::RADIANCE.rgb_to_xyz();
        assert!((m[1][0] - 0.26511).abs() < 2e-4, "{}", m[1][0]);
        assert!((m[1][1] - 0.67011).abs() < 2e-4);
        assert!((m[1][2] - 0.06479).abs() < 2e-4);
    }

    #[test]
    fn d65_scotopic_ratio_is_2_573() {
        let w = xyz_of(Chromaticities::REC709.white);
        assert!((scotopic_ratio_xyz(w) - 2.573).abs() < 2e-3);
        let e = xyz_of(Chromaticities::RADIANCE.white);
        assert!((scotopic_ratio_xyz(e) - 2.31).abs() < 1e-9);
    }

    #[test]
    fn scotopic_weights_keep_grey_and_match_pcond_fit() {
        for c in [Chromaticities::REC709, Chromaticities::RADIANCE] {
            let w = scotopic_weights(&c, None);
            // White of the input, carried to Rec.709 (no chromatic adaptation).
            let white709 = mul3v(&c.to_rec709(), &[1.0, 1.0, 1.0]);
            let ys: f64 = (0..3).map(|i| w[i] as f64 * white709[i]).sum();
            assert!((ys - 1.0).abs() < 1e-5, "{ys}");
        }
        // Radiance primaries: weights in *input* RGB near pcond's 0.062/0.608/0.330.
        let c = Chromaticities::RADIANCE;
        let w = scotopic_weights(&c, None);
        let to709 = c.to_rec709();
        let w_in: Vec<f64> = (0..3).map(|j| (0..3).map(|i| w[i] as f64 * to709[i][j]).sum()).collect();
        assert!((w_in[0] - 0.062).abs() < 1e-4, "{w_in:?}");
        assert!((w_in[1] - 0.608).abs() < 1e-4, "{w_in:?}");
        assert!((w_in[2] - 0.330).abs() < 1e-4, "{w_in:?}");
    }

    #[test]
    fn srgb_round_trip_and_break_point() {
        assert_eq!(srgb_oetf(0.0), 0.0);
        assert!((srgb_oetf(1.0) - 1.0).abs() < 1e-12);
        assert!((srgb_oetf(0.003_130_8) - 0.040_45).abs() < 1e-4);
        assert!((srgb_oetf(0.18) - 0.461_356).abs() < 1e-5);
        for i in 0..=100 {
            let v = i as f64 / 100.0;
            assert!((srgb_eotf(srgb_oetf(v)) - v).abs() < 1e-9);
        }
    }

    #[test]
    fn lstar_known_values() {
        assert!((lstar(1.0) - 100.0).abs() < 1e-9);
        // The cube root on every decade L* can meet and beyond, against the library's.
        let mut y = 1e-3f64;
        while y < 1e6 {
            assert!((cbrt(y) / y.cbrt() - 1.0).abs() < 1e-13, "cbrt({y}) = {} not {}", cbrt(y), y.cbrt());
            y *= 1.0173;
        }
        assert!(cbrt(f64::INFINITY).is_infinite() && cbrt(0.0) == 0.0);
        assert!((lstar(0.18) - 49.496).abs() < 1e-2);
        assert_eq!(lstar(0.0), 0.0);
    }
}
