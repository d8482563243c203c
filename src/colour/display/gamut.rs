//! Bringing colours the display cannot show into its gamut: chroma lowered at
//! constant OkLab lightness and hue (Ottosson 2021), toward grey of the same
//! luminance (pcond), or clipped per channel.

use super::*;

/// How colours the display cannot show are brought inside its gamut
/// (`--gamut`).
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum GamutMapping {
    /// Chroma lowered at constant OkLab lightness and hue, just far enough
    /// (Ottosson 2021, "preserve lightness"): hue kept, saturation given up.
    #[default]
    Oklab,
    /// Toward grey of the pixel's own (mapped) luminance in linear light,
    /// just far enough: luminance kept exactly, hue nearly (as pcond's
    /// `clipgamut` toward the grey point).
    Desaturate,
    /// Each channel clipped on its own (hue and luminance shift): the
    /// output before output version 3.
    Clip,
}

impl GamutMapping {
    /// The name the report writes.
    pub fn name(self) -> &'static str {
        match self {
            GamutMapping::Oklab => "oklab",
            GamutMapping::Desaturate => "desaturate",
            GamutMapping::Clip => "clip",
        }
    }
}

/// Brings one display-linear pixel (1.0 = the display's peak) inside
/// `[0, 1]³` by moving it toward grey of its luminance `Y = w · rgb` just
/// far enough; a pixel brighter than the peak goes to white, one of no
/// light to black. Returns whether the pixel moved. NaN channels count as 0.
#[inline(always)]
pub fn desaturate_into_gamut(px: &mut [f32; 3], w: [f32; 3]) -> bool {
    let [r, g, b] = *px;
    if r >= 0.0 && g >= 0.0 && b >= 0.0 && r <= 1.0 && g <= 1.0 && b <= 1.0 {
        return false;
    }
    let c = [r, g, b].map(|v| if v.is_nan() { 0.0 } else { v });
    let y = w[0] * c[0] + w[1] * c[1] + w[2] * c[2];
    if !(y > 0.0) {
        *px = [0.0; 3];
    } else if y >= 1.0 {
        *px = [1.0; 3];
    } else {
        // The largest t in [0, 1] keeping y + t (c − y) inside [0, 1]³.
        let mut t = 1.0f32;
        for &v in &c {
            if v > 1.0 {
                t = t.min((1.0 - y) / (v - y));
            } else if v < 0.0 {
                t = t.min(y / (y - v));
            }
        }
        *px = c.map(|v| (y + t * (v - y)).clamp(0.0, 1.0));
    }
    true
}

/// OkLab (Ottosson 2020) of linear Rec.709 RGB (D65).
#[inline]
pub fn oklab(c: [f32; 3]) -> [f32; 3] {
    let lms = RGB_TO_LMS.map(|r| signed_cbrt(r[0] * c[0] + r[1] * c[1] + r[2] * c[2]));
    LMS_TO_LAB.map(|r| r[0] * lms[0] + r[1] * lms[1] + r[2] * lms[2])
}

/// OkLab's LMS of linear Rec.709 RGB.
pub(super) const RGB_TO_LMS: [[f32; 3]; 3] = [
    [0.412_221_46, 0.536_332_55, 0.051_445_995],
    [0.211_903_5, 0.680_699_5, 0.107_396_96],
    [0.088_302_46, 0.281_718_85, 0.629_978_7],
];

/// OkLab of the cube roots of LMS.
pub(super) const LMS_TO_LAB: [[f32; 3]; 3] = [
    [0.210_454_26, 0.793_617_8, -0.004_072_047],
    [1.977_998_5, -2.428_592_2, 0.450_593_7],
    [0.025_904_037, 0.782_771_77, -0.808_675_77],
];

/// The cube root with its sign (a colour outside the spectrum locus has a
/// negative cone response), branch-free so a batch of pixels vectorises: a
/// first guess from the float's bits (the exponent divided by three), then
/// two Halley steps (5 % → 1e-4 → f32's precision). 0 gives about 1e-13.
#[inline(always)]
pub(super) fn signed_cbrt(v: f32) -> f32 {
    let a = v.abs();
    let mut x = f32::from_bits(a.to_bits() / 3 + 0x2a50_8935);
    for _ in 0..2 {
        let x3 = x * x * x;
        x *= (x3 + 2.0 * a) / (2.0 * x3 + a);
    }
    x.copysign(v)
}

/// OkLab's cone responses `l', m', s'` (cube roots of LMS) of an OkLab colour.
pub(super) const LAB_TO_LMS_: [[f32; 3]; 3] = [
    [1.0, 0.396_337_78, 0.215_803_76],
    [1.0, -0.105_561_346, -0.063_854_17],
    [1.0, -0.089_484_18, -1.291_485_5],
];

/// Linear Rec.709 RGB of OkLab's LMS.
pub const LMS_TO_RGB: [[f32; 3]; 3] = [
    [4.076_741_7, -3.307_711_6, 0.230_969_94],
    [-1.268_438, 2.609_757_4, -0.341_319_38],
    [-0.004_196_086_3, -0.703_418_6, 1.707_614_7],
];

