//! A decoded frame in calibrated RGB (cd/m²) with what was learnt on the
//! way (bad pixels, alpha, the file's own calibration), and the memory a
//! frame may take.

use super::*;

/// Largest frame eyetone accepts, in pixels (a header claiming more is
/// rejected before anything is allocated): 2^28 ≈ 16k × 16k.
pub const MAX_PIXELS: usize = 1 << 28;

/// Bytes a decoded frame of `width × height` takes: three f32 planes,
/// alpha, and the luminance plane or pyramid level that rendering adds (20
/// a pixel), and acuity's column taps: 12 bytes a column for each pyramid
/// level, a level for each halving of the larger side. On a wide strip the
/// taps outweigh the frame.
pub fn frame_bytes(width: u64, height: u64) -> u64 {
    let levels = 65 - u64::from(width.max(height).max(1).leading_zeros());
    let taps = width.saturating_mul(12).saturating_mul(levels);
    width.saturating_mul(height).saturating_mul(20).saturating_add(taps)
}

/// Refuses a frame of `width × height` over `opts.max_frame_bytes`.
pub(crate) fn check_budget(
    path: &Path,
    number: Option<i64>,
    (width, height): (usize, usize),
    opts: &ReadOptions,
) -> Result<()> {
    let need_bytes = frame_bytes(width as u64, height as u64);
    match opts.max_frame_bytes {
        Some(limit_bytes) if need_bytes > limit_bytes => Err(Error::FrameTooLarge {
            path: path.into(),
            frame: FrameLabel(number),
            width,
            height,
            need_bytes,
            limit_bytes,
        }),
        _ => Ok(()),
    }
}

/// What to do with an input's alpha channel.
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum AlphaMode {
    /// Read it and write RGBA PNGs with straight alpha.
    #[default]
    Keep,
    /// Ignore it: the premultiplied colour, as over black, in RGB PNGs.
    Drop,
}

/// Pixels that were not finite or negative and were set to 0.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct BadPixels {
    /// Pixels with a NaN channel.
    pub nan: u64,
    /// Pixels with an infinite channel.
    pub inf: u64,
    /// Pixels with a negative channel.
    pub negative: u64,
}

/// One decoded frame, scene-linear Rec.709 in cd/m², row 0 at the top.
#[derive(Debug, Clone)]
pub struct Frame {
    /// Frame number (from the file name), if any.
    pub number: Option<i64>,
    /// The file it came from.
    pub path: PathBuf,
    /// Width in pixels (the display window).
    pub width: usize,
    /// Height in pixels (the display window).
    pub height: usize,
    /// Red, green and blue planes: scene-linear Rec.709, cd/m², finite and ≥ 0.
    pub rgb: [Vec<f32>; 3],
    /// Photopic luminance, cd/m², finite and ≥ 0 (from the file's own
    /// primaries); empty when it went row by row to a [`RowSink`]
    /// ([`decode_frame_streamed`]).
    pub lum_cd_m2: Vec<f32>,
    /// Weights giving normalised scotopic luminance from the Rec.709 planes.
    pub scotopic_weights: [f32; 3],
    /// The colour space the frame was read in, where that came from, and
    /// the adaptation of its white to the display's.
    pub colour: InputColour,
    /// The file's `framesPerSecond` attribute, if it has one.
    pub fps: Option<f64>,
    /// Pixels that were sanitised to 0.
    pub bad: BadPixels,
    /// Alpha (coverage), in [0, 1], when the file has it and
    /// [`ReadOptions::alpha`] keeps it. The colour planes are then
    /// premultiplied by it, as OpenEXR stores them: the image over black,
    /// which is what the statistics see.
    pub alpha: Option<Vec<f32>>,
    /// The file's alpha was all zero while the frame holds light, so it was
    /// left out (the frame is written opaque).
    pub alpha_ignored: bool,
    /// The calibration the frame was scaled with.
    pub calibration: Calibration,
    /// XXH3-64 of the file's bytes (0 for a frame made in memory): what the
    /// farm's `render` checks a state file's frames by.
    pub content_hash: u64,
    /// The file's own calibration (an EXR's `whiteLuminance`, Radiance's
    /// 179 lm/W), whether or not it was used.
    pub file_nits_per_unit: Option<f64>,
}

impl Frame {
    /// Builds a frame from linear RGB in the given primaries, in units of the
    /// input (scaled by `nits_per_unit`), sanitising every channel.
    pub fn from_rgb(
        number: Option<i64>,
        path: PathBuf,
        width: usize,
        height: usize,
        rgb: [Vec<f32>; 3],
        primaries: &Chromaticities,
        nits_per_unit: f64,
    ) -> Frame {
        let colour = InputColour::new(*primaries);
        Frame::from_rgb_in(number, path, width, height, rgb, &colour, nits_per_unit, Buffers::FRESH, None)
    }

    /// Gives the frame a premultiplied alpha plane (as OpenEXR stores it),
    /// clamped to [0, 1] with NaN as 0. An alpha of zeros over a frame with
    /// light in it covers nothing (a photograph's unused channel): as
    /// straight alpha it would make the whole frame invisible, so it is
    /// dropped and [`Frame::alpha_ignored`] set.
    pub fn set_alpha(&mut self, mut alpha: Vec<f32>) {
        for v in alpha.iter_mut() {
            *v = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
        }
        if alpha.iter().all(|&v| v == 0.0) && self.rgb.iter().any(|p| p.iter().any(|&v| v > 0.0)) {
            self.alpha = None;
            self.alpha_ignored = true;
        } else {
            self.alpha = Some(alpha);
        }
    }

    /// [`Frame::from_rgb`] read as `colour` says, taking the luminance
    /// plane's memory from `pool`, or handing each row of luminance to
    /// `rows` and keeping no plane.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn from_rgb_in(
        number: Option<i64>,
        path: PathBuf,
        width: usize,
        height: usize,
        rgb: [Vec<f32>; 3],
        colour: &InputColour,
        nits_per_unit: f64,
        pool: Buffers<'_, f32>,
        rows: Option<RowSink<'_>>,
    ) -> Frame {
        let cal = RowCalibrator::new(width, height, colour, nits_per_unit, pool, rows);
        Frame::calibrated(number, path, rgb, colour, nits_per_unit, cal)
    }

    /// A frame of `rgb` whose rows `cal` calibrates (those it has not yet).
    pub(super) fn calibrated(
        number: Option<i64>,
        path: PathBuf,
        mut rgb: [Vec<f32>; 3],
        colour: &InputColour,
        nits_per_unit: f64,
        mut cal: RowCalibrator<'_>,
    ) -> Frame {
        let (width, height) = (cal.width, cal.height);
        debug_assert!(rgb.iter().all(|p| p.len() == width * height));
        let [r, g, b] = &mut rgb;
        cal.advance([r, g, b], height);
        let (lum, bad) = (cal.lum, cal.bad);
        Frame {
            number,
            path,
            width,
            height,
            rgb,
            lum_cd_m2: if cal.sink.is_some() { Vec::new() } else { lum },
            scotopic_weights: cal.scotopic_weights,
            colour: *colour,
            fps: None,
            bad,
            alpha: None,
            alpha_ignored: false,
            calibration: Calibration::resolve(Some(nits_per_unit), None),
            content_hash: 0,
            file_nits_per_unit: None,
        }
    }
}
