//! Output: display images to PNG (8 bit by default, 16 bit on request or
//! for an HDR display; the sRGB chunk, or `cICP` naming the display), written to a temporary name in the destination
//! folder and renamed, so no reader ever sees a half-written frame.

use crate::error::{Error, FrameLabel, Result};
pub use crate::quantise::{
    quantise, quantise_into, quantise_planar_into, srgb_code_exact, BitDepth, Codes, DisplayImage,
};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

mod literal_deflate;
pub mod lock;

/// Deflate effort.
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Compression {
    /// Fastest deflate with the Up filter.
    #[default]
    Fast,
    /// The `png` crate's balanced setting (much slower, a few % smaller; docs/bench.md).
    Balanced,
    /// Best compression, adaptive filters (slowest).
    High,
}

/// How frames are encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct EncodeOptions {
    /// Sample depth.
    pub bit_depth: BitDepth,
    /// Deflate effort.
    pub compression: Compression,
}

/// Encodes a display-linear image as PNG bytes.
pub fn encode_png(img: &DisplayImage, opts: &EncodeOptions) -> std::result::Result<Vec<u8>, String> {
    encode_codes(&quantise(img, opts.bit_depth), opts.compression)
}

/// Encodes quantised samples as PNG bytes (sRGB chunk, perceptual intent).
pub fn encode_codes(codes: &Codes, compression: Compression) -> std::result::Result<Vec<u8>, String> {
    encode_codes_into(codes, compression, Vec::new())
}

/// [`encode_codes`] into the allocation of `buf` (cleared first).
pub fn encode_codes_into(
    codes: &Codes,
    compression: Compression,
    mut buf: Vec<u8>,
) -> std::result::Result<Vec<u8>, String> {
    buf.clear();
    buf.reserve(codes.data.len() / 2);
    let mut enc = png_encoder(codes, &mut buf);
    // One IDAT chunk holds at most 2³¹ − 1 bytes, and the data written is
    // never larger than stored deflate; larger images (16K×16K at 16 bits
    // and up) take the crate's own path, which splits them into chunks.
    let raw = codes.data.len() + codes.height;
    let one_chunk = fdeflate::StoredOnlyCompressor::<()>::compressed_size(raw) <= (u32::MAX >> 1) as usize;
    match compression {
        Compression::Fast if !one_chunk => {
            enc.set_compression(png::Compression::Fast);
            enc.set_filter(png::FilterType::Up);
        }
        Compression::Fast => {
            // The `png` crate writes the chunks before the image data (and,
            // as its writer drops, the end chunk, taken off again); the image
            // data is deflated here, straight into `buf` (see [`write_idat_fast`]).
            drop(enc.write_header().map_err(|e| e.to_string())?);
            let Some(head) = buf.len().checked_sub(IEND.len()).filter(|&n| buf[n..] == IEND) else {
                return Err("the PNG header did not end with IEND".into());
            };
            buf.truncate(head);
            for (kind, data) in codes.colour.chunks() {
                write_chunk(&mut buf, kind, &data);
            }
            write_idat_fast(codes, &mut buf).map_err(|e| e.to_string())?;
            buf.extend_from_slice(&IEND);
            return Ok(buf);
        }
        Compression::Balanced => enc.set_compression(png::Compression::Default),
        Compression::High => {
            enc.set_compression(png::Compression::Best);
            enc.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
        }
    }
    let mut w = enc.write_header().map_err(|e| e.to_string())?;
    for (kind, data) in codes.colour.chunks() {
        w.write_chunk(png::chunk::ChunkType(kind), &data).map_err(|e| e.to_string())?;
    }
    w.write_image_data(&codes.data).map_err(|e| e.to_string())?;
    w.finish().map_err(|e| e.to_string())?;
    Ok(buf)
}

/// A `png` encoder of `codes` into `buf`: RGB or RGBA at their depth, with the sRGB
/// chunk (perceptual intent) for an sRGB display (others get `cICP`,
/// [`crate::colour::display::PngColour::chunks`]); compression still to set.
fn png_encoder<'a>(codes: &Codes, buf: &'a mut Vec<u8>) -> png::Encoder<'a, &'a mut Vec<u8>> {
    let mut enc = png::Encoder::new(buf, codes.width as u32, codes.height as u32);
    enc.set_color(if codes.channels == 4 { png::ColorType::Rgba } else { png::ColorType::Rgb });
    if codes.colour.space == crate::colour::DisplaySpace::Srgb {
        enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
    }
    enc.set_depth(match codes.bit_depth {
        BitDepth::Eight => png::BitDepth::Eight,
        BitDepth::Sixteen => png::BitDepth::Sixteen,
    });
    enc
}

