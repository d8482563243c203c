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

use super::{Frame, ReadOptions, MAX_PIXELS};
use crate::colour::Chromaticities;
use crate::error::{Error, Result};
use exr::prelude::*;
use std::path::Path;

/// A readable set of channels inside one part: `prefix` + `R`,`G`,`B` or `Y`.
#[derive(Debug, Clone)]
struct Candidate {
    part: usize,
    part_name: Option<String>,
    prefix: String,
    kind: Kind,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    Rgb,
    LumChroma,
    Lum,
}

fn split_channel(name: &str) -> (&str, &str) {
    match name.rfind('.') {
        Some(i) => (&name[..i], &name[i + 1..]),
        None => ("", name),
    }
}

fn candidates(meta: &exr::meta::MetaData) -> Vec<Candidate> {
    let mut out = Vec::new();
    for (part, header) in meta.headers.iter().enumerate() {
        if header.deep {
            continue;
        }
        let mut prefixes: Vec<String> =
            header.channels.list.iter().map(|c| split_channel(&c.name.to_string()).0.to_string()).collect();
        prefixes.sort();
        prefixes.dedup();
        for prefix in prefixes {
            let has = |base: &str| {
                header.channels.list.iter().any(|c| {
                    let n = c.name.to_string();
                    let (p, b) = split_channel(&n);
                    p == prefix && b == base
                })
            };
            let kind = if has("R") && has("G") && has("B") {
                Kind::Rgb
            } else if has("Y") && has("RY") && has("BY") {
                Kind::LumChroma
            } else if has("Y") {
                Kind::Lum
            } else {
                continue;
            };
            out.push(Candidate {
                part,
                part_name: header.own_attributes.layer_name.as_ref().map(|t| t.to_string()),
                prefix,
                kind,
            });
        }
    }
    out
}

fn choose(cands: &[Candidate], layer: Option<&str>) -> Option<Candidate> {
    match layer {
        None => cands.first().cloned(),
        Some(want) => cands
            .iter()
            .find(|c| {
                let full = match &c.part_name {
                    Some(p) if !c.prefix.is_empty() => format!("{p}.{}", c.prefix),
                    Some(p) => p.clone(),
                    None => c.prefix.clone(),
                };
                full == want || c.prefix == want || c.part_name.as_deref() == Some(want)
            })
            .cloned(),
    }
}

fn describe(c: &Candidate) -> String {
    match (&c.part_name, c.prefix.as_str()) {
        (Some(p), "") => p.clone(),
        (Some(p), q) => format!("{p}.{q}"),
        (None, "") => "(default)".into(),
        (None, q) => q.into(),
    }
}

