//! Display targets (`--display`): their primaries, transfer functions and
//! default ranges, and gamut mapping, which brings a display-linear colour
//! inside the display's gamut without changing its hue (docs/science.md §9).

use super::{Chromaticities, Mat3};
use serde::{Deserialize, Serialize};

/// The display a run writes for.
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum DisplaySpace {
    /// sRGB (IEC 61966-2-1): Rec.709 primaries, the sRGB curve, 100 cd/m².
    #[default]
    Srgb,
    /// Display P3: P3 primaries, D65, the sRGB curve.
    #[cfg_attr(feature = "cli", value(name = "display-p3"))]
    DisplayP3,
    /// Rec.2100 PQ (SMPTE ST 2084): Rec.2020 primaries, absolute light to 10,000 cd/m².
    #[cfg_attr(feature = "cli", value(name = "rec2100-pq"))]
    Rec2100Pq,
    /// Rec.2100 HLG (ARIB STD-B67), display-referred at the display's peak.
    #[cfg_attr(feature = "cli", value(name = "rec2100-hlg"))]
    Rec2100Hlg,
}

/// A display's transfer function (how its codes give light).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Transfer {
    /// The sRGB curve, relative to the display's peak.
    Srgb,
    /// SMPTE ST 2084 of absolute light, 1.0 = 10,000 cd/m².
    Pq,
    /// The HLG OETF of scene light (the display's OOTF inverted first).
    Hlg,
}

/// PQ's reference peak, cd/m².
pub const PQ_PEAK_CD_M2: f64 = 10_000.0;

impl DisplaySpace {
    /// The name `--display` takes and the report writes.
    pub fn name(self) -> &'static str {
        match self {
            DisplaySpace::Srgb => "srgb",
            DisplaySpace::DisplayP3 => "display-p3",
            DisplaySpace::Rec2100Pq => "rec2100-pq",
            DisplaySpace::Rec2100Hlg => "rec2100-hlg",
        }
    }

    /// The display's primaries and white.
    pub fn primaries(self) -> Chromaticities {
        match self {
            DisplaySpace::Srgb => Chromaticities::REC709,
            DisplaySpace::DisplayP3 => Chromaticities::P3_D65,
            DisplaySpace::Rec2100Pq | DisplaySpace::Rec2100Hlg => Chromaticities::REC2020,
        }
    }

    /// The display's transfer function.
    pub fn transfer(self) -> Transfer {
        match self {
            DisplaySpace::Srgb | DisplaySpace::DisplayP3 => Transfer::Srgb,
            DisplaySpace::Rec2100Pq => Transfer::Pq,
            DisplaySpace::Rec2100Hlg => Transfer::Hlg,
        }
    }

    /// Whether this is a high-dynamic-range display (written at 16 bits by default).
    pub fn is_hdr(self) -> bool {
        self.transfer() != Transfer::Srgb
    }

    /// The display's peak, cd/m², unless `--ld-max` says.
    pub fn default_ld_max_cd_m2(self) -> f64 {
        if self.is_hdr() {
            1000.0
        } else {
            100.0
        }
    }

    /// The display's range (peak over black), unless `--ld-range` says.
    pub fn default_ld_range(self) -> f64 {
        if self.is_hdr() {
            10_000.0
        } else {
            100.0
        }
    }

    /// The PNG `cICP` code points (ITU-T H.273: primaries, transfer,
    /// matrix 0 = RGB, full range), `None` for sRGB, which has its own chunk.
    pub fn cicp(self) -> Option<[u8; 4]> {
        match self {
            DisplaySpace::Srgb => None,
            DisplaySpace::DisplayP3 => Some([12, 13, 0, 1]),
            DisplaySpace::Rec2100Pq => Some([9, 16, 0, 1]),
            DisplaySpace::Rec2100Hlg => Some([9, 18, 0, 1]),
        }
    }

    /// The display a PNG's `cICP` code points name, if one of ours.
    pub fn of_cicp(cicp: [u8; 4]) -> Option<DisplaySpace> {
        [DisplaySpace::DisplayP3, DisplaySpace::Rec2100Pq, DisplaySpace::Rec2100Hlg]
            .into_iter()
            .find(|d| d.cicp().is_some_and(|c| c[..2] == cicp[..2]))
    }

    /// Working (Rec.709) display-linear RGB to the display's primaries;
    /// `None` for sRGB, whose primaries they are.
    pub fn from_working(self) -> Option<Mat3> {
        (self != DisplaySpace::Srgb).then(|| self.primaries().from_rec709())
    }

    /// The display's luminance weights on its own linear RGB.
    pub fn luminance_weights(self) -> [f32; 3] {
        let m = self.primaries().rgb_to_xyz();
        [m[1][0] as f32, m[1][1] as f32, m[1][2] as f32]
    }
}

