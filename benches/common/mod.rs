//! What the benchmarks share: a deterministic, render-like HDR test sequence.
#![allow(dead_code)] // each bench uses a part of it

use exr::prelude::*;
use rayon::prelude::*;
use std::path::Path;

fn hash(a: u64, b: u64) -> f32 {
    let mut z = a.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ b.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z ^= z >> 31;
    z = z.wrapping_mul(0xD6E8_FEB8_6659_FD93);
    ((z >> 40) as f32) / (1u64 << 24) as f32
}

/// Writes `n` frames `f.0001.exr …` of a render-like HDR scene (smooth
/// lighting, texture, a 2·10⁴ cd/m² lamp, light noise, brightening 1 % a
/// frame), half-float RGB scanlines with `compression`.
pub fn make_frames(dir: &Path, w: usize, h: usize, n: usize, compression: Compression) {
    make_frames_with_noise(dir, w, h, n, compression, 0.1)
}

/// [`make_frames`] with render noise of `noise` (relative, peak to peak;
/// 0 for smooth frames).
pub fn make_frames_with_noise(
    dir: &Path,
    w: usize,
    h: usize,
    n: usize,
    compression: Compression,
    noise: f32,
) {
    (0..n).into_par_iter().for_each(|t| {
        let px = |p: Vec2<usize>| {
            let (fx, fy) = (p.x() as f32 / w as f32, p.y() as f32 / h as f32);
            let light = 80.0 / (1.0 + 10.0 * ((fx - 0.3).powi(2) + (fy - 0.4).powi(2)));
            let tex = 0.8 + 0.2 * (fx * 90.0).sin() * (fy * 60.0).cos();
            let noise = 1.0 + noise * (hash((p.y() * w + p.x()) as u64, t as u64) - 0.5);
            let mut v = light * tex * noise;
            if (fx - 0.3).powi(2) + (fy - 0.4).powi(2) < 0.0004 {
                v = 2e4;
            }
            let v = v * (1.0 + 0.01 * t as f32);
            (f16::from_f32(v * 1.1), f16::from_f32(v), f16::from_f32(v * 0.8))
        };
        let enc = Encoding { compression, blocks: Blocks::ScanLines, line_order: LineOrder::Increasing };
        // The bench frames are in cd/m².
        let mut attrs = LayerAttributes::named("");
        attrs.white_luminance = Some(1.0);
        let layer = Layer::new((w, h), attrs, enc, SpecificChannels::rgb(px));
        Image::from_layer(layer)
            .write()
            .non_parallel()
            .to_file(dir.join(format!("f.{:04}.exr", t + 1)))
            .unwrap();
    });
}

/// The median of `v` (sorted in place).
pub fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}