/// Linear Rec.709 RGB of an OkLab colour.
#[inline]
pub fn oklab_to_rgb(lab: [f32; 3]) -> [f32; 3] {
    let lms = LAB_TO_LMS_.map(|r| r[0] * lab[0] + r[1] * lab[1] + r[2] * lab[2]).map(|v| v * v * v);
    LMS_TO_RGB.map(|r| r[0] * lms[0] + r[1] * lms[1] + r[2] * lms[2])
}

/// Brings a working-space (Rec.709) colour inside a display's gamut by
/// lowering its OkLab chroma at constant OkLab lightness and hue (the
/// "preserve lightness" projection of Ottosson's gamut clipping, 2021):
/// the most chroma the display shows at that lightness and hue. Lighter
/// than the peak's white: white. `lms_to_display` takes
/// OkLab's LMS to the display's linear RGB ([`LMS_TO_RGB`], then the
/// display's primaries). Returns display RGB.
///
/// At chroma scale `t` each cone response is `L + t·αⱼ`, so each display
/// channel is a cubic in `t`: four bisection steps on the three cubics
/// bracket the edge, then three Newton steps on each channel that leaves.
// `&` of comparisons and `max`/`min` (a NaN goes to the bound), not
// `contains`, `||` or `clamp`: branch-free, so the lanes vectorise.
#[allow(clippy::manual_range_contains, clippy::manual_clamp, clippy::needless_range_loop)]
#[inline(always)]
pub fn oklab_into_gamut(work: [f32; 3], lms_to_display: &[[f32; 3]; 3]) -> [f32; 3] {
    // Branch-free (selects, fixed step counts), so that a batch of pixels
    // vectorises ([`Finish::row`]).
    let sel = |c: bool, a: f32, b: f32| if c { a } else { b };
    let c = work.map(|v| sel(v.is_nan(), 0.0, v));
    let [l, a, b] = oklab(c);
    let alpha = LAB_TO_LMS_.map(|r| r[1] * a + r[2] * b);
    // (L + tα)³ = L³ + 3L²α t + 3Lα² t² + α³ t³, summed over the cones per channel.
    let cubic = |k: &[f32; 3]| {
        let mut p = [0.0f32; 4];
        for (&kj, &aj) in k.iter().zip(&alpha) {
            p[0] += kj * l * l * l;
            p[1] += kj * 3.0 * l * l * aj;
            p[2] += kj * 3.0 * l * aj * aj;
            p[3] += kj * aj * aj * aj;
        }
        p
    };
    let p = lms_to_display.map(|k| cubic(&k));
    let at = |t: f32| p.map(|q| q[0] + t * (q[1] + t * (q[2] + t * q[3])));
    let inside = |c: [f32; 3]| c.iter().fold(true, |ok, &v| ok & (v >= -1e-6) & (v <= 1.0 + 1e-6));
    // Bisection to a bracket 1/16 wide around the first exit, then Newton
    // on each channel that has left by its end: in so narrow a bracket a
    // cubic is all but straight, and three steps reach f32's precision.
    let (mut lo, mut hi) = (0.0f32, 1.0f32);
    for _ in 0..4 {
        let mid = 0.5 * (lo + hi);
        let ok = inside(at(mid));
        lo = sel(ok, mid, lo);
        hi = sel(ok, hi, mid);
    }
    let end = at(hi);
    let mut t = hi;
    for (q, &v) in p.iter().zip(&end) {
        let bound = sel(v > 1.0, 1.0, 0.0);
        let mut x = 0.5 * (lo + hi);
        for _ in 0..3 {
            let f = q[0] - bound + x * (q[1] + x * (q[2] + x * q[3]));
            let df = q[1] + x * (2.0 * q[2] + x * 3.0 * q[3]);
            let step = sel(df != 0.0, f / df, 0.0);
            x = (x - step).max(lo).min(hi);
        }
        t = t.min(sel(v > 1.0 || v < 0.0, x, hi));
    }
    t = sel(inside(at(t)), t, lo);
    let out = at(t).map(|v| v.max(0.0).min(1.0));
    // No light: black; lighter than the peak's white: white.
    out.map(|v| sel(l > 0.0, sel(l >= 1.0, 1.0, v), 0.0))
}