impl std::fmt::Display for DisplaySpace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What a PNG says about its colour: the display's space, and for an HDR
/// display its luminance range (the `mDCV` chunk).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PngColour {
    /// The display's colour space.
    pub space: DisplaySpace,
    /// The display's peak, cd/m².
    pub peak_cd_m2: f64,
    /// The display's black, cd/m².
    pub black_cd_m2: f64,
}

// Luminances are finite (a display's range), so equality is total.
impl Eq for PngColour {}

impl Default for PngColour {
    fn default() -> Self {
        PngColour { space: DisplaySpace::Srgb, peak_cd_m2: 100.0, black_cd_m2: 1.0 }
    }
}

impl PngColour {
    /// What a PNG's `cICP` and `mDCV` chunks say (sRGB when it has no
    /// `cICP` of ours; an HDR display's peak 1000 cd/m² when it has no `mDCV`).
    pub fn of_png(info: &png::Info<'_>) -> PngColour {
        let space = info
            .coding_independent_code_points
            .and_then(|c| {
                let full = [
                    c.color_primaries,
                    c.transfer_function,
                    c.matrix_coefficients,
                    c.is_video_full_range_image as u8,
                ];
                DisplaySpace::of_cicp(full)
            })
            .unwrap_or(DisplaySpace::Srgb);
        let (peak, black) = match info.mastering_display_color_volume {
            Some(m) => (m.max_luminance as f64 / 10_000.0, m.min_luminance as f64 / 10_000.0),
            None => (space.default_ld_max_cd_m2(), space.default_ld_max_cd_m2() / space.default_ld_range()),
        };
        PngColour { space, peak_cd_m2: peak, black_cd_m2: black }
    }

    /// The PNG chunks (type, data) beyond `sRGB` that name this colour:
    /// `cICP` and, for HDR, `mDCV` (Rec.2020 primaries, D65, the range).
    pub fn chunks(&self) -> Vec<([u8; 4], Vec<u8>)> {
        let Some(cicp) = self.space.cicp() else { return Vec::new() };
        let mut out = vec![(*b"cICP", cicp.to_vec())];
        if self.space.is_hdr() {
            let p = self.space.primaries();
            let mut d = Vec::with_capacity(24);
            for xy in [p.red, p.green, p.blue, p.white] {
                for v in xy {
                    d.extend_from_slice(&((v * 50_000.0).round() as u16).to_be_bytes());
                }
            }
            d.extend_from_slice(
                &((self.peak_cd_m2 * 10_000.0).round().min(u32::MAX as f64) as u32).to_be_bytes(),
            );
            d.extend_from_slice(
                &((self.black_cd_m2 * 10_000.0).round().min(u32::MAX as f64) as u32).to_be_bytes(),
            );
            out.push((*b"mDCV", d));
        }
        out
    }
}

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
const RGB_TO_LMS: [[f32; 3]; 3] = [
    [0.412_221_46, 0.536_332_55, 0.051_445_995],
    [0.211_903_5, 0.680_699_5, 0.107_396_96],
    [0.088_302_46, 0.281_718_85, 0.629_978_7],
];

/// OkLab of the cube roots of LMS.
const LMS_TO_LAB: [[f32; 3]; 3] = [
    [0.210_454_26, 0.793_617_8, -0.004_072_047],
    [1.977_998_5, -2.428_592_2, 0.450_593_7],
    [0.025_904_037, 0.782_771_77, -0.808_675_77],
];

/// The cube root with its sign (a colour outside the spectrum locus has a
/// negative cone response), branch-free so a batch of pixels vectorises: a
/// first guess from the float's bits (the exponent divided by three), then
/// two Halley steps (5 % → 1e-4 → f32's precision). 0 gives about 1e-13.
#[inline(always)]
fn signed_cbrt(v: f32) -> f32 {
    let a = v.abs();
    let mut x = f32::from_bits(a.to_bits() / 3 + 0x2a50_8935);
    for _ in 0..2 {
        let x3 = x * x * x;
        x *= (x3 + 2.0 * a) / (2.0 * x3 + a);
    }
    x.copysign(v)
}

