//! Input: frame sequences (patterns, folders, ranges) and the EXR and Radiance
//! HDR decoders that turn one file into a [`Frame`] in absolute cd/m².
//!
//! Every frame leaves this module in the same form: planar scene-linear
//! Rec.709 RGB scaled to cd/m², its photopic luminance, and counts of the
//! pixels that had to be sanitised (NaN, ±Inf and negatives become 0, as
//! docs/science.md §0 asks, before any statistic sees them).

mod exr_codec;
mod exr_file;
mod hdr;
pub mod sequence;

pub use sequence::{FrameRange, Sequence, SequenceFrame};

use crate::buffers::{Buffers, Recycler};
use crate::colour::{Chromaticities, InputColour, InputSpace, WhiteBalance};
use crate::error::{Error, FrameLabel, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

mod frame;
pub(crate) use frame::check_budget;
pub use frame::{run_bytes, AlphaMode, BadPixels, Frame, RunMemory, MAX_PIXELS};

mod calibrate;
use calibrate::CalibrationOnArrival;
pub use calibrate::{Calibration, CalibrationSource, ASSUMED_NITS_PER_UNIT, RADIANCE_NITS_PER_UNIT};
pub(crate) use calibrate::{RowCalibrator, RowsOnArrival};

/// How to read input files.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ReadOptions {
    /// cd/m² per unit of input; `None` takes the file's own calibration (an
    /// EXR's `whiteLuminance`, Radiance's 179 lm/W), and for a relative EXR
    /// [`ASSUMED_NITS_PER_UNIT`] ([`Calibration::resolve`]).
    pub nits_per_unit: Option<f64>,
    /// Layer (EXR part name, view or channel prefix) to read; `None` = the first RGB or Y layer.
    pub layer: Option<String>,
    /// Whether an EXR's alpha channel (`A` of the layer) is read and written.
    #[serde(default)]
    pub alpha: AlphaMode,
    /// Refuse a frame when a run of frames like it ([`run_bytes`] of
    /// `run_memory`) would take more than this many bytes, from its header,
    /// before anything is allocated (`None`: no limit but [`MAX_PIXELS`]).
    /// The binary sets it from `--memory-limit`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub memory_limit_bytes: Option<u64>,
    /// What the run holds at once, which the limit is checked against: set
    /// by [`crate::map`] from its threads and options; one frame alone for
    /// [`read_frame`].
    #[serde(skip)]
    pub run_memory: RunMemory,
    /// The colour space frames are read in, over the file's own (`None`:
    /// the file's, else the format's standard).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input_space: Option<InputSpace>,
    /// The adaptation of the input's white to the display's.
    #[serde(default)]
    pub white_balance: WhiteBalance,
}

impl ReadOptions {
    /// These options, checked against what a run of `run` holds.
    pub fn for_run(&self, run: RunMemory) -> ReadOptions {
        ReadOptions { run_memory: run, ..self.clone() }
    }

    /// The colour a frame is read in: the option's space, the file's, or
    /// the format's `standard`.
    pub(crate) fn colour(&self, file: crate::colour::FileSpace, standard: Chromaticities) -> InputColour {
        InputColour::resolve(file, standard, self.input_space, self.white_balance)
    }
}

/// XXH3-64 of a file's bytes, a fingerprint of what a frame was made from
/// (not a cryptographic hash: it catches a changed file, not a forged one).
pub fn content_hash(bytes: &[u8]) -> u64 {
    xxhash_rust::xxh3::xxh3_64(bytes)
}

/// Reads one frame file (EXR or Radiance HDR, chosen by its first bytes).
///
/// Never panics on a damaged file: decoder panics are caught and reported as
/// errors naming the file and frame.
pub fn read_frame(path: &Path, number: Option<i64>, opts: &ReadOptions) -> Result<Frame> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    decode_frame(&bytes, path, number, opts)
}

/// Decodes one frame file already in memory (`path` and `number` name it in
/// errors); see [`read_frame`].
pub fn decode_frame(bytes: &[u8], path: &Path, number: Option<i64>, opts: &ReadOptions) -> Result<Frame> {
    decode(bytes, path, number, opts, Buffers::FRESH, None)
}

/// A frame file in memory as the decoders take it: `path` and `number` name
/// it in errors, `pool` lends the planes' memory.
#[derive(Clone, Copy)]
struct DecodeJob<'a> {
    bytes: &'a [u8],
    path: &'a Path,
    number: Option<i64>,
    opts: &'a ReadOptions,
    pool: Buffers<'a, f32>,
    /// Where a decoder may calibrate rows as they arrive ([`RowsOnArrival`]).
    early: Option<&'a dyn RowsOnArrival>,
    /// The file's length: `bytes` may be only its head (a probe).
    file_len: usize,
}

