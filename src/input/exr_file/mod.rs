//! OpenEXR decoding with the `exr` crate: half, float and uint channels,
//! scanline and tiled, every compression the crate reads, multi-part and
//! multi-view files, RGB(A), luminance-only `Y` and luminance/chroma
//! (`Y`, `RY`, `BY`, chroma possibly subsampled). The data window is placed
//! inside the display window; pixels outside the data window are black.
//!
//! The header is read and checked first, so a file that claims absurd
//! dimensions is rejected before any pixel buffer is allocated. Decoding runs
//! on the calling thread (`non_parallel`): the pipeline parallelises across
//! frames, and the crate's parallel reader would build a thread pool per file.

use super::{DecodeJob, Pixels, MAX_PIXELS};
use crate::buffers::Buffers;
use crate::colour::{Chromaticities, FileSpace, InputColour};
use crate::error::{Error, Result};
use exr::prelude::*;

mod layers;
use layers::{candidates, choose, describe, split_channel, Candidate, Kind};

mod header;
pub(super) use header::probe;
use header::{header, Header};

mod guards;
use guards::{check_chunk_sizes, check_dwa_chunks};

mod blocks;
use blocks::{luminance_chroma_to_rgb, read_blocks, ArrivalStart, ExrBytes};

mod chunks;

/// Decodes an OpenEXR file.
pub(super) fn read(file: &DecodeJob<'_>) -> Result<Pixels> {
    let DecodeJob { bytes, path, number, opts, pool, early, .. } = *file;
    let err = |reason: String| Error::decode(path, number, reason);
    let Header { meta, cand, size: (dw, dh), colour, fps, white_luminance, headers_end } = header(file)?;
    check_chunk_sizes(bytes, headers_end, &meta).map_err(err)?;
    check_dwa_chunks(bytes, &meta).map_err(err)?;
    let header = &meta.headers[cand.part];
    let display = header.shared_attributes.display_window;

    // The common files (RGB or Y, half or float, no subsampling) are decoded
    // block by block straight into the planes; the rest by the crate's
    // image reader.
    let want_alpha = opts.alpha == super::AlphaMode::Keep;
    let calibration = super::Calibration::resolve(opts.nits_per_unit, white_luminance);
    // Blocks whose data window is the display window are the frame's planes
    // as they are decoded: their rows can be calibrated as they come (RGB
    // scanlines, read_blocks decides).
    let as_is = header.own_attributes.layer_position == display.position && header.layer_size == Vec2(dw, dh);
    let early = early.filter(|_| as_is).map(|rows| ArrivalStart {
        rows,
        colour: &colour,
        nits_per_unit: calibration.nits_per_unit,
    });
    let (data, alpha, size, origin) =
        match read_blocks(ExrBytes { bytes, meta: &meta, headers_end }, &cand, pool, want_alpha, early) {
            Some(planes) => {
                let (rgb, alpha) = planes.map_err(|e| err(format!("cannot decode pixels: {e}")))?;
                (rgb, alpha, header.layer_size, header.own_attributes.layer_position)
            }
            None => read_image(bytes, &cand, &colour.primaries, pool, want_alpha).map_err(err)?,
        };
    // Place the data window inside the display window (usually they coincide
    // and the planes are taken as they are).
    let ox = origin.x() as i64 - display.position.x() as i64;
    let oy = origin.y() as i64 - display.position.y() as i64;
    let aligned = ox == 0 && oy == 0 && size.x() == dw && size.y() == dh;
    // Data-window planes placed in the display window (pixels outside the
    // data window are black and, with alpha, transparent).
    let place = |src: &[f32], dst: &mut [f32]| {
        for y in 0..size.y() {
            let ty = y as i64 + oy;
            if ty < 0 || ty >= dh as i64 {
                continue;
            }
            let x0 = (-ox).max(0) as usize;
            let x1 = ((dw as i64 - ox).min(size.x() as i64)).max(0) as usize;
            if x0 >= x1 {
                continue;
            }
            let start = ty as usize * dw + (x0 as i64 + ox) as usize;
            dst[start..start + (x1 - x0)].copy_from_slice(&src[y * size.x() + x0..y * size.x() + x1]);
        }
    };
    let rgb = if aligned && data.iter().all(|p| p.len() == dw * dh) {
        data
    } else {
        let mut rgb: [Vec<f32>; 3] = std::array::from_fn(|_| pool.take_filled(dw * dh, 0.0));
        for (dst, src) in rgb.iter_mut().zip(data.iter()) {
            place(src, dst);
        }
        for p in data {
            pool.give(p);
        }
        rgb
    };
    let alpha = alpha.map(|a| {
        if aligned && a.len() == dw * dh {
            a
        } else {
            let mut out = vec![0.0; dw * dh];
            place(&a, &mut out);
            out
        }
    });
    Ok(Pixels {
        width: dw,
        height: dh,
        rgb,
        colour,
        calibration,
        file_nits_per_unit: white_luminance,
        fps,
        alpha,
    })
}

