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

/// Exact sRGB quantisation by table: code `k` is chosen when `v` lies in
/// `[eotf((k − ½)/max), eotf((k + ½)/max))`, which is what rounding the exact
/// curve gives, at the cost of a binary search instead of a `powf`.
struct Quantiser {
    /// Display-linear lower edge of each code above 0.
    edges: Vec<f64>,
}

impl Quantiser {
    fn new(max_code: u32) -> Quantiser {
        let edges =
            (1..=max_code).map(|k| crate::colour::srgb_eotf((k as f64 - 0.5) / max_code as f64)).collect();
        Quantiser { edges }
    }

    #[inline]
    fn code(&self, v: f32) -> u32 {
        // Number of edges ≤ v; NaN and negatives give 0.
        if !(v > 0.0) {
            return 0;
        }
        let v = v as f64;
        self.edges.partition_point(|&e| e <= v) as u32
    }
}

fn quantiser(bits: BitDepth) -> &'static Quantiser {
    static Q8: std::sync::OnceLock<Quantiser> = std::sync::OnceLock::new();
    static Q16: std::sync::OnceLock<Quantiser> = std::sync::OnceLock::new();
    match bits {
        BitDepth::Eight => Q8.get_or_init(|| Quantiser::new(255)),
        BitDepth::Sixteen => Q16.get_or_init(|| Quantiser::new(65535)),
    }
}

/// The exact sRGB code of one display-linear sample (reference for the table).
pub fn srgb_code_exact(v: f32, max_code: u32) -> u32 {
    (srgb_oetf(v as f64) * max_code as f64).round() as u32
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
        use rayon::prelude::*;
        let q = quantiser(opts.bit_depth);
        let data: Vec<u8> = match opts.bit_depth {
            BitDepth::Eight => {
                enc.set_depth(png::BitDepth::Eight);
                img.rgb.par_iter().map(|&v| q.code(v) as u8).collect()
            }
            BitDepth::Sixteen => {
                enc.set_depth(png::BitDepth::Sixteen);
                let mut d = vec![0u8; img.rgb.len() * 2];
                d.par_chunks_mut(2).zip(img.rgb.par_iter()).for_each(|(o, &v)| {
                    o.copy_from_slice(&(q.code(v) as u16).to_be_bytes());
                });
                d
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_quantiser_equals_the_exact_curve() {
        for (bits, max) in [(BitDepth::Eight, 255), (BitDepth::Sixteen, 65535)] {
            let q = quantiser(bits);
            let mut x = 0u32;
            for i in 0..200_000 {
                let v = (i as f32 / 200_000.0).powi(3) * 1.2;
                let (a, b) = (q.code(v).min(max), srgb_code_exact(v, max));
                if a != b {
                    x += 1;
                }
            }
            // Only samples within float rounding of a code edge may differ.
            assert!(x <= 2, "{x} codes differ at {max}");
        }
        assert_eq!(quantiser(BitDepth::Eight).code(f32::NAN), 0);
        assert_eq!(quantiser(BitDepth::Eight).code(5.0), 255);
    }
}