/// OkLab's cone responses `l', m', s'` (cube roots of LMS) of an OkLab colour.
const LAB_TO_LMS_: [[f32; 3]; 3] = [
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

// SMPTE ST 2084's constants.
const M1: f64 = 2610.0 / 16384.0;
const M2: f64 = 2523.0 / 4096.0 * 128.0;
const C1: f64 = 3424.0 / 4096.0;
const C2: f64 = 2413.0 / 4096.0 * 32.0;
const C3: f64 = 2392.0 / 4096.0 * 32.0;

/// The SMPTE ST 2084 (PQ) inverse EOTF: code value in [0, 1] of light `l`
/// relative to 10,000 cd/m².
pub fn pq_encode(l: f64) -> f64 {
    let y = l.clamp(0.0, 1.0).powf(M1);
    ((C1 + C2 * y) / (1.0 + C3 * y)).powf(M2)
}

/// The PQ EOTF: light relative to 10,000 cd/m² of a code value in [0, 1].
pub fn pq_decode(e: f64) -> f64 {
    let p = e.clamp(0.0, 1.0).powf(1.0 / M2);
    ((p - C1).max(0.0) / (C2 - C3 * p)).powf(1.0 / M1)
}

const HLG_A: f64 = 0.178_832_77;
const HLG_B: f64 = 1.0 - 4.0 * HLG_A;
const HLG_C: f64 = 0.559_910_73; // 0.5 − a ln(4a)

/// The HLG OETF (Rec. BT.2100): code value of scene light `e` in [0, 1].
pub fn hlg_oetf(e: f64) -> f64 {
    let e = e.clamp(0.0, 1.0);
    if e <= 1.0 / 12.0 {
        (3.0 * e).sqrt()
    } else {
        HLG_A * (12.0 * e - HLG_B).ln() + HLG_C
    }
}

/// The inverse HLG OETF: scene light of a code value in [0, 1].
pub fn hlg_inverse_oetf(v: f64) -> f64 {
    let v = v.clamp(0.0, 1.0);
    if v <= 0.5 {
        v * v / 3.0
    } else {
        (((v - HLG_C) / HLG_A).exp() + HLG_B) / 12.0
    }
}

/// The HLG system gamma of a display of peak `lw_cd_m2` (BT.2100 note 5e,
/// extended form: 1.2 at 1000 cd/m²).
pub fn hlg_gamma(lw_cd_m2: f64) -> f64 {
    1.2 + 0.42 * (lw_cd_m2.max(1.0) / 1000.0).log10()
}

/// The render stage's last step for one display: display-linear working
/// RGB (1.0 = the peak above the display's black) to the display's
/// primaries, into its gamut, and shaped for its transfer function; what
/// leaves is the quantiser's input ([`Transfer`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Finish {
    /// Working → display primaries, when they differ.
    matrix: Option<[[f32; 3]; 3]>,
    /// OkLab's LMS → display RGB (for the `oklab` gamut mapping).
    lms_to_display: [[f32; 3]; 3],
    /// The display's luminance weights on its own RGB.
    weights: [f32; 3],
    gamut: GamutMapping,
    transfer: Transfer,
    /// Display light of value 0 and of value 1 above it, as a fraction of
    /// the transfer's unit: PQ's 10,000 cd/m², HLG's peak.
    black: f32,
    span: f32,
    /// HLG: the inverse OOTF's exponent `(1 − γ)/γ`.
    hlg_exponent: f32,
}

impl Finish {
    /// The finish for `space` at peak `ld_max_cd_m2`, whose curve puts
    /// display value 0 at `black_cd_m2`.
    pub(crate) fn new(
        space: DisplaySpace,
        gamut: GamutMapping,
        ld_max_cd_m2: f64,
        black_cd_m2: f64,
    ) -> Finish {
        let m = space.from_working();
        let unit = match space.transfer() {
            Transfer::Srgb => 1.0,
            Transfer::Pq => PQ_PEAK_CD_M2,
            Transfer::Hlg => ld_max_cd_m2,
        };
        let (black, span) = match space.transfer() {
            Transfer::Srgb => (0.0, 1.0),
            _ => (black_cd_m2 / unit, (ld_max_cd_m2 - black_cd_m2) / unit),
        };
        let g = hlg_gamma(ld_max_cd_m2);
        let matrix = m.map(|m| m.map(|r| r.map(|v| v as f32)));
        let lms_to_display = match &matrix {
            Some(d) => [0, 1, 2].map(|i| [0, 1, 2].map(|j| (0..3).map(|k| d[i][k] * LMS_TO_RGB[k][j]).sum())),
            None => LMS_TO_RGB,
        };
        Finish {
            matrix,
            lms_to_display,
            weights: space.luminance_weights(),
            gamut,
            transfer: space.transfer(),
            black: black as f32,
            span: span as f32,
            hlg_exponent: ((1.0 - g) / g) as f32,
        }
    }

