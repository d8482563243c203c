//! A decoded frame in calibrated RGB (cd/m²) with what was learnt on the
//! way (bad pixels, alpha, the file's own calibration), and the memory a
//! frame may take.

use super::*;

/// Largest frame eyetone accepts, in pixels (a header claiming more is
/// rejected before anything is allocated): 2^28 ≈ 16k × 16k.
pub const MAX_PIXELS: usize = 1 << 28;

/// What a run holds at once, which its memory limit is checked against
/// ([`run_bytes`]). [`Default`] is one frame read alone, at the costliest
/// output (16-bit codes with alpha) and with acuity's pyramid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunMemory {
    /// Frames decoded, rendered or encoded at once: each holds its planes
    /// and its file's bytes.
    pub frames_in_flight: usize,
    /// Worker threads: each holds a frame's rows of working space, acuity's
    /// pyramid while it renders, and the codes and PNG of the frame it
    /// renders and encodes.
    pub threads: usize,
    /// Bytes an output code takes: 1 (8-bit PNG) or 2 (16-bit).
    pub code_bytes: u8,
    /// Whether acuity may run (`--acuity` other than off).
    pub acuity: bool,
}

impl Default for RunMemory {
    fn default() -> RunMemory {
        RunMemory { frames_in_flight: 1, threads: 1, code_bytes: 2, acuity: true }
    }
}

/// A run's fixed cost: the program, its libraries, stacks and allocator.
const RUN_BASE_BYTES: u64 = 24 << 20;
/// A frame's luminance and analysis planes, a pixel, beside its f32 planes
/// (4 bytes a channel).
const FRAME_BYTES_A_PIXEL: u64 = 2;
/// A worker's row buffers a column of the frame (decoding, blurring and
/// rendering a row): what makes a wide strip dear.
const ROW_BYTES_A_COLUMN: u64 = 52;

/// Bytes a run of `width × height` frames of `channels` (3, or 4 with alpha
/// kept) read from files of `file_bytes` takes at its peak, at most
/// (`benches/memory_estimate.rs` holds it to measured peaks):
///
/// `24 MiB + N · ((2 + 4 · c) · pixels + file_bytes)`
/// `+ min(threads, N) · (b · c · pixels + png)`
/// `+ threads · (52 · width + acuity's pyramid)`,
///
/// with `N` frames in flight (each with its planes and file), codes and a
/// PNG only on the frames the workers hold, `b` bytes a code, and a PNG as large as its
/// codes or half the file it came from, whichever is smaller (noise in,
/// noise out: a noisy 4K PIZ frame's PNG is 39 % of its file, a noisy 1080p
/// ZIP frame's 50 %). Acuity's pyramid is 12 bytes a pixel of every level,
/// each halving both sides down to one pixel (a third of the frame when
/// square, all of it on a strip). `extra_pixels`: planes held
/// beside the frame's (a data window decoded before it is placed in the
/// display window).
pub fn run_bytes(
    (width, height): (u64, u64),
    extra_pixels: u64,
    file_bytes: u64,
    channels: u8,
    run: &RunMemory,
) -> u64 {
    let pixels = width.saturating_mul(height).saturating_add(extra_pixels);
    let (c, b) = (u64::from(channels), u64::from(run.code_bytes));
    let pixel_bytes = FRAME_BYTES_A_PIXEL + 4 * c;
    let code_bytes = pixels.saturating_mul(b * c);
    let png_bytes = code_bytes.min(file_bytes / 2);
    let per_frame = pixels.saturating_mul(pixel_bytes).saturating_add(file_bytes);
    let per_worker_frame = code_bytes.saturating_add(png_bytes);
    let pyramid = if run.acuity { pyramid_bytes(width, height) } else { 0 };
    let per_thread = width.saturating_mul(ROW_BYTES_A_COLUMN).saturating_add(pyramid);
    let worked = run.threads.min(run.frames_in_flight) as u64;
    RUN_BASE_BYTES
        .saturating_add(per_frame.saturating_mul(run.frames_in_flight as u64))
        .saturating_add(per_worker_frame.saturating_mul(worked))
        .saturating_add(per_thread.saturating_mul(run.threads as u64))
}

/// Bytes of acuity's pyramid over a `width × height` frame: three f32
/// planes at every level, each halving both sides (to one pixel), and its
/// column taps (12 bytes a column a level) when they are tabled.
fn pyramid_bytes(width: u64, height: u64) -> u64 {
    let levels = 64 - u64::from(width.max(height).leading_zeros());
    let planes = (1..=levels).fold(0u64, |sum, e| {
        let level = (width >> e).max(1).saturating_mul((height >> e).max(1));
        sum.saturating_add(level.saturating_mul(12))
    });
    let taps = if levels < height { width.saturating_mul(12 * (levels + 1)) } else { 0 };
    planes.saturating_add(taps)
}

/// Refuses a frame of `width × height` (and `extra_pixels` held beside it)
/// from a file of `file_bytes`, with an alpha channel or not, when a run of
/// them would take more than `opts.memory_limit_bytes`.
pub(crate) fn check_budget(
    (path, number): (&Path, Option<i64>),
    (width, height): (usize, usize),
    extra_pixels: usize,
    (file_bytes, alpha): (usize, bool),
    opts: &ReadOptions,
) -> Result<()> {
    let run = opts.run_memory;
    let channels = if alpha && opts.alpha == AlphaMode::Keep { 4 } else { 3 };
    let size = (width as u64, height as u64);
    let need_bytes = run_bytes(size, extra_pixels as u64, file_bytes as u64, channels, &run);
    match opts.memory_limit_bytes {
        Some(limit_bytes) if need_bytes > limit_bytes => Err(Error::FrameTooLarge {
            path: path.into(),
            frame: FrameLabel(number),
            width,
            height,
            need_bytes,
            limit_bytes,
            frames_in_flight: run.frames_in_flight,
            threads: run.threads,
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_estimate_is_the_readme_formula() {
        // 1000 x 500 RGB frames, 8-bit codes, 1 MB files, 2 threads, 4 in
        // flight, acuity off: 24 MiB + N·((2 + 4c)·px + F)
        // + min(T, N)·(b·c·px + G) + T·52·W, G = min(codes, F/2).
        let (w, h, f) = (1000u64, 500u64, 1_000_000u64);
        let px = w * h;
        let run = |n, t| RunMemory { frames_in_flight: n, threads: t, code_bytes: 1, acuity: false };
        let codes = 3 * px;
        let want = (24 << 20) + 4 * (14 * px + f) + 2 * (codes + codes.min(f / 2)) + 2 * 52 * w;
        assert_eq!(run_bytes((w, h), 0, f, 3, &run(4, 2)), want);
        // A frame more in flight adds its planes and file only: codes and
        // PNGs are the workers'.
        assert_eq!(run_bytes((w, h), 0, f, 3, &run(5, 2)) - want, 14 * px + f);
        // Fewer frames than threads: codes for the frames there are.
        let one = run_bytes((w, h), 0, f, 3, &run(1, 2));
        assert_eq!(one, (24 << 20) + (14 * px + f) + (codes + codes.min(f / 2)) + 2 * 52 * w);
    }
}