/// Decodes an OpenEXR file's `bytes`; `path` and `number` name it in errors.
pub(super) fn read(bytes: &[u8], path: &Path, number: Option<i64>, opts: &ReadOptions) -> Result<Frame> {
    let err = |reason: String| Error::decode(path, number, reason);
    let meta = exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(bytes), false)
        .map_err(|e| err(format!("not a readable OpenEXR file: {e}")))?;
    if meta.headers.is_empty() {
        return Err(err("OpenEXR file has no parts".into()));
    }
    if meta.headers.iter().all(|h| h.deep) {
        return Err(err("deep OpenEXR data is not supported (eyetone needs flat images)".into()));
    }
    let cands = candidates(&meta);
    let cand = choose(&cands, opts.layer.as_deref()).ok_or_else(|| {
        let have: Vec<String> = cands.iter().map(describe).collect();
        match &opts.layer {
            Some(l) => err(format!(
                "no layer named {l:?} with R,G,B or Y channels (layers: {})",
                if have.is_empty() { "none".into() } else { have.join(", ") }
            )),
            None => {
                let mut found: Vec<String> = meta
                    .headers
                    .iter()
                    .flat_map(|h| h.channels.list.iter().map(|c| c.name.to_string()))
                    .collect();
                found.dedup();
                err(format!("no R,G,B or Y channels in any part (channels: {})", found.join(", ")))
            }
        }
    })?;
    let header = &meta.headers[cand.part];
    let display = header.shared_attributes.display_window;
    let (dw, dh) = (display.size.x(), display.size.y());
    let data_size = header.layer_size;
    for (what, w, h) in [("display window", dw, dh), ("data window", data_size.x(), data_size.y())] {
        if w.checked_mul(h).is_none_or(|n| n > MAX_PIXELS) {
            return Err(err(format!("{what} of {w} x {h} pixels exceeds the limit of {MAX_PIXELS} pixels")));
        }
    }
    if dw == 0 || dh == 0 {
        return Err(err("display window is empty".into()));
    }
    // Subsampled luminance or colour planes cannot be placed pixel for pixel.
    let needed: &[&str] = match cand.kind {
        Kind::Rgb => &["R", "G", "B"],
        Kind::LumChroma | Kind::Lum => &["Y"],
    };
    for c in header.channels.list.iter() {
        let n = c.name.to_string();
        let (p, b) = split_channel(&n);
        if p == cand.prefix && needed.contains(&b) && (c.sampling.x() != 1 || c.sampling.y() != 1) {
            return Err(err(format!(
                "channel {n} is subsampled ({} x {}); only chroma (RY, BY) may be",
                c.sampling.x(),
                c.sampling.y()
            )));
        }
    }
    let chroma = header
        .shared_attributes
        .chromaticities
        .map(|c| Chromaticities {
            red: [c.red.x() as f64, c.red.y() as f64],
            green: [c.green.x() as f64, c.green.y() as f64],
            blue: [c.blue.x() as f64, c.blue.y() as f64],
            white: [c.white.x() as f64, c.white.y() as f64],
        })
        .filter(|c| c.is_valid())
        .unwrap_or(Chromaticities::REC709);
    let fps = header
        .own_attributes
        .frames_per_second
        .filter(|r| r.1 > 0 && r.0 > 0)
        .map(|r| r.0 as f64 / r.1 as f64);

    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .non_parallel()
        .from_buffered(std::io::Cursor::new(bytes))
        .map_err(|e| err(format!("cannot decode pixels: {e}")))?;
    let layer = image.layer_data.get(cand.part).ok_or_else(|| err("part vanished while decoding".into()))?;
    let size = layer.size;
    let origin = layer.attributes.layer_position;
    let plane = |base: &str| -> Option<(Vec<f32>, Vec2<usize>)> {
        layer.channel_data.list.iter().find_map(|c| {
            let n = c.name.to_string();
            let (p, b) = split_channel(&n);
            (p == cand.prefix && b == base).then(|| {
                let v: Vec<f32> = match &c.sample_data {
                    FlatSamples::F16(v) => {
                        let t = half_table();
                        v.iter().map(|h| t[h.to_bits() as usize]).collect()
                    }
                    FlatSamples::F32(v) => v.clone(),
                    FlatSamples::U32(v) => v.iter().map(|&u| u as f32).collect(),
                };
                (v, c.sampling)
            })
        })
    };
    let get = |base: &str| plane(base).ok_or_else(|| err(format!("channel {base} missing")));
    let full = size.x() * size.y();
    let check = |v: &Vec<f32>, s: Vec2<usize>, name: &str| -> Result<()> {
        let expect = size.x().div_ceil(s.x().max(1)) * size.y().div_ceil(s.y().max(1));
        if v.len() < expect.min(full) || s.x() == 0 || s.y() == 0 {
            return Err(err(format!("channel {name} has {} samples, expected {expect}", v.len())));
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
            [y.clone(), y.clone(), y]
        }
        Kind::LumChroma => {
            let (y, sy) = get("Y")?;
            let (ry, s_ry) = get("RY")?;
            let (by, s_by) = get("BY")?;
            check(&y, sy, "Y")?;
            check(&ry, s_ry, "RY")?;
            check(&by, s_by, "BY")?;
            luminance_chroma_to_rgb(&y, &ry, s_ry, &by, s_by, size, &chroma)
        }
    };
    // Place the data window inside the display window (usually they coincide
    // and the planes are taken as they are).
    let ox = origin.x() as i64 - display.position.x() as i64;
    let oy = origin.y() as i64 - display.position.y() as i64;
    let rgb = if ox == 0
        && oy == 0
        && size.x() == dw
        && size.y() == dh
        && data.iter().all(|p| p.len() == dw * dh)
    {
        data
    } else {
        let mut rgb = [vec![0.0f32; dw * dh], vec![0.0f32; dw * dh], vec![0.0f32; dw * dh]];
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
            for (dst, src) in rgb.iter_mut().zip(data.iter()) {
                let s = &src[y * size.x() + x0..y * size.x() + x1];
                let start = ty as usize * dw + (x0 as i64 + ox) as usize;
                dst[start..start + (x1 - x0)].copy_from_slice(s);
            }
        }
        rgb
    };
    let nits = opts.nits_per_unit.unwrap_or(1.0);
    let mut frame = Frame::from_rgb(number, path.to_path_buf(), dw, dh, rgb, &chroma, nits);
    frame.fps = fps;
    Ok(frame)
}

/// Every half value as f32 (256 KB, built once): exact, and several times
/// faster than converting in software where the CPU's F16C is not enabled.
fn half_table() -> &'static [f32] {
    static TABLE: std::sync::OnceLock<Vec<f32>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| (0..=u16::MAX).map(|b| f16::from_bits(b).to_f32()).collect())
}

/// OpenEXR's luminance/chroma encoding (`RgbaYca`): `RY = (R − Y)/Y`,
/// `BY = (B − Y)/Y`; chroma may be subsampled and is upsampled by repetition.
fn luminance_chroma_to_rgb(
    y: &[f32],
    ry: &[f32],
    s_ry: Vec2<usize>,
    by: &[f32],
    s_by: Vec2<usize>,
    size: Vec2<usize>,
    chroma: &Chromaticities,
) -> [Vec<f32>; 3] {
    let m = chroma.rgb_to_xyz();
    let (wr, wg, wb) = (m[1][0] as f32, m[1][1] as f32, m[1][2] as f32);
    let n = size.x() * size.y();
    let (mut r, mut g, mut b) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let at = |v: &[f32], s: Vec2<usize>, x: usize, yy: usize| {
        let w = size.x().div_ceil(s.x());
        v.get((yy / s.y()) * w + x / s.x()).copied().unwrap_or(0.0)
    };
    for yy in 0..size.y() {
        for x in 0..size.x() {
            let i = yy * size.x() + x;
            let l = y[i];
            let rr = (at(ry, s_ry, x, yy) + 1.0) * l;
            let bb = (at(by, s_by, x, yy) + 1.0) * l;
            r[i] = rr;
            b[i] = bb;
            g[i] = (l - wr * rr - wb * bb) / wg;
        }
    }
    [r, g, b]
}