    /// The transfer function the values leave for.
    pub(crate) fn transfer(&self) -> Transfer {
        self.transfer
    }

    /// Finishes one row: `r, g, b` (working RGB, before the curve's scale)
    /// times each pixel's scale `k`, in place. Every value leaves finite,
    /// +0 or positive. Returns how many pixels gamut mapping moved.
    #[inline(always)]
    pub(crate) fn row(&self, r: &mut [f32], g: &mut [f32], b: &mut [f32], k: &[f32]) -> u64 {
        // sRGB with every channel in range: the loop the quantiser's clean
        // path has always had (NaN to +0), bit for bit.
        let clean = |c: f32, k: f32| {
            let v = c.max(0.0) * k;
            if v > 0.0 {
                v
            } else {
                0.0
            }
        };
        if self.matrix.is_none() && self.gamut == GamutMapping::Clip {
            for (((r, g), b), &k) in r.iter_mut().zip(g.iter_mut()).zip(b.iter_mut()).zip(k) {
                *r = clean(*r, k);
                *g = clean(*g, k);
                *b = clean(*b, k);
            }
            return count_out_of_range(r, g, b);
        }
        let mut moved = 0u64;
        // Pixels for the OkLab mapping wait in a batch, which is mapped
        // eight lanes at a time and then written back.
        let mut batch = Batch { at: [0; BATCH], work: [[0.0; BATCH]; 3], len: 0 };
        for i in 0..k.len().min(r.len()).min(g.len()).min(b.len()) {
            let work = [r[i] * k[i], g[i] * k[i], b[i] * k[i]];
            let mut px = work;
            if let Some(m) = &self.matrix {
                px = [0, 1, 2].map(|i| m[i][0] * px[0] + m[i][1] * px[1] + m[i][2] * px[2]);
            }
            let out = !(px.iter().all(|v| (0.0..=1.0).contains(v)));
            if out {
                moved += 1;
                px = match self.gamut {
                    GamutMapping::Oklab => {
                        batch.push(i, work);
                        if batch.len == BATCH {
                            self.flush(&mut batch, [&mut *r, &mut *g, &mut *b]);
                        }
                        continue;
                    }
                    GamutMapping::Desaturate => {
                        desaturate_into_gamut(&mut px, self.weights);
                        px
                    }
                    GamutMapping::Clip => px.map(|v| if v > 0.0 { v.min(1.0) } else { 0.0 }),
                };
            }
            [r[i], g[i], b[i]] = self.shape(px);
        }
        self.flush(&mut batch, [r, g, b]);
        moved
    }

    /// Maps the batch's pixels into the gamut and writes them, shaped, to
    /// their places in the row; empties the batch.
    #[inline(always)]
    fn flush(&self, batch: &mut Batch, [r, g, b]: [&mut [f32]; 3]) {
        if batch.len == 0 {
            return;
        }
        let mut mapped = [[0.0f32; BATCH]; 3];
        oklab_into_gamut_batch(&batch.work, &self.lms_to_display, &mut mapped);
        for (lane, &i) in batch.at[..batch.len].iter().enumerate() {
            [r[i], g[i], b[i]] = self.shape([mapped[0][lane], mapped[1][lane], mapped[2][lane]]);
        }
        batch.len = 0;
    }

    /// A pixel in the display's gamut, 1.0 = the peak, as the transfer's quantiser takes it.
    #[inline(always)]
    fn shape(&self, px: [f32; 3]) -> [f32; 3] {
        let plus = |v: f32| if v > 0.0 { v } else { 0.0 };
        match self.transfer {
            Transfer::Srgb => px.map(plus),
            Transfer::Pq => px.map(|v| plus(self.black + v * self.span)),
            Transfer::Hlg => {
                let f = px.map(|v| plus(self.black + v * self.span));
                let yd = self.weights[0] * f[0] + self.weights[1] * f[1] + self.weights[2] * f[2];
                let s = if yd > 0.0 { yd.powf(self.hlg_exponent) } else { 0.0 };
                f.map(|v| plus(v * s))
            }
        }
    }
}