/// Appends one PNG chunk: length, type, data, CRC.
fn write_chunk(buf: &mut Vec<u8>, kind: [u8; 4], data: &[u8]) {
    let start = buf.len();
    buf.extend_from_slice(&(data.len() as u32).to_be_bytes());
    buf.extend_from_slice(&kind);
    buf.extend_from_slice(data);
    let crc = crc32fast::hash(&buf[start + 4..]);
    buf.extend_from_slice(&crc.to_be_bytes());
}

/// The PNG end chunk: length 0, type, CRC.
const IEND: [u8; 12] = [0, 0, 0, 0, b'I', b'E', b'N', b'D', 0xAE, 0x42, 0x60, 0x82];

/// Appends the image data of `codes` to `buf` as one IDAT chunk, Up-filtered
/// and deflated with `fdeflate`'s code, as the `png` crate's fast setting
/// does (the same bytes: a test checks), but into `buf` itself and by our
/// own writer of that code ([`literal_deflate`]). The crate deflates into a
/// vector of its own that grows by doubling and is then copied into `buf`:
/// a frame-sized allocation faulted in fresh every frame, and a copy
/// (docs/bench.md).
fn write_idat_fast(codes: &Codes, buf: &mut Vec<u8>) -> std::io::Result<()> {
    const UP: u8 = 2;
    let row_bytes = codes.width * codes.channels * codes.bit_depth.bytes();
    let start = buf.len();
    buf.extend_from_slice(&[0, 0, 0, 0]);
    buf.extend_from_slice(b"IDAT");
    // Row y of the filtered image, into f.
    let filtered = |y: usize, f: &mut [u8]| {
        let row = &codes.data[y * row_bytes..(y + 1) * row_bytes];
        f[0] = UP;
        if y == 0 {
            f[1..].copy_from_slice(row);
        } else {
            let above = &codes.data[(y - 1) * row_bytes..y * row_bytes];
            for ((f, &a), &b) in f[1..].iter_mut().zip(row).zip(above) {
                *f = a.wrapping_sub(b);
            }
        }
    };
    let rows = if row_bytes == 0 { 0 } else { codes.height };
    let mut f = vec![0u8; row_bytes + 1];
    match literal_deflate::Code::get() {
        Some(code) => {
            let mut stream = code.stream(buf);
            for y in 0..rows {
                filtered(y, &mut f);
                stream.row(&f, buf);
            }
            stream.finish(buf);
        }
        None => {
            let mut deflate = fdeflate::Compressor::new(&mut *buf)?;
            for y in 0..rows {
                filtered(y, &mut f);
                deflate.write_data(&f)?;
            }
            deflate.finish()?;
        }
    }
    // Data that does not compress is stored unfiltered, as the crate does.
    let raw = (row_bytes + 1) * codes.height;
    if buf.len() - start - 8 > fdeflate::StoredOnlyCompressor::<()>::compressed_size(raw) {
        buf.truncate(start + 8);
        let mut at_end = std::io::Cursor::new(&mut *buf);
        at_end.set_position((start + 8) as u64);
        let mut stored = fdeflate::StoredOnlyCompressor::new(at_end)?;
        for row in codes.data.chunks_exact(row_bytes.max(1)) {
            stored.write_data(&[0])?;
            stored.write_data(row)?;
        }
        stored.finish()?;
    }
    let len = u32::try_from(buf.len() - start - 8)
        .ok()
        .filter(|&n| n <= u32::MAX >> 1)
        .ok_or_else(|| std::io::Error::other("the image data exceeds one PNG chunk"))?;
    buf[start..start + 4].copy_from_slice(&len.to_be_bytes());
    let crc = crc32fast::hash(&buf[start + 4..]);
    buf.extend_from_slice(&crc.to_be_bytes());
    Ok(())
}

/// Makes the folder `path` will be written in, and checks that files can be
/// made there, before any work is done.
pub fn prepare_folder(path: &Path) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    std::fs::create_dir_all(&dir).map_err(|source| Error::CreateFolder { path: dir.clone(), source })?;
    let probe = dir.join(format!(".eyetone-probe.{}.tmp", std::process::id()));
    match std::fs::OpenOptions::new().write(true).create(true).truncate(true).open(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(source) => Err(Error::FolderNotWritable { path: dir, source }),
    }
}

/// Writes `bytes` to `path` atomically: a temporary file in the same folder,
/// flushed, then renamed over the destination.
pub fn write_atomic(path: &Path, bytes: &[u8], frame: Option<i64>) -> Result<()> {
    Temporary::write(path, bytes, frame)?.commit().map(drop)
}

/// A file written beside where it goes (`.NAME.PID.tmp` in its folder) and
/// not yet renamed into place: removed when dropped uncommitted, so a run
/// that stops leaves no half-written frame and no litter. Workers write
/// frames this way side by side; the writer renames them in order.
pub(crate) struct Temporary {
    /// The temporary file, until it is committed.
    tmp: Option<PathBuf>,
    path: PathBuf,
    frame: Option<i64>,
    /// The file at `path` when this one was written, held open so that the
    /// rename over it does not free its blocks ([`Temporary::commit`]).
    replaced: Option<std::fs::File>,
}

