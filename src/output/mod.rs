//! Output: display-linear images to sRGB-encoded PNG (8 bit by default,
//! 16 bit on request), written to a temporary name in the destination
//! folder and renamed, so no reader ever sees a half-written frame.

use crate::colour::srgb_oetf;
use crate::error::{Error, FrameLabel, Result};
use crate::render::DisplayImage;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;

/// PNG sample depth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum BitDepth {
    /// 8 bits per channel.
    #[default]
    Eight,
    /// 16 bits per channel.
    Sixteen,
}

/// Deflate effort.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Compression {
    /// Fastest deflate with the Up filter (~11 ms per 1080p frame).
    #[default]
    Fast,
    /// The `png` crate's balanced setting (~50× slower, ~4 % smaller).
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

/// The sRGB curve per sample, exact (lookup tables belong to the speed presets).
fn encode_sample(v: f32) -> f64 {
    srgb_oetf(v as f64)
}

/// Encodes a display-linear image as PNG bytes.
pub fn encode_png(img: &DisplayImage, opts: &EncodeOptions) -> std::result::Result<Vec<u8>, String> {
    let mut buf = Vec::with_capacity(img.width * img.height * 3 / 2);
    {
        let mut enc = png::Encoder::new(&mut buf, img.width as u32, img.height as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        match opts.compression {
            Compression::Fast => {
                enc.set_compression(png::Compression::Fast);
                enc.set_filter(png::FilterType::Up);
            }
            Compression::Balanced => enc.set_compression(png::Compression::Default),
            Compression::High => {
                enc.set_compression(png::Compression::Best);
                enc.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
            }
        }
        let data: Vec<u8> = match opts.bit_depth {
            BitDepth::Eight => {
                enc.set_depth(png::BitDepth::Eight);
                img.rgb.iter().map(|&v| (encode_sample(v) * 255.0).round() as u8).collect()
            }
            BitDepth::Sixteen => {
                enc.set_depth(png::BitDepth::Sixteen);
                img.rgb
                    .iter()
                    .flat_map(|&v| ((encode_sample(v) * 65535.0).round() as u16).to_be_bytes())
                    .collect()
            }
        };
        let mut w = enc.write_header().map_err(|e| e.to_string())?;
        w.write_image_data(&data).map_err(|e| e.to_string())?;
        w.finish().map_err(|e| e.to_string())?;
    }
    Ok(buf)
}

/// Writes `bytes` to `path` atomically: a temporary file in the same folder,
/// flushed, then renamed over the destination.
pub fn write_atomic(path: &Path, bytes: &[u8], frame: Option<i64>) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let name = path.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        // No fsync: the rename makes a killed run leave only whole files;
        // surviving a power cut would cost an fsync per frame.
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::Png {
            path: path.to_path_buf(),
            frame: FrameLabel(frame),
            reason: format!("cannot write: {e}"),
        }
    })
}