/// [`decode_frame`], taking the planes' memory from `pool` (which the
/// pipeline refills with the planes of frames it has written) and handing
/// each row of luminance (cd/m²) to `rows` in order instead of keeping it:
/// the frame's `lum_cd_m2` is left empty.
/// The pipeline takes its statistics this way
/// ([`crate::stats::Analyser::rows`]), while each row is in cache.
pub fn decode_frame_streamed(
    bytes: &[u8],
    path: &Path,
    number: Option<i64>,
    opts: &ReadOptions,
    pool: &Recycler<f32>,
    rows: RowSink<'_>,
) -> Result<Frame> {
    decode(bytes, path, number, opts, Buffers::from(pool), Some(rows))
}

fn decode(
    bytes: &[u8],
    path: &Path,
    number: Option<i64>,
    opts: &ReadOptions,
    pool: Buffers<'_, f32>,
    rows: Option<RowSink<'_>>,
) -> Result<Frame> {
    let early = std::cell::RefCell::new(CalibrationOnArrival { sink: rows, pool, cal: None });
    let file = DecodeJob { bytes, path, number, opts, pool, early: Some(&early), file_len: bytes.len() };
    let px = by_format(&file, exr_file::read, hdr::read)?;
    let CalibrationOnArrival { sink, cal, .. } = early.into_inner();
    let nits = px.calibration.nits_per_unit;
    let cal = match cal {
        // A decoder starts calibrating only where its planes are the frame's.
        Some(cal) => {
            debug_assert_eq!((cal.width, cal.height), (px.width, px.height));
            cal
        }
        None => RowCalibrator::new(px.width, px.height, &px.colour, nits, pool, sink),
    };
    let mut frame = Frame::calibrated(number, path.to_path_buf(), px.rgb, &px.colour, nits, cal);
    frame.fps = px.fps;
    frame.content_hash = content_hash(bytes);
    if let Some(a) = px.alpha {
        frame.set_alpha(a);
    }
    frame.calibration = px.calibration;
    frame.file_nits_per_unit = px.file_nits_per_unit;
    Ok(frame)
}

/// Takes each row of a frame's luminance, cd/m², in order, with the same
/// row of its (calibrated, Rec.709) planes: `(row, luminance, [r, g, b])`.
pub type RowSink<'a> = &'a mut dyn FnMut(usize, &[f32], [&[f32]; 3]);

/// A decoder's output: linear RGB planes in the file's primaries and units.
pub(crate) struct Pixels {
    width: usize,
    height: usize,
    rgb: [Vec<f32>; 3],
    /// The space the planes are in (the file's or the option's).
    colour: InputColour,
    /// cd/m² per unit of the file's values, as used.
    calibration: Calibration,
    /// The file's own cd/m² per unit, if it says.
    file_nits_per_unit: Option<f64>,
    fps: Option<f64>,
    /// The alpha plane, display window sized, if read.
    alpha: Option<Vec<f32>>,
}

/// What a frame file holds, from its header alone: the size and frame rate
/// the whole sequence is set up with, without decoding a frame's pixels
/// (which the pipeline then decodes in parallel).
#[derive(Debug, Clone, PartialEq)]
pub struct FrameInfo {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// The file's `framesPerSecond` attribute, if it has one.
    pub fps: Option<f64>,
    /// The calibration the frame is read with (the options' and the file's).
    pub calibration: Calibration,
    /// The picture's own view (a Radiance `VIEW=` line), if it has one.
    pub view: Option<FileView>,
}

/// A picture's own view, as its header gives it (a Radiance `VIEW=` line).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FileView {
    /// The view's options as written (`-vta -vh 182`).
    pub text: String,
    /// The horizontal field of view of the perspective view that has the
    /// picture's 1° cell grid, degrees (pcond's reading: a fisheye's angle
    /// is laid on the tangent plane), or `None` for a parallel view.
    pub fov_deg: Option<f64>,
}

