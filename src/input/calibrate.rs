//! Calibration: the file's values to cd/m² (an option, the file's own
//! factor, or the assumed one), bad samples made safe and counted, each row
//! calibrated as its block arrives while it is in cache.

use super::*;

/// cd/m² taken for 1.0 of a relative EXR (one with no `whiteLuminance`
/// and no `--nits-per-unit`): SDR reference white, as `ffmpeg`'s tone
/// mapping takes it. Renders and photographs merged to HDR are relative.
pub const ASSUMED_NITS_PER_UNIT: f64 = 100.0;

/// cd/m² per unit of a Radiance picture: its luminous efficacy, 179 lm/W
/// (the picture's `EXPOSURE` lines are divided out on decoding, as pcond does).
pub const RADIANCE_NITS_PER_UNIT: f64 = 179.0;

/// Where a calibration came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CalibrationSource {
    /// `--nits-per-unit` (or [`ReadOptions::nits_per_unit`]).
    Option,
    /// The file: an EXR's `whiteLuminance`, or Radiance's 179 lm/W.
    File,
    /// Neither: [`ASSUMED_NITS_PER_UNIT`].
    Assumed,
}

/// The cd/m² of one unit of a file's values, and where that came from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// cd/m² per unit.
    pub nits_per_unit: f64,
    /// Where it came from.
    pub source: CalibrationSource,
}

impl Calibration {
    /// The option if given, else the file's own value, else the assumption.
    pub fn resolve(option: Option<f64>, file: Option<f64>) -> Calibration {
        match (option, file) {
            (Some(v), _) => Calibration { nits_per_unit: v, source: CalibrationSource::Option },
            (None, Some(v)) => Calibration { nits_per_unit: v, source: CalibrationSource::File },
            (None, None) => {
                Calibration { nits_per_unit: ASSUMED_NITS_PER_UNIT, source: CalibrationSource::Assumed }
            }
        }
    }
}

/// Calibrates a frame's rows in order and takes their luminance, handing
/// each row to a [`RowSink`] or keeping a plane: after decoding
/// ([`Frame::from_rgb_in`]), or, for an EXR whose blocks arrive in row
/// order, block by block while their rows are still in cache (one pass over
/// the frame's planes from memory fewer, `exr_file`).
pub(crate) struct RowCalibrator<'s> {
    pub(super) width: usize,
    pub(super) height: usize,
    pub(super) to709: Option<[[f64; 3]; 3]>,
    pub(super) wy: [f32; 3],
    pub(super) scotopic_weights: [f32; 3],
    pub(super) scale: f32,
    /// Rows calibrated so far.
    pub(super) done: usize,
    /// The luminance plane, or one row when there is a sink.
    pub(super) lum: Vec<f32>,
    pub(super) sink: Option<RowSink<'s>>,
    pub(super) bad: BadPixels,
    /// Rows with AVX2 when the CPU has it.
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    pub(super) avx2: Option<crate::simd::Avx2>,
}

impl<'s> RowCalibrator<'s> {
    pub(super) fn new(
        width: usize,
        height: usize,
        colour: &InputColour,
        nits_per_unit: f64,
        pool: Buffers<'_, f32>,
        sink: Option<RowSink<'s>>,
    ) -> RowCalibrator<'s> {
        let conv = colour.conversion();
        // Every row is written before it is read: into the plane, or into
        // the one row handed to the sink.
        let lum = if sink.is_some() { vec![0.0; width] } else { pool.take_overwritten(width * height, 0.0) };
        RowCalibrator {
            width,
            height,
            to709: conv.to_working,
            wy: conv.wy,
            scotopic_weights: conv.scotopic_weights,
            scale: nits_per_unit as f32,
            done: 0,
            lum,
            sink,
            bad: BadPixels::default(),
            avx2: crate::simd::Avx2::detect(),
        }
    }

    /// Calibrates the rows from the last one done up to `upto` (exclusive)
    /// of the planes, which must be final up to there.
    pub(crate) fn advance(&mut self, [r, g, b]: [&mut [f32]; 3], upto: usize) {
        let w = self.width;
        let calibrate = Calibrate { wy: self.wy, scale: self.scale, to709: self.to709.as_ref() };
        for y in self.done..upto.min(self.height) {
            let at = y * w..(y + 1) * w;
            let lum_row = if self.sink.is_some() { &mut self.lum[..] } else { &mut self.lum[at.clone()] };
            let [r, g, b] = [&mut r[at.clone()], &mut g[at.clone()], &mut b[at]];
            #[cfg(target_arch = "x86_64")]
            if self.avx2.is_some() {
                // SAFETY: the `Avx2` token proves the CPU has AVX2.
                #[allow(unsafe_code)]
                unsafe {
                    calibrate.row_avx2([&mut *r, &mut *g, &mut *b], lum_row, &mut self.bad)
                };
            } else {
                calibrate.row([&mut *r, &mut *g, &mut *b], lum_row, &mut self.bad);
            }
            #[cfg(not(target_arch = "x86_64"))]
            calibrate.row([&mut *r, &mut *g, &mut *b], lum_row, &mut self.bad);
            if let Some(sink) = self.sink.as_mut() {
                sink(y, lum_row, [r, g, b]);
            }
            self.done = y + 1;
        }
    }
}