/// [`oklab_into_gamut`] of a batch of pixels, planar: each step a loop
/// over the lanes, which the compiler vectorises (the per-pixel function
/// does not, its steps being three-element arrays). Same arithmetic, same
/// results.
// `&` of comparisons and `max`/`min` (a NaN goes to the bound), not
// `contains`, `||` or `clamp`: branch-free, so the lanes vectorise.
#[allow(clippy::manual_range_contains, clippy::manual_clamp, clippy::needless_range_loop)]
#[inline(always)]
pub(super) fn oklab_into_gamut_batch(
    work: &[[f32; BATCH]; 3],
    lms_to_display: &[[f32; 3]; 3],
    out: &mut [[f32; BATCH]; 3],
) {
    type Lanes = [f32; BATCH];
    let sel = |c: bool, a: f32, b: f32| if c { a } else { b };
    // OkLab, a step at a time over the lanes ([`oklab`]).
    let mut lms = [[0.0f32; BATCH]; 3];
    for j in 0..BATCH {
        let c = work.map(|p| sel(p[j].is_nan(), 0.0, p[j]));
        for (v, r) in lms.iter_mut().zip(&RGB_TO_LMS) {
            v[j] = r[0] * c[0] + r[1] * c[1] + r[2] * c[2];
        }
    }
    for v in lms.iter_mut().flatten() {
        *v = signed_cbrt(*v);
    }
    let [l, a, b]: [Lanes; 3] = LMS_TO_LAB.map(|r| {
        let mut out = [0.0f32; BATCH];
        for (j, o) in out.iter_mut().enumerate() {
            *o = r[0] * lms[0][j] + r[1] * lms[1][j] + r[2] * lms[2][j];
        }
        out
    });
    // Cubic coefficients per display channel, `p[c][d]`, per lane.
    let mut p = [[[0.0f32; BATCH]; 4]; 3];
    for j in 0..BATCH {
        let alpha = LAB_TO_LMS_.map(|r| r[1] * a[j] + r[2] * b[j]);
        let lj = l[j];
        for (pc, k) in p.iter_mut().zip(lms_to_display) {
            let mut q = [0.0f32; 4];
            for (&kk, &aj) in k.iter().zip(&alpha) {
                q[0] += kk * lj * lj * lj;
                q[1] += kk * 3.0 * lj * lj * aj;
                q[2] += kk * 3.0 * lj * aj * aj;
                q[3] += kk * aj * aj * aj;
            }
            for d in 0..4 {
                pc[d][j] = q[d];
            }
        }
    }
    let at = |c: usize, j: usize, t: f32| {
        let q = &p[c];
        q[0][j] + t * (q[1][j] + t * (q[2][j] + t * q[3][j]))
    };
    let ok = |v: f32| (v >= -1e-6) & (v <= 1.0 + 1e-6);
    let (mut lo, mut hi): (Lanes, Lanes) = ([0.0; BATCH], [1.0; BATCH]);
    for _ in 0..4 {
        for j in 0..BATCH {
            let mid = 0.5 * (lo[j] + hi[j]);
            let inside = ok(at(0, j, mid)) & ok(at(1, j, mid)) & ok(at(2, j, mid));
            lo[j] = sel(inside, mid, lo[j]);
            hi[j] = sel(inside, hi[j], mid);
        }
    }
    let mut t: Lanes = hi;
    for c in 0..3 {
        for j in 0..BATCH {
            let v = at(c, j, hi[j]);
            let bound = sel(v > 1.0, 1.0, 0.0);
            let q = &p[c];
            let mut x = 0.5 * (lo[j] + hi[j]);
            for _ in 0..3 {
                let f = q[0][j] - bound + x * (q[1][j] + x * (q[2][j] + x * q[3][j]));
                let df = q[1][j] + x * (2.0 * q[2][j] + x * 3.0 * q[3][j]);
                let step = sel(df != 0.0, f / df, 0.0);
                x = (x - step).max(lo[j]).min(hi[j]);
            }
            t[j] = t[j].min(sel(v > 1.0 || v < 0.0, x, hi[j]));
        }
    }
    for j in 0..BATCH {
        let inside = ok(at(0, j, t[j])) & ok(at(1, j, t[j])) & ok(at(2, j, t[j]));
        let tj = sel(inside, t[j], lo[j]);
        for (c, o) in out.iter_mut().enumerate() {
            let v = at(c, j, tj).max(0.0).min(1.0);
            o[j] = sel(l[j] > 0.0, sel(l[j] >= 1.0, 1.0, v), 0.0);
        }
    }
}

/// Pixels of a row waiting for the OkLab gamut mapping ([`Finish::row`]).
pub(super) const BATCH: usize = 32;

/// A batch of pixels for [`oklab_into_gamut`]: where in the row, and their
/// working RGB (planar, one lane each; lanes past `len` are computed and
/// ignored).
pub(super) struct Batch {
    pub(super) at: [usize; BATCH],
    pub(super) work: [[f32; BATCH]; 3],
    pub(super) len: usize,
}

impl Batch {
    #[inline(always)]
    pub(super) fn push(&mut self, at: usize, work: [f32; 3]) {
        self.at[self.len] = at;
        for (c, &v) in work.iter().enumerate() {
            self.work[c][self.len] = v;
        }
        self.len += 1;
    }
}

/// Pixels with a channel at or above the peak (what clipping changes).
pub(super) fn count_out_of_range(r: &[f32], g: &[f32], b: &[f32]) -> u64 {
    r.iter().zip(g).zip(b).filter(|((&r, &g), &b)| r > 1.0 || g > 1.0 || b > 1.0).count() as u64
}