impl FileView {
    /// From Radiance view options (`-vt?`, `-vh`; later ones win, as in
    /// Radiance). The cell grid is pcond's: `|hvec|` is `2 tan(vh/2)` for a
    /// perspective view, the angle in radians for an angular fisheye, a
    /// cylinder or a planisphere, `2 sin(vh/2)` for a hemispherical fisheye;
    /// the perspective field of that extent is `2 atan(|hvec| / 2)`.
    pub fn from_radiance(options: &str) -> Option<FileView> {
        let (mut kind, mut vh) = ('v', 45.0f64);
        let words: Vec<&str> = options.split_whitespace().collect();
        let mut seen = false;
        for (i, w) in words.iter().enumerate() {
            if let Some(t) = w.strip_prefix("-vt") {
                kind = t.chars().next().unwrap_or('v');
                seen = true;
            } else if *w == "-vh" {
                vh = words.get(i + 1).and_then(|v| v.parse().ok()).filter(|v: &f64| v.is_finite())?;
                seen = true;
            }
        }
        if !seen {
            return None;
        }
        let half_extent = match kind {
            'v' if vh > 0.0 && vh < 180.0 => {
                return Some(FileView { text: options.trim().into(), fov_deg: Some(vh) })
            }
            'a' | 'c' | 's' if vh > 0.0 => vh.to_radians() / 2.0,
            'h' if vh > 0.0 => (vh.min(180.0).to_radians() / 2.0).sin(),
            _ => return Some(FileView { text: options.trim().into(), fov_deg: None }),
        };
        Some(FileView { text: options.trim().into(), fov_deg: Some(2.0 * half_extent.atan().to_degrees()) })
    }
}

/// Reads one frame file's header (the checks of [`read_frame`] that need no
/// pixels). From the file's first MiB, which holds the header and chunk
/// offsets of any ordinary frame (a 4K EXR is 28 MB, read in full only to
/// learn its size before); a file whose header reaches further is read
/// whole, and only that reading's verdict counts.
pub fn probe_frame(path: &Path, number: Option<i64>, opts: &ReadOptions) -> Result<FrameInfo> {
    use std::io::Read as _;
    const HEAD_BYTES: u64 = 1 << 20;
    let probe = |bytes: &[u8], file_len: usize| {
        by_format(
            &DecodeJob { bytes, path, number, opts, pool: Buffers::FRESH, early: None, file_len },
            exr_file::probe,
            hdr::probe,
        )
    };
    let mut head = Vec::new();
    let file_len = std::fs::File::open(path)
        .and_then(|f| Ok((f.metadata()?.len(), f.take(HEAD_BYTES).read_to_end(&mut head)?)))
        .map_err(|e| Error::io(path, e))?
        .0;
    match probe(&head, file_len as usize) {
        Ok(info) => Ok(info),
        // Shorter than the head: that was the whole file.
        Err(e) if (head.len() as u64) < HEAD_BYTES => Err(e),
        Err(_) => {
            let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
            probe(&bytes, bytes.len())
        }
    }
}