/// Data-window planes with the data window's size and origin.
type DataWindow = ([Vec<f32>; 3], Option<Vec<f32>>, Vec2<usize>, Vec2<i32>);
/// The colour planes and, if read, the alpha plane of a data window.
type Planes = ([Vec<f32>; 3], Option<Vec<f32>>);

/// The chosen channels of `bytes` as data-window planes, with the data
/// window's size and origin, by the `exr` crate's image reader (every case
/// it reads: uint samples, luminance/chroma with subsampled chroma).
fn read_image(
    bytes: &[u8],
    cand: &Candidate,
    chroma: &Chromaticities,
    pool: Buffers<'_, f32>,
    want_alpha: bool,
) -> std::result::Result<DataWindow, String> {
    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .non_parallel()
        .from_buffered(std::io::Cursor::new(bytes))
        .map_err(|e| format!("cannot decode pixels: {e}"))?;
    let layer = image.layer_data.get(cand.part).ok_or_else(|| "part vanished while decoding".to_string())?;
    let size = layer.size;
    let origin = layer.attributes.layer_position;
    let plane = |base: &str| -> Option<(Vec<f32>, Vec2<usize>)> {
        layer.channel_data.list.iter().find_map(|c| {
            let n = c.name.to_string();
            let (p, b) = split_channel(&n);
            (p == cand.prefix && b == base).then(|| {
                let mut out = pool.take();
                match &c.sample_data {
                    FlatSamples::F16(v) => {
                        let t = super::exr_codec::convert::half_table();
                        out.extend(v.iter().map(|h| t[h.to_bits() as usize]));
                    }
                    FlatSamples::F32(v) => out.extend_from_slice(v),
                    FlatSamples::U32(v) => out.extend(v.iter().map(|&u| u as f32)),
                };
                (out, c.sampling)
            })
        })
    };
    let get = |base: &str| plane(base).ok_or_else(|| format!("channel {base} missing"));
    let full = size.x() * size.y();
    let check = |v: &Vec<f32>, s: Vec2<usize>, name: &str| -> std::result::Result<(), String> {
        let expect = size.x().div_ceil(s.x().max(1)) * size.y().div_ceil(s.y().max(1));
        if v.len() < expect.min(full) || s.x() == 0 || s.y() == 0 {
            return Err(format!("channel {name} has {} samples, expected {expect}", v.len()));
        }
        Ok(())
    };
    let data: [Vec<f32>; 3] = match cand.kind {
        Kind::Rgb => {
            let (r, sr) = get("R")?;
            let (g, sg) = get("G")?;
            let (b, sb) = get("B")?;
            check(&r, sr, "R")?;
            check(&g, sg, "G")?;
            check(&b, sb, "B")?;
            [r, g, b]
        }
        Kind::Lum => {
            let (y, sy) = get("Y")?;
            check(&y, sy, "Y")?;
            [pool.take_copy(&y), pool.take_copy(&y), y]
        }
        Kind::LumChroma => {
            let (y, sy) = get("Y")?;
            let (ry, s_ry) = get("RY")?;
            let (by, s_by) = get("BY")?;
            check(&y, sy, "Y")?;
            check(&ry, s_ry, "RY")?;
            check(&by, s_by, "BY")?;
            luminance_chroma_to_rgb(&y, &ry, s_ry, &by, s_by, size, chroma)
        }
    };
    let alpha = match want_alpha.then(|| plane("A")).flatten() {
        Some((a, sa)) if sa == Vec2(1, 1) && a.len() == full => Some(a),
        _ => None,
    };
    Ok((data, alpha, size, origin))
}

use super::exr_codec::Line;

#[cfg(test)]
mod tests;