/// A decoder's way to the [`RowCalibrator`] of the frame it decodes (the
/// EXR block reader's; a trait object, so [`DecodeJob`] needs no lifetime
/// of the sink's).
pub(crate) trait RowsOnArrival {
    /// Starts calibrating a frame of this size, colour and calibration
    /// as its rows arrive; `false` if that cannot be done (started before).
    fn start(&self, width: usize, height: usize, colour: &InputColour, nits_per_unit: f64) -> bool;
    /// Calibrates rows up to `upto` of the (final) planes (all of them,
    /// once started).
    fn advance(&self, rgb: [&mut [f32]; 3], upto: usize);
}

/// The [`RowsOnArrival`] of one [`decode`]: the sink until a decoder starts,
/// then the calibrator.
pub(super) struct CalibrationOnArrival<'s, 'p> {
    pub(super) sink: Option<RowSink<'s>>,
    pub(super) pool: Buffers<'p, f32>,
    pub(super) cal: Option<RowCalibrator<'s>>,
}

impl RowsOnArrival for std::cell::RefCell<CalibrationOnArrival<'_, '_>> {
    fn start(&self, width: usize, height: usize, colour: &InputColour, nits_per_unit: f64) -> bool {
        let mut e = self.borrow_mut();
        if e.cal.is_some() {
            return false;
        }
        let sink = e.sink.take();
        e.cal = Some(RowCalibrator::new(width, height, colour, nits_per_unit, e.pool, sink));
        true
    }

    fn advance(&self, rgb: [&mut [f32]; 3], upto: usize) {
        if let Some(c) = self.borrow_mut().cal.as_mut() {
            c.advance(rgb, upto);
        }
    }
}

/// How a [`RowCalibrator`] calibrates a row and takes its luminance.
pub(super) struct Calibrate<'a> {
    /// Photopic luminance weights on the file's RGB.
    pub(super) wy: [f32; 3],
    /// cd/m² per unit.
    pub(super) scale: f32,
    /// To Rec.709 from the file's primaries, when they differ.
    pub(super) to709: Option<&'a [[f64; 3]; 3]>,
}

impl Calibrate<'_> {
    /// Calibrates one row in place and writes its luminance. Most rows hold
    /// only finite, non-negative values that stay finite when calibrated:
    /// those take a branch-free loop the compiler vectorises; the rest go
    /// pixel by pixel ([`sanitise_row`]).
    #[inline(always)]
    pub(super) fn row(&self, [r, g, b]: [&mut [f32]; 3], lum_row: &mut [f32], bad: &mut BadPixels) {
        let (wy, scale) = (self.wy, self.scale);
        let max_bits =
            [&*r, &*g, &*b].iter().map(|p| p.iter().fold(0u32, |m, v| m.max(v.to_bits()))).max().unwrap_or(0);
        // Bits below +∞'s order exactly the non-negative finite floats (−0 excluded).
        let clean = max_bits < f32::INFINITY.to_bits() && (f32::from_bits(max_bits) * scale).is_finite();
        if clean && self.to709.is_none() && scale == 1.0 {
            // Nothing to write back: a pass over the planes saved.
            for i in 0..lum_row.len() {
                lum_row[i] = wy[0] * r[i] + wy[1] * g[i] + wy[2] * b[i];
            }
        } else if clean && self.to709.is_none() {
            for i in 0..lum_row.len() {
                let px = [r[i] * scale, g[i] * scale, b[i] * scale];
                lum_row[i] = wy[0] * px[0] + wy[1] * px[1] + wy[2] * px[2];
                r[i] = px[0];
                g[i] = px[1];
                b[i] = px[2];
            }
        } else {
            sanitise_row([r, g, b], lum_row, wy, scale, self.to709, bad);
        }
    }

    /// [`Calibrate::row`] compiled with AVX2: eight lanes, and an unsigned
    /// maximum in one instruction (baseline SSE2 has none); the same bits.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    pub(super) fn row_avx2(&self, row: [&mut [f32]; 3], lum_row: &mut [f32], bad: &mut BadPixels) {
        self.row(row, lum_row, bad)
    }
}

/// One row the fast paths cannot take, pixel by pixel: NaN, ±∞ and
/// negative samples (and values the calibration overflows) become 0 and are
/// counted, the rest are calibrated by `scale` and converted to Rec.709 by
/// `to709`; `lum_row` gets the photopic luminance (weights `wy`).
#[inline]
pub(super) fn sanitise_row(
    [r, g, b]: [&mut [f32]; 3],
    lum_row: &mut [f32],
    wy: [f32; 3],
    scale: f32,
    to709: Option<&[[f64; 3]; 3]>,
    bad: &mut BadPixels,
) {
    for i in 0..lum_row.len() {
        let mut px = [r[i], g[i], b[i]];
        let (mut nan, mut inf, mut neg) = (false, false, false);
        for c in px.iter_mut() {
            if c.is_nan() {
                nan = true;
                *c = 0.0;
            } else if c.is_infinite() {
                inf = true;
                *c = 0.0;
            } else if *c < 0.0 {
                neg = true;
                *c = 0.0;
            }
            *c *= scale;
            if !c.is_finite() {
                // A huge finite value times the calibration overflowed.
                inf = true;
                *c = 0.0;
            }
        }
        bad.nan += nan as u64;
        bad.inf += inf as u64;
        bad.negative += neg as u64;
        lum_row[i] = wy[0] * px[0] + wy[1] * px[1] + wy[2] * px[2];
        if let Some(m) = to709 {
            let v = crate::colour::mul3v(m, &[px[0] as f64, px[1] as f64, px[2] as f64]);
            px = [v[0] as f32, v[1] as f32, v[2] as f32];
        }
        r[i] = px[0];
        g[i] = px[1];
        b[i] = px[2];
    }
}