/// Runs the OpenEXR or the Radiance reader on `file`, chosen by its first
/// bytes, turning a decoder panic into an error that names the file.
fn by_format<T>(
    file: &DecodeJob<'_>,
    exr: fn(&DecodeJob<'_>) -> Result<T>,
    radiance: fn(&DecodeJob<'_>) -> Result<T>,
) -> Result<T> {
    let (bytes, path, number) = (file.bytes, file.path, file.number);
    if bytes.len() < 4 {
        return Err(Error::decode(path, number, "file is too short to be an image"));
    }
    let head = &bytes[..bytes.len().min(512)];
    let magic = [head[0], head[1], head[2], head[3]];
    // Some Radiance writers omit the "#?" line; their header still names the format.
    let is_radiance = magic.starts_with(b"#?") || head.windows(18).any(|w| w == b"FORMAT=32-bit_rle_");
    // Unwind safe: after a panic the frame is an error, and what the
    // decoder was lent (planes, a calibrator) is dropped with it.
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        if magic == [0x76, 0x2f, 0x31, 0x01] {
            exr(file)
        } else if is_radiance {
            radiance(file)
        } else {
            Err(Error::decode(path, number, "neither OpenEXR nor Radiance HDR (unknown magic number)"))
        }
    }));
    match result {
        Ok(r) => r,
        Err(panic) => {
            let msg = crate::error::panic_message(&*panic, "unknown panic");
            Err(Error::decode(path, number, format!("decoder failed: {msg}")))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::calibrate::Calibrate;
    use super::*;

    #[test]
    fn avx2_calibration_gives_the_baseline_bits() {
        let Some(avx2) = crate::simd::Avx2::detect() else {
            eprintln!("avx2_calibration_gives_the_baseline_bits did not run: this CPU has no AVX2");
            return;
        };
        // Clean rows, and rows with NaN, ±∞, negatives and −0; with no
        // calibration, a factor, one that overflows, and other primaries.
        let mut raw = crate::testing::xorshift(0x853c_49e6_748f_ea9b);
        let mut next = move || (raw() >> 40) as f32 / (1u64 << 24) as f32;
        let odd = [f32::NAN, f32::INFINITY, -f32::INFINITY, -1.0, -0.0, 3e38, 1e-42];
        let p3 = Chromaticities {
            red: [0.68, 0.32],
            green: [0.265, 0.69],
            blue: [0.15, 0.06],
            white: [0.3127, 0.329],
        };
        for dirty in [false, true] {
            for (scale, primaries) in
                [(1.0, Chromaticities::REC709), (179.0, Chromaticities::REC709), (1e36, p3)]
            {
                let conv = InputColour::new(primaries).conversion();
                let c = Calibrate { wy: conv.wy, scale, to709: conv.to_working.as_ref() };
                let w = 77;
                let mut planes: [Vec<f32>; 3] = [(); 3].map(|_| (0..w).map(|_| next() * 1e3).collect());
                if dirty {
                    for (k, v) in odd.iter().enumerate() {
                        planes[k % 3][k * 9] = *v;
                    }
                }
                let run = |avx2: Option<crate::simd::Avx2>| {
                    let (mut p, mut lum, mut bad) = (planes.clone(), vec![7.0f32; w], BadPixels::default());
                    let [r, g, b] = &mut p;
                    if avx2.is_some() {
                        // SAFETY: the `Avx2` token proves the CPU has AVX2.
                        #[allow(unsafe_code)]
                        unsafe {
                            c.row_avx2([r, g, b], &mut lum, &mut bad)
                        };
                    } else {
                        c.row([r, g, b], &mut lum, &mut bad);
                    }
                    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    (p.map(|p| bits(&p)), bits(&lum), (bad.nan, bad.inf, bad.negative))
                };
                let base = run(None);
                assert_eq!(base.2 != (0, 0, 0), dirty || scale > 1e35, "bad pixels counted");
                assert_eq!(base, run(Some(avx2)), "dirty {dirty}, scale {scale}");
            }
        }
    }

    #[test]
    fn rows_calibrated_as_blocks_arrive_equal_rows_calibrated_after() {
        use exr::prelude::*;
        // Half RGB with NaN, ±∞ and negatives, in 16-row, 1-row and 32-row
        // blocks, top-down and bottom-up, at a calibration of 3 cd/m² a unit.
        let (w, h) = (61, 37);
        let px = |x: usize, y: usize| {
            let v = ((x * 7 + y * 13) % 29) as f32 * 0.37;
            match (x * 3 + y * 5) % 41 {
                0 => (f16::NAN, f16::from_f32(v), f16::from_f32(v)),
                1 => (f16::from_f32(v), f16::INFINITY, f16::from_f32(v)),
                2 => (f16::from_f32(v), f16::from_f32(v), f16::from_f32(-v - 1.0)),
                _ => (f16::from_f32(v), f16::from_f32(v * 0.5), f16::from_f32(v * 0.25)),
            }
        };
        let opts = ReadOptions { nits_per_unit: Some(3.0), ..ReadOptions::default() };
        let dir = tempfile::tempdir().unwrap();
        for compression in [
            Compression::ZIP16,
            Compression::ZIP1,
            Compression::RLE,
            Compression::Uncompressed,
            Compression::PIZ,
        ] {
            for line_order in [LineOrder::Increasing, LineOrder::Decreasing] {
                let path = dir.path().join(format!("{compression:?}-{line_order:?}.exr"));
                let bytes = write_half_rgb(
                    &path,
                    (w, h),
                    Encoding { compression, blocks: Blocks::ScanLines, line_order },
                    px,
                );
                // Calibrated after decoding, from the planes as the file holds them.
                let raw: [Vec<f32>; 3] = [0, 1, 2].map(|c| {
                    (0..w * h)
                        .map(|i| {
                            let (r, g, b) = px(i % w, i / w);
                            [r, g, b][c].to_f32()
                        })
                        .collect()
                });
                let want = Frame::from_rgb(None, path.clone(), w, h, raw, &Chromaticities::REC709, 3.0);
                // Streamed, with the rows in order, each once.
                let mut rows = Vec::new();
                let pool = Recycler::new(4);
                let mut rgb_rows: [Vec<f32>; 3] = Default::default();
                let got = decode_frame_streamed(&bytes, &path, None, &opts, &pool, &mut |y, l, rgb| {
                    rows.push((y, l.to_vec()));
                    for (all, row) in rgb_rows.iter_mut().zip(rgb) {
                        all.extend_from_slice(row);
                    }
                })
                .unwrap();
                let name = format!("{compression:?}, {line_order:?}");
                let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(got.rgb.clone().map(|p| bits(&p)), want.rgb.clone().map(|p| bits(&p)), "{name}");
                assert_eq!(got.bad, want.bad, "{name}");
                // The sink's RGB rows are the frame's planes as they end.
                assert_eq!(rgb_rows.map(|p| bits(&p)), want.rgb.clone().map(|p| bits(&p)), "{name}");
                assert!(want.bad.nan > 0 && want.bad.inf > 0 && want.bad.negative > 0);
                assert_eq!(
                    rows.iter().map(|r| r.0).collect::<Vec<_>>(),
                    (0..h).collect::<Vec<_>>(),
                    "{name}"
                );
                assert_eq!(bits(&rows.concat_rows()), bits(&want.lum_cd_m2), "{name}");
                // The blocks were calibrated by the block reader (top-down as
                // they came, bottom-up once the top one came).
                let cell = std::cell::RefCell::new(CalibrationOnArrival {
                    sink: None,
                    pool: Buffers::FRESH,
                    cal: None,
                });
                let pool = Buffers::FRESH;
                let file = DecodeJob {
                    bytes: &bytes,
                    path: &path,
                    number: None,
                    opts: &opts,
                    pool,
                    early: Some(&cell),
                    file_len: bytes.len(),
                };
                exr_file::read(&file).unwrap();
                let done = cell.borrow().cal.as_ref().map(|c| c.done);
                assert_eq!(done, Some(h), "{name}: rows calibrated while decoding");
            }
        }
    }

    #[test]
    fn a_block_repeating_calibrated_rows_does_not_write_over_them() {
        use exr::prelude::*;
        // 37 rows in ZIP blocks of 16, with NaN and negative samples; then
        // the offset table's second entry pointed at the first block, so
        // rows 0–15 come twice (raw the second time) and rows 16–31 never.
        let (w, h) = (23, 37);
        let px = |x: usize, y: usize| match (x + y) % 5 {
            0 => (f16::NAN, f16::ONE, f16::ONE),
            1 => (f16::ONE, f16::from_f32(-2.0), f16::ONE),
            _ => (f16::ONE, f16::ONE, f16::ONE),
        };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("repeat.exr");
        let zip = Encoding {
            compression: Compression::ZIP16,
            blocks: Blocks::ScanLines,
            line_order: LineOrder::Increasing,
        };
        let mut bytes = write_half_rgb(&path, (w, h), zip, px);
        let u64_at = |b: &[u8], at: usize| u64::from_le_bytes(b[at..at + 8].try_into().unwrap());
        // The table's first entry points just past the table's three entries.
        let table =
            (0..bytes.len() - 24).find(|&at| u64_at(&bytes, at) == at as u64 + 24).expect("offset table");
        let first = bytes[table..table + 8].to_vec();
        bytes[table + 8..table + 16].copy_from_slice(&first);
        let opts = ReadOptions { nits_per_unit: Some(2.0), ..ReadOptions::default() };
        let pool = Recycler::new(4);
        let mut rows = 0;
        let frame =
            decode_frame_streamed(&bytes, &path, None, &opts, &pool, &mut |_, _, _| rows += 1).unwrap();
        assert_eq!(rows, h);
        for plane in &frame.rgb {
            assert!(plane.iter().all(|v| v.is_finite() && *v >= 0.0), "every sample sanitised");
        }
        // The first block's rows are the calibrated ones (2 cd/m² a unit
        // where the file holds 1); the rows no block holds are black.
        assert_eq!(frame.rgb[2][..16 * w], vec![2.0; 16 * w][..]);
        assert!(frame.rgb.iter().all(|p| p[16 * w..32 * w].iter().all(|&v| v == 0.0)));
    }

    /// Writes a half RGB EXR of `px` at `path` with `encoding`; its bytes.
    fn write_half_rgb(
        path: &Path,
        (w, h): (usize, usize),
        encoding: exr::prelude::Encoding,
        px: impl Fn(usize, usize) -> (exr::prelude::f16, exr::prelude::f16, exr::prelude::f16) + Sync,
    ) -> Vec<u8> {
        use exr::prelude::*;
        let channels = SpecificChannels::rgb(|p: Vec2<usize>| px(p.x(), p.y()));
        let layer = Layer::new((w, h), LayerAttributes::named(""), encoding, channels);
        Image::from_layer(layer).write().non_parallel().to_file(path).unwrap();
        std::fs::read(path).unwrap()
    }

    /// The rows of a sink, concatenated.
    trait ConcatRows {
        fn concat_rows(&self) -> Vec<f32>;
    }

    impl ConcatRows for Vec<(usize, Vec<f32>)> {
        fn concat_rows(&self) -> Vec<f32> {
            self.iter().flat_map(|(_, r)| r.iter().copied()).collect()
        }
    }
}
