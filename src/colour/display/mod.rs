//! Display targets (`--display`): their primaries, transfer functions and
//! default ranges, and gamut mapping, which brings a display-linear colour
//! inside the display's gamut without changing its hue (docs/science.md §9).

use super::{Chromaticities, Mat3};
use serde::{Deserialize, Serialize};

mod gamut;
use gamut::{count_out_of_range, oklab_into_gamut_batch, Batch, BATCH};
pub use gamut::{desaturate_into_gamut, oklab, oklab_into_gamut, oklab_to_rgb, GamutMapping, LMS_TO_RGB};

mod transfer;
pub use transfer::{hlg_gamma, hlg_inverse_oetf, hlg_oetf, pq_decode, pq_encode, Transfer, PQ_PEAK_CD_M2};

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