/// [`oklab_into_gamut`] of a batch of pixels, planar: each step a loop
/// over the lanes, which the compiler vectorises (the per-pixel function
/// does not, its steps being three-element arrays). Same arithmetic, same
/// results.
// `&` of comparisons and `max`/`min` (a NaN goes to the bound), not
// `contains`, `||` or `clamp`: branch-free, so the lanes vectorise.
#[allow(clippy::manual_range_contains, clippy::manual_clamp, clippy::needless_range_loop)]
#[inline(always)]
fn oklab_into_gamut_batch(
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
const BATCH: usize = 32;

/// A batch of pixels for [`oklab_into_gamut`]: where in the row, and their
/// working RGB (planar, one lane each; lanes past `len` are computed and
/// ignored).
struct Batch {
    at: [usize; BATCH],
    work: [[f32; BATCH]; 3],
    len: usize,
}

impl Batch {
    #[inline(always)]
    fn push(&mut self, at: usize, work: [f32; 3]) {
        self.at[self.len] = at;
        for (c, &v) in work.iter().enumerate() {
            self.work[c][self.len] = v;
        }
        self.len += 1;
    }
}

/// Pixels with a channel at or above the peak (what clipping changes).
fn count_out_of_range(r: &[f32], g: &[f32], b: &[f32]) -> u64 {
    r.iter().zip(g).zip(b).filter(|((&r, &g), &b)| r > 1.0 || g > 1.0 || b > 1.0).count() as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pq_and_hlg_known_values_and_round_trips() {
        // ST 2084: 100 cd/m² ↔ 0.5081, 1000 ↔ 0.7518, 10,000 ↔ 1.
        assert!((pq_encode(0.01) - 0.508_078).abs() < 1e-5, "{}", pq_encode(0.01));
        assert!((pq_encode(0.1) - 0.751_827).abs() < 1e-5, "{}", pq_encode(0.1));
        assert!((pq_encode(1.0) - 1.0).abs() < 1e-12);
        // BT.2100 HLG: E = 1/12 ↔ 0.5, E = 1 ↔ 1.
        assert!((hlg_oetf(1.0 / 12.0) - 0.5).abs() < 1e-12);
        assert!((hlg_oetf(1.0) - 1.0).abs() < 1e-6, "{}", hlg_oetf(1.0));
        for i in 0..=200 {
            let v = i as f64 / 200.0;
            assert!((pq_encode(pq_decode(v)) - v).abs() < 1e-6, "{v}");
            assert!((hlg_oetf(hlg_inverse_oetf(v)) - v).abs() < 1e-6, "{v}");
        }
        assert!((hlg_gamma(1000.0) - 1.2).abs() < 1e-12);
    }

    #[test]
    fn desaturating_keeps_luminance_and_the_line_to_grey() {
        let w = DisplaySpace::Srgb.luminance_weights();
        let mut px = [1.8f32, 0.3, 0.1];
        let y0 = w[0] * px[0] + w[1] * px[1] + w[2] * px[2];
        assert!(desaturate_into_gamut(&mut px, w));
        let y1 = w[0] * px[0] + w[1] * px[1] + w[2] * px[2];
        assert!((y0 - y1).abs() < 1e-6, "{y0} {y1}");
        assert!((px[0] - 1.0).abs() < 1e-6, "{px:?}");
        // The same direction from grey: (c − y) scaled by one t.
        let t = (px[1] - y0) / (0.3 - y0);
        assert!(((px[2] - y0) / (0.1 - y0) - t).abs() < 1e-5);
        // In gamut: untouched, to the bit.
        let mut inside = [0.25f32, 1.0, 0.0];
        assert!(!desaturate_into_gamut(&mut inside, w));
        assert_eq!(inside, [0.25, 1.0, 0.0]);
        // Negative channels (a wide-gamut colour) and over-bright pixels.
        let mut neg = [-0.1f32, 0.5, 0.2];
        assert!(desaturate_into_gamut(&mut neg, w));
        assert!(neg.iter().all(|&v| (0.0..=1.0).contains(&v)) && neg[0].abs() < 1e-6, "{neg:?}");
        let mut bright = [3.0f32, 2.0, 2.0];
        assert!(desaturate_into_gamut(&mut bright, w));
        assert_eq!(bright, [1.0; 3]);
        let mut nan = [f32::NAN, -1.0, 0.0];
        desaturate_into_gamut(&mut nan, w);
        assert_eq!(nan, [0.0; 3]);
    }

    #[test]
    fn oklab_mapping_keeps_lightness_and_hue_and_lands_on_the_gamut() {
        let mut raw = crate::testing::xorshift(0x9e37_79b9_7f4a_7c15);
        let mut next = move || (raw() >> 40) as f32 / (1u64 << 24) as f32;
        for space in [DisplaySpace::Srgb, DisplaySpace::DisplayP3, DisplaySpace::Rec2100Pq] {
            let finish = Finish::new(space, GamutMapping::Oklab, 100.0, 0.0);
            let to_disp = |c: [f32; 3]| match &finish.matrix {
                Some(m) => [0, 1, 2].map(|i| m[i][0] * c[0] + m[i][1] * c[1] + m[i][2] * c[2]),
                None => c,
            };
            let mut moved = 0;
            for _ in 0..2000 {
                // Saturated colours, some past the peak, some outside the gamut.
                let c = [next() * 2.0 - 0.3, next() * 1.5 - 0.2, next() * 2.0 - 0.3];
                let lab = oklab(c);
                if !(lab[0] > 0.05 && lab[0] < 0.98) || to_disp(c).iter().all(|v| (0.0..=1.0).contains(v)) {
                    continue;
                }
                moved += 1;
                let got = oklab_into_gamut(c, &finish.lms_to_display);
                assert!(got.iter().all(|v| (0.0..=1.0).contains(v)), "{space}: {got:?}");
                // Back to Rec.709 and OkLab: same lightness, same hue, less chroma.
                let inv = crate::colour::invert3(&space.primaries().from_rec709()).unwrap();
                let back = [0, 1, 2].map(|i| (0..3).map(|k| inv[i][k] as f32 * got[k]).sum::<f32>());
                let lab2 = oklab(back);
                assert!((lab2[0] - lab[0]).abs() < 2e-3, "{space}: L {} → {}", lab[0], lab2[0]);
                let (c1, c2) = (lab[1].hypot(lab[2]), lab2[1].hypot(lab2[2]));
                assert!(c2 <= c1 + 1e-3, "{space}: chroma {c1} → {c2}");
                if c2 > 0.02 {
                    let dh = (lab2[2].atan2(lab2[1]) - lab[2].atan2(lab[1])).abs().to_degrees();
                    assert!(dh.min(360.0 - dh) < 0.5, "{space}: hue moved {dh}°");
                }
                // On the gamut's edge: a little more chroma would leave it.
                let more = oklab_to_rgb([lab2[0], lab2[1] * 1.02, lab2[2] * 1.02]);
                let out = to_disp(more).iter().any(|v| !(-1e-6..=1.0 + 1e-6).contains(v));
                assert!(out || c2 < 0.02, "{space}: {got:?} is inside, not on the edge");
            }
            assert!(moved > 200, "{space}: {moved} colours tried");
        }
    }

    #[test]
    fn the_batch_mapping_gives_the_per_pixel_mapping() {
        let mut raw = crate::testing::xorshift(0x2545_f491_4f6c_dd1d);
        let mut next = move || (raw() >> 40) as f32 / (1u64 << 24) as f32;
        for space in [DisplaySpace::Srgb, DisplaySpace::Rec2100Hlg] {
            let finish = Finish::new(space, GamutMapping::Oklab, 1000.0, 0.1);
            for _ in 0..50 {
                let mut work = [[0.0f32; BATCH]; 3];
                for c in work.iter_mut().flatten() {
                    *c = next() * 3.0 - 0.5;
                }
                work[0][3] = f32::NAN;
                let mut batch = [[0.0f32; BATCH]; 3];
                oklab_into_gamut_batch(&work, &finish.lms_to_display, &mut batch);
                for j in 0..BATCH {
                    let one = oklab_into_gamut([work[0][j], work[1][j], work[2][j]], &finish.lms_to_display);
                    for c in 0..3 {
                        assert!(
                            (one[c] - batch[c][j]).abs() <= 1e-6,
                            "{space} lane {j}: {one:?} vs {}",
                            batch[c][j]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn cicp_code_points_name_their_displays() {
        for d in [DisplaySpace::DisplayP3, DisplaySpace::Rec2100Pq, DisplaySpace::Rec2100Hlg] {
            assert_eq!(DisplaySpace::of_cicp(d.cicp().unwrap()), Some(d));
        }
        assert_eq!(DisplaySpace::of_cicp([1, 13, 0, 1]), None);
    }
}