impl Temporary {
    /// Writes `bytes` for `path` (frame `frame`, for errors).
    pub(crate) fn write(path: &Path, bytes: &[u8], frame: Option<i64>) -> Result<Temporary> {
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&dir).map_err(|source| Error::CreateFolder { path: dir.clone(), source })?;
        let name = path.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
        let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
        // Unix only: elsewhere a file held open cannot be renamed over.
        let replaced = if cfg!(unix) { std::fs::File::open(path).ok() } else { None };
        let written = Temporary { tmp: Some(tmp.clone()), path: path.to_path_buf(), frame, replaced };
        // No fsync: the rename makes a killed run leave only whole files;
        // surviving a power cut would cost an fsync per frame.
        let result = std::fs::File::create(&tmp).and_then(|mut f| f.write_all(bytes));
        result.map_err(|e| written.failed(e))?;
        Ok(written)
    }

    /// Renames the file into place; gives the file it replaced, still open.
    /// The kernel frees a replaced file's blocks when its last link and
    /// handle go, so whoever drops the handle pays for that (synchronous on
    /// a file system that discards freed blocks; docs/bench.md): the
    /// writer, which renames frames one at a time, leaves it to the workers.
    pub(crate) fn commit(mut self) -> Result<Option<std::fs::File>> {
        let tmp = self.tmp.take().expect("a temporary is committed once");
        match std::fs::rename(&tmp, &self.path) {
            Ok(()) => Ok(self.replaced.take()),
            Err(e) => {
                self.tmp = Some(tmp);
                Err(self.failed(e))
            }
        }
    }

    fn failed(&self, e: std::io::Error) -> Error {
        Error::Png {
            path: self.path.clone(),
            frame: FrameLabel(self.frame),
            reason: format!("cannot write: {e}"),
        }
    }
}

impl Drop for Temporary {
    fn drop(&mut self) {
        if let Some(tmp) = self.tmp.take() {
            let _ = std::fs::remove_file(tmp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The `png` crate's own encoding at its fast setting (Up filter).
    fn crate_fast(codes: &Codes) -> Vec<u8> {
        let mut buf = Vec::new();
        let mut enc = png_encoder(codes, &mut buf);
        enc.set_compression(png::Compression::Fast);
        enc.set_filter(png::FilterType::Up);
        let mut w = enc.write_header().unwrap();
        w.write_image_data(&codes.data).unwrap();
        w.finish().unwrap();
        buf
    }

    #[test]
    fn a_commit_gives_the_file_it_replaced_still_open() {
        use std::io::Read as _;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.png");
        // Nothing there: nothing replaced.
        assert!(Temporary::write(&path, b"first", Some(1)).unwrap().commit().unwrap().is_none());
        // Written over: the old file comes back, readable after the rename
        // (its blocks not yet freed), and the new one is in its place.
        let new = Temporary::write(&path, b"second", Some(1)).unwrap();
        let old = new.commit().unwrap();
        if cfg!(unix) {
            let mut text = String::new();
            old.expect("the replaced file").read_to_string(&mut text).unwrap();
            assert_eq!(text, "first");
        }
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(left.len(), 1, "no temporary left");
    }

    #[test]
    fn fast_png_has_the_png_crates_bytes() {
        // A smooth gradient (deflates), white noise (stored: deflate would
        // grow it), one pixel, at both depths; into a dirty recycled buffer.
        let mut raw = crate::testing::xorshift(0x2545_f491_4f6c_dd1d);
        let mut noise = move || (raw() >> 24) as u8;
        for bit_depth in [BitDepth::Eight, BitDepth::Sixteen] {
            for (width, height, kind) in [(97, 61, "smooth"), (64, 40, "noise"), (1, 1, "pixel")] {
                let n = width * height * 3 * bit_depth.bytes();
                let row = width * 3 * bit_depth.bytes();
                let data = (0..n)
                    .map(|i| if kind == "noise" { noise() } else { ((i % row) / 16 + i / row / 4) as u8 })
                    .collect();
                let codes = Codes {
                    width,
                    height,
                    bit_depth,
                    data,
                    channels: 3,
                    colour: Default::default(),
                    gamut_mapped_px: 0,
                };
                let ours = encode_codes_into(&codes, Compression::Fast, vec![7; 100]).unwrap();
                assert_eq!(ours, crate_fast(&codes), "{kind} {width}×{height} at {bit_depth:?}");
                // Noise takes the stored path (no smaller than the samples), a gradient not.
                if kind != "pixel" {
                    assert_eq!(kind == "noise", ours.len() > n + height, "{kind} at {bit_depth:?}");
                }
                let back = png::Decoder::new(&ours[..]).read_info().unwrap().info().width;
                assert_eq!(back as usize, width);
            }
        }
    }
}
