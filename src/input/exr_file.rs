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

use super::{FileBytes, Pixels, MAX_PIXELS};
use crate::buffers::Buffers;
use crate::colour::{Chromaticities, FileSpace, InputColour};
use crate::error::{Error, Result};
use exr::prelude::*;

/// A readable set of channels inside one part: `prefix` + `R`,`G`,`B` or `Y`.
#[derive(Debug, Clone)]
struct Candidate {
    part: usize,
    part_name: Option<String>,
    prefix: String,
    kind: Kind,
    /// The view of a multi-view part (`multiView`) the channels are of: the
    /// unprefixed ones are the first, default view's.
    view: Option<String>,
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
        let views: Vec<String> =
            header.own_attributes.multi_view_names.iter().flatten().map(|t| t.to_string()).collect();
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
            let view = match prefix.as_str() {
                "" => views.first().cloned(),
                p => views.iter().find(|v| *v == p).cloned(),
            };
            out.push(Candidate {
                part,
                part_name: header
                    .own_attributes
                    .layer_name
                    .as_ref()
                    .map(|t| t.to_string())
                    .filter(|n| !n.is_empty()),
                prefix,
                kind,
                view,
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
                full == want
                    || c.prefix == want
                    || c.part_name.as_deref() == Some(want)
                    || c.view.as_deref() == Some(want)
            })
            .cloned(),
    }
}

fn describe(c: &Candidate) -> String {
    let name = match (&c.part_name, c.prefix.as_str()) {
        (Some(p), "") => p.clone(),
        (Some(p), q) => format!("{p}.{q}"),
        (None, "") => "(default)".into(),
        (None, q) => q.into(),
    };
    match &c.view {
        Some(v) if c.prefix.is_empty() => format!("{name} (view {v})"),
        _ => name,
    }
}

/// An OpenEXR file's header, read and checked: the part and channels to
/// decode, and what the frame will be.
struct Header {
    meta: exr::meta::MetaData,
    cand: Candidate,
    /// The display window's size, which is the frame's.
    size: (usize, usize),
    /// The space the frame is read in (the option's, the file's, or Rec.709).
    colour: InputColour,
    fps: Option<f64>,
    /// The `whiteLuminance` attribute, cd/m² of RGB (1, 1, 1).
    white_luminance: Option<f64>,
    /// Byte position where the headers end and the offset tables begin.
    headers_end: usize,
}

/// The frame an OpenEXR file holds, from its header alone.
pub(super) fn probe(file: &FileBytes<'_>) -> Result<super::FrameInfo> {
    let h = header(file)?;
    let calibration = super::Calibration::resolve(file.opts.nits_per_unit, h.white_luminance);
    Ok(super::FrameInfo { width: h.size.0, height: h.size.1, fps: h.fps, calibration, view: None })
}

/// Reads and checks an OpenEXR file's header.
fn header(file: &FileBytes<'_>) -> Result<Header> {
    let FileBytes { bytes, path, number, opts, .. } = *file;
    let err = |reason: String| Error::decode(path, number, reason);
    let mut cursor = std::io::Cursor::new(bytes);
    let meta = exr::meta::MetaData::read_from_buffered(&mut cursor, false)
        .map_err(|e| err(format!("not a readable OpenEXR file: {e}")))?;
    let headers_end = usize::try_from(cursor.position()).unwrap_or(usize::MAX);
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
    // The data window's planes are allocated too (then placed in the display window's).
    super::check_budget(path, number, (dw, dh), opts)?;
    super::check_budget(path, number, (data_size.x(), data_size.y()), opts)?;
    // Every chunk has an 8-byte offset and at least an 8-byte leader: a
    // file too short for them declares more than it holds (checked before
    // anything frame-sized is allocated).
    let chunks: usize = meta.headers.iter().map(|h| h.chunk_count).sum();
    if chunks.saturating_mul(16) > bytes.len() {
        return Err(err(format!(
            "the file ({} bytes) is too short for the {chunks} chunks its header declares",
            bytes.len()
        )));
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
    let file_space = header.shared_attributes.chromaticities.map_or(FileSpace::Absent, |c| {
        FileSpace::of(Chromaticities {
            red: [c.red.x() as f64, c.red.y() as f64],
            green: [c.green.x() as f64, c.green.y() as f64],
            blue: [c.blue.x() as f64, c.blue.y() as f64],
            white: [c.white.x() as f64, c.white.y() as f64],
        })
    });
    let colour = file.opts.colour(file_space, Chromaticities::REC709);
    let fps = header
        .own_attributes
        .frames_per_second
        .filter(|r| r.1 > 0 && r.0 > 0)
        .map(|r| r.0 as f64 / r.1 as f64);
    // cd/m² of RGB (1, 1, 1), the standard attribute of an absolute file.
    let white_luminance =
        header.own_attributes.white_luminance.map(|v| v as f64).filter(|v| v.is_finite() && *v > 0.0);
    Ok(Header { size: (dw, dh), colour, fps, white_luminance, cand, meta, headers_end })
}

/// Checks every flat chunk's declared data size against the bytes that
/// follow it, before the `exr` crate reads a chunk: it reserves
/// `min(declared, largest block)` bytes first, and a bad header can make the
/// largest block gigabytes (a 1.5 KB fuzzed file asked for 1.8 GB). A chunk
/// is `[part: i32 if multi-part] y: i32 | tile: 4 × i32, size: i32, data`.
/// The crate finds chunks two ways, so both are walked: through the offset
/// tables that follow the headers (at `headers_end`), and one after another
/// from the end of the tables. Deep parts are left to the crate (eyetone
/// refuses them anyway).
fn check_chunk_sizes(
    bytes: &[u8],
    headers_end: usize,
    meta: &exr::meta::MetaData,
) -> std::result::Result<(), String> {
    let multi = meta.requirements.is_multilayer();
    let u64_at = |at: usize| {
        bytes.get(at..at.saturating_add(8)).map(|b| u64::from_le_bytes(b.try_into().unwrap_or([0; 8])))
    };
    let i32_at = |at: usize| {
        bytes.get(at..at.saturating_add(4)).map(|b| i32::from_le_bytes(b.try_into().unwrap_or([0; 4])))
    };
    // The declared size of the chunk at `at`, checked; `None` where the
    // crate will fail on its own (no such part, deep, past the end).
    let chunk = |at: usize| -> std::result::Result<Option<(usize, usize)>, String> {
        let part = if multi { i32_at(at).and_then(|p| usize::try_from(p).ok()) } else { Some(0) };
        let Some(h) = part.and_then(|p| meta.headers.get(p)) else { return Ok(None) };
        if h.deep {
            return Ok(None);
        }
        let leader = 4 * usize::from(multi) + if h.blocks.has_tiles() { 16 } else { 4 };
        let Some(size) = at.checked_add(leader).and_then(i32_at) else { return Ok(None) };
        let left = bytes.len().saturating_sub(at.saturating_add(leader + 4));
        if size < 0 || size as usize > left {
            return Err(format!(
                "a chunk at byte {at} declares {size} bytes of data, but only {left} bytes follow it"
            ));
        }
        Ok(Some((leader + 4, size as usize)))
    };
    let mut table = headers_end;
    for h in &meta.headers {
        for k in 0..h.chunk_count {
            let Some(offset) = u64_at(table.saturating_add(8 * k)) else {
                return Err("the file ends inside its chunk offset table".into());
            };
            // A bad offset is the crate's to report; only a size it would
            // reserve memory for is checked here.
            if let Ok(at) = usize::try_from(offset) {
                chunk(at)?;
            }
        }
        table = table.saturating_add(8 * h.chunk_count);
    }
    let mut at = table;
    for _ in 0..meta.headers.iter().map(|h| h.chunk_count).sum::<usize>() {
        match chunk(at)? {
            Some((leader, size)) => at = at.saturating_add(leader + size),
            None => break,
        }
    }
    Ok(())
}

/// Checks the size counters at the head of every DWAA/DWAB chunk against
/// what the chunk's pixels can need, before the `exr` crate sees them: it
/// hands an unchecked size to its inflater as a capacity, and an absurd one
/// is an allocation failure, which aborts the process (no `catch_unwind`
/// can save it). Each of the eleven little-endian u64 counters (OpenEXR's
/// `DataSizesSingle`) must stay under twice the chunk's raw size plus
/// 64 KiB, and the compressed sizes under the chunk's length.
fn check_dwa_chunks(bytes: &[u8], meta: &exr::meta::MetaData) -> std::result::Result<(), String> {
    use exr::block::chunk::CompressedBlock;
    use exr::compression::Compression as C;
    if !meta.headers.iter().any(|h| matches!(h.compression, C::DWAA(_) | C::DWAB(_))) {
        return Ok(());
    }
    let chunks = exr::block::read(std::io::Cursor::new(bytes), false)
        .and_then(|r| r.all_chunks(false))
        .map_err(|e| format!("cannot read the chunks: {e}"))?;
    for chunk in chunks {
        let chunk = chunk.map_err(|e| format!("cannot read a chunk: {e}"))?;
        let Some(header) = meta.headers.get(chunk.layer_index) else { continue };
        if !matches!(header.compression, C::DWAA(_) | C::DWAB(_)) {
            continue;
        }
        let bounds = header
            .get_block_data_indices(&chunk.compressed_block)
            .and_then(|i| header.get_absolute_block_pixel_coordinates(i))
            .map_err(|e| format!("a DWA chunk lies outside the image: {e}"))?;
        let per_pixel: usize = header.channels.list.iter().map(|c| c.sample_type.bytes_per_sample()).sum();
        let raw = bounds.size.area().saturating_mul(per_pixel);
        let data = match &chunk.compressed_block {
            CompressedBlock::ScanLine(b) => &b.compressed_pixels_le,
            CompressedBlock::Tile(t) => &t.compressed_pixels_le,
            _ => continue,
        };
        // Empty, or stored raw because compression would not have helped.
        if data.is_empty() || data.len() == raw {
            continue;
        }
        let counter =
            |k: usize| data.get(8 * k..8 * k + 8).map(|b| u64::from_le_bytes(b.try_into().unwrap_or([0; 8])));
        let at = bounds.position.y();
        let Some(counters) = (0..11).map(counter).collect::<Option<Vec<u64>>>() else {
            return Err(format!("the DWA chunk at row {at} is cut short in its header"));
        };
        let limit = 2 * raw as u64 + 65536;
        let names = [
            "version",
            "unknown-data size",
            "unknown-data compressed size",
            "AC compressed size",
            "DC compressed size",
            "RLE compressed size",
            "RLE size",
            "RLE raw size",
            "AC count",
            "DC count",
        ];
        for (k, name) in names.iter().enumerate().skip(1) {
            let bound = if (2..=5).contains(&k) { data.len() as u64 } else { limit };
            if counters[k] > bound {
                return Err(format!(
                    "the DWA chunk at row {at} claims a {name} of {} bytes, more than its {} pixels can need ({bound})",
                    counters[k],
                    bounds.size.area()
                ));
            }
        }
    }
    Ok(())
}

/// Decodes an OpenEXR file.
pub(super) fn read(file: &FileBytes<'_>) -> Result<Pixels> {
    let FileBytes { bytes, path, number, opts, pool, early } = *file;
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
    let early = early.filter(|_| as_is).map(|rows| EarlyStart {
        rows,
        colour: &colour,
        nits_per_unit: calibration.nits_per_unit,
    });
    let (data, alpha, size, origin) = match read_blocks(bytes, &cand, header, pool, want_alpha, early) {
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

/// The chosen channels of `bytes` as data-window planes, decoded block by
/// block straight into them (no intermediate image of half samples: one
/// pass over the pixels fewer, and no frame-sized allocation that the
/// pipeline cannot recycle). `None` when the channels need [`read_image`]:
/// luminance/chroma, or uint samples. Blocks of other parts and of smaller
/// mip levels are skipped unread.
fn read_blocks(
    bytes: &[u8],
    cand: &Candidate,
    header: &exr::meta::header::Header,
    pool: Buffers<'_, f32>,
    want_alpha: bool,
    early: Option<EarlyStart<'_>>,
) -> Option<std::result::Result<Planes, String>> {
    let colour: &[&str] = match cand.kind {
        Kind::Rgb => &["R", "G", "B"],
        Kind::Lum => &["Y"],
        Kind::LumChroma => return None,
    };
    let list = &header.channels.list;
    let has =
        |base: &str| list.iter().any(|c| split_channel(&c.name.to_string()) == (cand.prefix.as_str(), base));
    let with_alpha = want_alpha && has("A");
    let bases: Vec<&str> = colour.iter().copied().chain(with_alpha.then_some("A")).collect();
    // Channel index in the part → plane, and whether its samples are half.
    let mut target: Vec<Option<(usize, bool)>> = vec![None; list.len()];
    for (k, base) in bases.iter().enumerate() {
        let i = list.iter().position(|c| {
            let n = c.name.to_string();
            split_channel(&n) == (cand.prefix.as_str(), *base)
        })?;
        let half = match list[i].sample_type {
            SampleType::F16 => true,
            SampleType::F32 => false,
            SampleType::U32 => return None,
        };
        target[i] = Some((k, half));
    }
    let (w, h) = (header.layer_size.x(), header.layer_size.y());
    // Pixels no block covers are black. Scanline blocks write whole rows, so
    // there the rows nobody wrote are zeroed afterwards instead of the whole
    // planes before (a frame-sized memset saved); tiles are zeroed first.
    let scanlines = matches!(header.blocks, exr::meta::BlockDescription::ScanLines);
    let mut planes: Vec<Vec<f32>> = (0..bases.len())
        .map(|_| if scanlines { pool.take_overwritten(w * h, 0.0) } else { pool.take_filled(w * h, 0.0) })
        .collect();
    let mut written = vec![false; if scanlines { bases.len() * h } else { 0 }];
    // Scanline blocks of three colour planes: rows calibrated as they come.
    let early = early
        .filter(|e| scanlines && colour.len() == 3 && e.rows.start(w, h, e.colour, e.nits_per_unit))
        .map(|e| e.rows);
    let decoded = decode_blocks(bytes, cand.part, header, &target, (&mut planes, &mut written), early);
    if let Err(e) = decoded {
        for p in planes {
            pool.give(p);
        }
        return Some(Err(e));
    }
    for (plane, written) in planes.iter_mut().zip(written.chunks_exact(h.max(1))) {
        for (row, _) in plane.chunks_exact_mut(w.max(1)).zip(written).filter(|(_, &done)| !done) {
            row.fill(0.0);
        }
    }
    let alpha = if with_alpha { planes.pop() } else { None };
    let rgb = match <[Vec<f32>; 3]>::try_from(planes) {
        Ok(rgb) => rgb,
        Err(mut one) => {
            let y = one.pop().unwrap_or_default();
            [pool.take_copy(&y), pool.take_copy(&y), y]
        }
    };
    Some(Ok((rgb, alpha)))
}

/// Decodes part `part`'s full-resolution blocks into `planes` (channel `i`
/// of the part goes to plane `target[i].0`, half if `target[i].1`), marking
/// in `written` (plane-major, one flag a row) the scanline rows it wrote.
/// Returns how many chunks eyetone's decoders took and how many the `exr`
/// crate's.
fn decode_blocks(
    bytes: &[u8],
    part: usize,
    header: &exr::meta::header::Header,
    target: &[Option<(usize, bool)>],
    (planes, written): (&mut [Vec<f32>], &mut [bool]),
    early: Option<&dyn super::EarlyRows>,
) -> std::result::Result<(usize, usize), String> {
    let (w, h) = (header.layer_size.x(), header.layer_size.y());
    let scanlines = matches!(header.blocks, exr::meta::BlockDescription::ScanLines);
    use exr::block::reader::ChunksReader as _;
    let mut chunks = exr::block::read(std::io::Cursor::new(bytes), false)
        .and_then(|r| r.filter_chunks(false, |_, _, block| block.layer == part && block.level == Vec2(0, 0)))
        .map_err(|e| e.to_string())?;
    let mut put = Lines { target, planes, written, size: (w, h), scanlines, early, calibrated: 0 };
    // Ours where it reads the block exactly, else the `exr` crate's.
    let fast = super::exr_codec::handles(header);
    let u16s = super::exr_codec::words_per_sample(header);
    let (mut ours, mut theirs) = (0, 0);
    // The decoders' working memory stays with the thread, frame to frame.
    thread_local! {
        static SCRATCH: std::cell::RefCell<super::exr_codec::BlockScratch> = Default::default();
    }
    use super::exr_codec::PIZ_AT_ONCE;
    let groups = fast && header.compression == exr::compression::Compression::PIZ;
    SCRATCH.with_borrow_mut(|scratch| {
        let mut group: Vec<exr::block::chunk::Chunk> = Vec::with_capacity(PIZ_AT_ONCE);
        loop {
            // PIZ blocks several at a time (their Huffman streams overlap).
            group.clear();
            for chunk in chunks.by_ref().take(if groups { PIZ_AT_ONCE } else { 1 }) {
                group.push(chunk.map_err(|e| e.to_string())?);
            }
            if group.is_empty() {
                break;
            }
            if let Ok(many) = <&[_; PIZ_AT_ONCE]>::try_from(&group[..]) {
                let many = many.each_ref();
                if let Some(blocks) = super::exr_codec::decompress_many(header, &u16s, many, scratch) {
                    for (block, chunk) in blocks.into_iter().zip(many) {
                        match block {
                            Ok(b) => {
                                put.block(&b, &u16s)?;
                                ours += 1;
                            }
                            Err(_) => {
                                put.by_the_exr_crate(chunk.clone(), chunks.meta_data(), &header.channels)?;
                                theirs += 1;
                            }
                        }
                    }
                    continue;
                }
            }
            for chunk in group.drain(..) {
                if fast {
                    if let Ok(b) = super::exr_codec::decompress(header, &u16s, &chunk, scratch) {
                        put.block(&b, &u16s)?;
                        ours += 1;
                        continue;
                    }
                }
                put.by_the_exr_crate(chunk, chunks.meta_data(), &header.channels)?;
                theirs += 1;
            }
        }
        Ok::<(), String>(())
    })?;
    Ok((ours, theirs))
}

use super::exr_codec::Line;

/// Where decoded lines go: channel `c` of the part to plane
/// `target[c].0` (half samples if `target[c].1`), marking scanline rows.
struct Lines<'a> {
    target: &'a [Option<(usize, bool)>],
    planes: &'a mut [Vec<f32>],
    written: &'a mut [bool],
    size: (usize, usize),
    scanlines: bool,
    /// Where rows go once all three colour planes hold them.
    early: Option<&'a dyn super::EarlyRows>,
    /// Rows handed to the calibrator: final, so a block that repeats them
    /// (a damaged file) is not written over them.
    calibrated: usize,
}

/// What [`read_blocks`] needs to start calibrating rows as they come.
struct EarlyStart<'a> {
    rows: &'a dyn super::EarlyRows,
    colour: &'a InputColour,
    nits_per_unit: f64,
}

impl Lines<'_> {
    /// Hands the calibrator the rows that all three colour planes now hold
    /// from the top down: in scanline blocks in increasing order, each row
    /// as soon as its last colour line is written, while it is in cache;
    /// blocks in any other order wait.
    fn calibrate(&mut self) {
        let Some(early) = self.early else { return };
        let h = self.size.1;
        let mut upto = self.calibrated;
        while upto < h && (0..3).all(|k| self.written[k * h + upto]) {
            upto += 1;
        }
        if upto > self.calibrated {
            let [r, g, b, ..] = self.planes else { return };
            early.advance([r, g, b], upto);
            self.calibrated = upto;
        }
    }

    /// Every line of `chunk`, decoded by the `exr` crate (a chunk eyetone's
    /// decoders do not read) of a part with `channels`.
    fn by_the_exr_crate(
        &mut self,
        chunk: exr::block::chunk::Chunk,
        meta: &exr::meta::MetaData,
        channels: &exr::meta::attribute::ChannelList,
    ) -> std::result::Result<(), String> {
        let block =
            exr::block::UncompressedBlock::decompress_chunk(chunk, meta, false).map_err(|e| e.to_string())?;
        for line in block.lines(channels) {
            let (x, y) = (line.location.position.x(), line.location.position.y());
            self.line(line.location.channel, (x, y), line.location.sample_count, Line::Bytes(line.value))?;
        }
        Ok(())
    }

    /// Every line of a block eyetone's decoders read, whose channels have
    /// `u16s` 16-bit words a sample.
    fn block(&mut self, b: &super::exr_codec::Block<'_>, u16s: &[usize]) -> std::result::Result<(), String> {
        let (x, w) = (b.position.x(), b.size.x());
        b.lines(u16s, |c, y, line| self.line(c, (x, y), w, line))
    }

    /// `n` samples of channel `c` at pixel `(x, y)` of the data window
    /// (bytes native-endian: the `exr` crate's, or eyetone's on the
    /// little-endian hosts it decodes on).
    fn line(
        &mut self,
        c: usize,
        (x, y): (usize, usize),
        n: usize,
        value: Line<'_>,
    ) -> std::result::Result<(), String> {
        let Some((k, half)) = self.target.get(c).copied().flatten() else {
            return Ok(());
        };
        let (w, h) = self.size;
        let dst = (x + n <= w && y < h).then(|| &mut self.planes[k][y * w + x..y * w + x + n]);
        let Some(dst) = dst else {
            return Err("a block lies outside the data window".into());
        };
        if self.scanlines {
            if x != 0 || n != w {
                return Err("a scanline block holds a partial row".into());
            }
            if y < self.calibrated {
                return Ok(());
            }
            self.written[k * h + y] = true;
        }
        use super::exr_codec::convert::{half_table, split_to_f32, words_to_f32};
        let table = half_table();
        match (value, half) {
            (Line::Bytes(b), true) => {
                for (d, b) in dst.iter_mut().zip(b.chunks_exact(2)) {
                    *d = table[u16::from_ne_bytes([b[0], b[1]]) as usize];
                }
            }
            (Line::Bytes(b), false) => {
                for (d, b) in dst.iter_mut().zip(b.chunks_exact(4)) {
                    *d = f32::from_ne_bytes([b[0], b[1], b[2], b[3]]);
                }
            }
            (Line::Split(lo, hi), true) => split_to_f32(lo, hi, dst, table),
            (Line::Split(lo, hi), false) => {
                for ((d, l), h) in dst.iter_mut().zip(lo.chunks_exact(2)).zip(hi.chunks_exact(2)) {
                    *d = f32::from_le_bytes([l[0], h[0], l[1], h[1]]);
                }
            }
            (Line::Words(v), true) => words_to_f32(v, dst, table),
            (Line::Words(v), false) => {
                for (d, w) in dst.iter_mut().zip(v.chunks_exact(2)) {
                    *d = f32::from_bits(w[0] as u32 | (w[1] as u32) << 16);
                }
            }
            (Line::Indexed(v, values), true) => {
                for (d, &i) in dst.iter_mut().zip(v) {
                    *d = values[i as usize];
                }
            }
            // Only blocks whose every channel is half are indexed.
            (Line::Indexed(..), false) => return Err("a float channel's samples came indexed".into()),
        }
        if self.scanlines && y == self.calibrated && k < 3 {
            self.calibrate();
        }
        Ok(())
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::ReadOptions;
    use std::path::Path;

    /// Both decoders on one file: the block decoder must give the image
    /// reader's planes bit for bit, or fail where it fails (a decoder panic,
    /// which `decode_frame` catches, counts as failing). `None` when the file
    /// is not one the block decoder takes.
    fn compare(bytes: &[u8]) -> Option<bool> {
        use std::panic::{catch_unwind, AssertUnwindSafe};
        let meta =
            catch_unwind(|| exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(bytes), false))
                .ok()?
                .ok()?;
        let cand = choose(&candidates(&meta), None)?;
        let header = &meta.headers[cand.part];
        let pool = Buffers::FRESH;
        let panicked = || "decoder panicked".to_string();
        let fast = catch_unwind(AssertUnwindSafe(|| read_blocks(bytes, &cand, header, pool, true, None)))
            .unwrap_or_else(|_| Some(Err(panicked())))?;
        let general =
            catch_unwind(AssertUnwindSafe(|| read_image(bytes, &cand, &Chromaticities::REC709, pool, true)))
                .unwrap_or_else(|_| Err(panicked()));
        Some(match (fast, general) {
            (Ok((a, aa)), Ok((b, ba, size, origin))) => {
                assert_eq!((size, origin), (header.layer_size, header.own_attributes.layer_position));
                let same = |a: &Vec<f32>, b: &Vec<f32>| {
                    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
                };
                a.iter().zip(&b).all(|(a, b)| same(a, b))
                    && match (&aa, &ba) {
                        (Some(x), Some(y)) => same(x, y),
                        (None, None) => true,
                        _ => false,
                    }
            }
            (Err(_), Err(_)) => true,
            (a, b) => panic!("one decoder failed: blocks {:?}, image {:?}", a.err(), b.err()),
        })
    }

    /// An EXR file in memory: `channels` (name, half?) with values that differ
    /// per channel, row and column (a NaN and a negative among them).
    fn exr_bytes(
        (w, h): (usize, usize),
        channels: &[(&str, bool)],
        blocks: Blocks,
        compression: Compression,
        origin: Vec2<i32>,
        mip: bool,
    ) -> Vec<u8> {
        let samples = |k: usize, (lw, lh): (usize, usize), half: bool| {
            let v = (0..lw * lh).map(move |i| match (i * 7 + k * 13) % 101 {
                0 => f32::NAN,
                1 => -2.5,
                m => (m as f32 * 0.37 + k as f32).exp2() / 64.0,
            });
            if half {
                FlatSamples::F16(v.map(f16::from_f32).collect())
            } else {
                FlatSamples::F32(v.collect())
            }
        };
        let list: SmallVec<[AnyChannel<Levels<FlatSamples>>; 4]> = channels
            .iter()
            .enumerate()
            .map(|(k, &(name, half))| {
                let levels = if mip {
                    let n = (w.max(h) as f64).log2().floor() as usize + 1;
                    let sizes = (0..n).map(|l| ((w >> l).max(1), (h >> l).max(1)));
                    Levels::Mip {
                        rounding_mode: exr::math::RoundingMode::Down,
                        level_data: sizes.map(|sz| samples(k, sz, half)).collect(),
                    }
                } else {
                    Levels::Singular(samples(k, (w, h), half))
                };
                AnyChannel::new(name, levels)
            })
            .collect();
        let enc = Encoding { compression, blocks, line_order: LineOrder::Increasing };
        let attrs = LayerAttributes { layer_position: origin, ..LayerAttributes::default() };
        let layer = Layer::new(Vec2(w, h), attrs, enc, AnyChannels::sort(list));
        let mut bytes = std::io::Cursor::new(Vec::new());
        Image::from_layer(layer).write().to_buffered(&mut bytes).expect("write test EXR");
        bytes.into_inner()
    }

    #[test]
    fn probe_reads_a_large_file_by_its_first_mib() {
        // 640×480 float RGB uncompressed: 3.7 MB, so only its head is read
        // (the header and offsets of a file this size fit in it), and a
        // file cut inside its chunks still probes as it did when read whole.
        let rgb = [("R", false), ("G", false), ("B", false)];
        let bytes =
            exr_bytes((640, 480), &rgb, Blocks::ScanLines, Compression::Uncompressed, Vec2(0, 0), false);
        assert!(bytes.len() > 1 << 21);
        let dir = tempfile::tempdir().unwrap();
        let (whole, cut) = (dir.path().join("whole.exr"), dir.path().join("cut.exr"));
        std::fs::write(&whole, &bytes).unwrap();
        std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
        for path in [&whole, &cut] {
            let info = crate::input::probe_frame(path, Some(1), &ReadOptions::default()).unwrap();
            assert_eq!((info.width, info.height), (640, 480), "{}", path.display());
        }
        // Nothing readable in the first MiB: the verdict of the whole file.
        let junk = dir.path().join("junk.exr");
        std::fs::write(&junk, vec![0x76u8; 3 << 20]).unwrap();
        let e = crate::input::probe_frame(&junk, Some(7), &ReadOptions::default()).unwrap_err().to_string();
        assert!(e.contains("junk.exr") && e.contains('7'), "{e}");
    }

    #[test]
    fn block_decoder_handles_tiles_mip_maps_data_windows_and_sample_types() {
        let rgb = [("R", true), ("G", true), ("B", true)];
        let rgba_float = [("A", false), ("B", false), ("G", false), ("R", false)];
        let layered = [("diffuse.B", true), ("diffuse.G", false), ("diffuse.R", true), ("Z", false)];
        let tiles = Blocks::Tiles(Vec2(16, 16));
        let cases: [(&str, Vec<u8>); 6] = [
            (
                "scanlines ZIP",
                exr_bytes((37, 21), &rgb, Blocks::ScanLines, Compression::ZIP16, Vec2(0, 0), false),
            ),
            (
                "float RGBA, RLE",
                exr_bytes((33, 9), &rgba_float, Blocks::ScanLines, Compression::RLE, Vec2(0, 0), false),
            ),
            (
                "tiles, PIZ, data window",
                exr_bytes((70, 45), &rgb, tiles, Compression::PIZ, Vec2(5, -3), false),
            ),
            ("tiles with mip maps", exr_bytes((40, 23), &rgb, tiles, Compression::ZIP1, Vec2(0, 0), true)),
            (
                "luminance only",
                exr_bytes(
                    (17, 11),
                    &[("Y", false)],
                    Blocks::ScanLines,
                    Compression::Uncompressed,
                    Vec2(0, 0),
                    false,
                ),
            ),
            (
                "prefixed layer, mixed types",
                exr_bytes((19, 7), &layered, Blocks::ScanLines, Compression::ZIP16, Vec2(0, 0), false),
            ),
        ];
        for (what, bytes) in &cases {
            assert_eq!(compare(bytes), Some(true), "{what}");
            let frame = super::super::decode_frame(bytes, Path::new(what), None, &ReadOptions::default());
            assert!(frame.is_ok_and(|f| f.width > 0), "{what} decodes");
        }
        // Uint samples are the image reader's alone.
        let uint = {
            let ch = AnyChannel::new("Y", FlatSamples::U32(vec![7; 12]));
            let layer = Layer::new(
                Vec2(4, 3),
                LayerAttributes::default(),
                Encoding::UNCOMPRESSED,
                AnyChannels::sort(SmallVec::from_vec(vec![ch])),
            );
            let mut bytes = std::io::Cursor::new(Vec::new());
            Image::from_layer(layer).write().to_buffered(&mut bytes).unwrap();
            bytes.into_inner()
        };
        assert_eq!(compare(&uint), None);
    }

    #[test]
    fn recycled_planes_never_leak_old_pixels() {
        // A pool full of NaN planes: every pixel must come from the file or
        // be black, never from the buffer's last frame. Row 1 of this file is
        // missing: its offset-table entry points at row 0's chunk.
        let (w, h) = (9, 4);
        let mut bytes = exr_bytes(
            (w, h),
            &[("Y", false)],
            Blocks::ScanLines,
            Compression::Uncompressed,
            Vec2(0, 0),
            false,
        );
        let u64_at = |b: &[u8], p: usize| u64::from_le_bytes(b[p..p + 8].try_into().unwrap());
        let table = (0..bytes.len() - 8 * h)
            .find(|&p| u64_at(&bytes, p) == (p + 8 * h) as u64)
            .expect("offset table");
        let first = bytes[table..table + 8].to_vec();
        bytes[table + 8..table + 16].copy_from_slice(&first);
        let decode = |pool: Buffers<'_, f32>| {
            let meta =
                exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(&bytes[..]), false).unwrap();
            let cand = choose(&candidates(&meta), None).unwrap();
            read_blocks(&bytes, &cand, &meta.headers[cand.part], pool, true, None).unwrap().unwrap().0
        };
        let dirty = crate::buffers::Recycler::new(8);
        for _ in 0..8 {
            dirty.give(vec![f32::NAN; w * h]);
        }
        let (fresh, recycled) = (decode(Buffers::FRESH), decode(Buffers::from(&dirty)));
        assert!(fresh[0][w..2 * w].iter().all(|&v| v == 0.0), "the missing row is black");
        assert!(fresh[0][..w].iter().any(|&v| v != 0.0), "the other rows are the file's");
        for (a, b) in fresh.iter().zip(&recycled) {
            assert!(a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()));
        }
    }

    /// Every `.exr` file below `dirs` (relative to the repository).
    fn exr_files(dirs: &[&str]) -> Vec<std::path::PathBuf> {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let mut files = Vec::new();
        let mut walk: Vec<_> = dirs.iter().map(|d| root.join(d)).collect();
        for d in &walk {
            assert!(d.is_dir(), "{} is not here", d.display());
        }
        while let Some(dir) = walk.pop() {
            for e in std::fs::read_dir(&dir).into_iter().flatten().flatten() {
                let p = e.path();
                if p.is_dir() {
                    walk.push(p);
                } else if p.extension().is_some_and(|x| x == "exr") {
                    files.push(p);
                }
            }
        }
        files
    }

    /// Each file that takes the block decoder decodes as the image reader
    /// does; returns (taken, compared).
    fn block_decoder_matches(files: &[std::path::PathBuf]) -> (usize, usize) {
        let (mut taken, mut compared) = (0, 0);
        for f in files {
            let bytes = std::fs::read(f).unwrap();
            compared += 1;
            if let Some(same) = compare(&bytes) {
                assert!(same, "{} decodes differently", f.display());
                taken += 1;
            }
        }
        eprintln!("{taken} of {compared} files took the block decoder and matched");
        (taken, compared)
    }

    #[test]
    fn block_decoder_equals_the_image_reader() {
        // The shipped sequences and test files (every codec, damaged ones).
        let (taken, compared) = block_decoder_matches(&exr_files(&["sequences", "tests/data"]));
        assert!(taken >= 6 && taken * 2 > compared, "{taken} of {compared} files took the block decoder");
    }

    /// The shared test corpus: tiled, mip maps, multi-part, data windows,
    /// every compression, damaged files (`--features corpus`).
    #[cfg(feature = "corpus")]
    #[test]
    fn block_decoder_equals_the_image_reader_on_the_corpus() {
        let (taken, compared) = block_decoder_matches(&exr_files(&["../shared/corpus"]));
        assert!(taken >= 30 && compared >= 60, "{taken} of {compared} corpus files took the block decoder");
    }

    /// Chunks of `bytes`' chosen part decoded by eyetone's decoders and by
    /// the `exr` crate's (None: not a file of the block decoder).
    fn decoders_taken(bytes: &[u8]) -> Option<(usize, usize, exr::compression::Compression)> {
        let meta = exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(bytes), false).ok()?;
        let cand = choose(&candidates(&meta), None)?;
        let header = &meta.headers[cand.part];
        let n = header.channels.list.len();
        let (w, h) = (header.layer_size.x(), header.layer_size.y());
        let target: Vec<Option<(usize, bool)>> =
            (0..n).map(|i| Some((i, header.channels.list[i].sample_type == SampleType::F16))).collect();
        let mut planes = vec![vec![0.0f32; w * h]; n];
        let mut written = vec![false; n * h];
        let got = decode_blocks(bytes, cand.part, header, &target, (&mut planes, &mut written), None).ok()?;
        Some((got.0, got.1, header.compression))
    }

    #[test]
    fn every_codec_s_blocks_take_eyetone_s_decoder_and_match_the_exr_crate() {
        // Each shipped sequence's first and last frame, re-encoded with each
        // codec the block decoder handles, half and float.
        use exr::prelude::*;
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("sequences");
        let mut firsts: Vec<std::path::PathBuf> = Vec::new();
        for e in std::fs::read_dir(&root).unwrap().flatten() {
            let mut frames: Vec<_> =
                std::fs::read_dir(e.path()).unwrap().flatten().map(|f| f.path()).collect();
            frames.retain(|p| p.extension().is_some_and(|x| x == "exr"));
            frames.sort();
            firsts.extend(frames.first().cloned());
            firsts.extend(frames.last().cloned());
        }
        assert!(firsts.len() >= 16, "{} frames", firsts.len());
        let codecs = [
            Compression::Uncompressed,
            Compression::RLE,
            Compression::ZIP1,
            Compression::ZIP16,
            Compression::PIZ,
        ];
        let mut seen = 0;
        for f in &firsts {
            let frame = crate::input::read_frame(f, None, &ReadOptions::default()).unwrap();
            let (w, h) = (frame.width, frame.height);
            for compression in codecs {
                for float in [false, true] {
                    let rgb = &frame.rgb;
                    let px = |p: Vec2<usize>| {
                        let i = p.y() * w + p.x();
                        (rgb[0][i] / 100.0, rgb[1][i] / 100.0, rgb[2][i] / 100.0)
                    };
                    let enc = Encoding {
                        compression,
                        blocks: Blocks::ScanLines,
                        line_order: LineOrder::Increasing,
                    };
                    let mut buf = std::io::Cursor::new(Vec::new());
                    if float {
                        let layer =
                            Layer::new((w, h), LayerAttributes::named(""), enc, SpecificChannels::rgb(px));
                        Image::from_layer(layer).write().to_buffered(&mut buf).unwrap();
                    } else {
                        let half = |p| {
                            let (r, g, b) = px(p);
                            (f16::from_f32(r), f16::from_f32(g), f16::from_f32(b))
                        };
                        let layer =
                            Layer::new((w, h), LayerAttributes::named(""), enc, SpecificChannels::rgb(half));
                        Image::from_layer(layer).write().to_buffered(&mut buf).unwrap();
                    }
                    let bytes = buf.into_inner();
                    let (ours, theirs, _) = decoders_taken(&bytes).expect("a block decoder file");
                    assert!(
                        ours > 0 && theirs == 0,
                        "{} {compression:?} float {float}: {ours} ours, {theirs} exr",
                        f.display()
                    );
                    assert_eq!(compare(&bytes), Some(true), "{} {compression:?} float {float}", f.display());
                    seen += 1;
                }
            }
        }
        eprintln!("{seen} re-encoded frames decoded by eyetone's block decoders, bit-identical");
    }

    #[test]
    fn files_written_by_openexr_itself_take_eyetone_s_decoder_and_match() {
        // tests/data/codecs: 61 × 37 frames written by OpenEXR 3.5 (PyPI),
        // every codec the block decoder handles, half (PIZ with alpha) and
        // float (incompressible noise: stored blocks); and a 40 × 100 PIZ
        // frame with alpha whose first three blocks are compressed (decoded
        // together, `PIZ_AT_ONCE`) and whose last (4 rows) is stored.
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/codecs");
        let mut n = 0;
        for e in std::fs::read_dir(&dir).unwrap().flatten() {
            let bytes = std::fs::read(e.path()).unwrap();
            let (ours, theirs, codec) = decoders_taken(&bytes).expect("a block decoder file");
            assert!(
                ours > 0 && theirs == 0,
                "{}: {codec:?}, {ours} ours, {theirs} the exr crate's",
                e.path().display()
            );
            assert_eq!(compare(&bytes), Some(true), "{}", e.path().display());
            n += 1;
        }
        assert_eq!(n, 11);
    }

    #[cfg(feature = "corpus")]
    #[test]
    fn corpus_files_of_these_codecs_take_eyetone_s_decoder() {
        // Undamaged corpus files of the codecs: every chunk ours. (Damaged
        // ones may fall back to the exr crate chunk by chunk; the block
        // decoder's equality test above covers them.)
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/corpus");
        assert!(root.is_dir(), "{} is not here", root.display());
        let mut walk = vec![root];
        let mut by_codec: std::collections::BTreeMap<String, (usize, usize, usize)> = Default::default();
        while let Some(dir) = walk.pop() {
            for e in std::fs::read_dir(&dir).into_iter().flatten().flatten() {
                let p = e.path();
                if p.is_dir() {
                    walk.push(p);
                    continue;
                }
                if p.extension().is_none_or(|x| x != "exr") {
                    continue;
                }
                let bytes = std::fs::read(&p).unwrap();
                let Ok(meta) = std::panic::catch_unwind(|| {
                    exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(&bytes[..]), false)
                }) else {
                    continue;
                };
                let Some(header) = meta.ok().and_then(|m| {
                    let c = choose(&candidates(&m), None)?;
                    Some(m.headers[c.part].clone())
                }) else {
                    continue;
                };
                if !super::super::exr_codec::handles(&header) {
                    continue;
                }
                if let Ok(Some((ours, theirs, codec))) =
                    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| decoders_taken(&bytes)))
                {
                    let e = by_codec.entry(format!("{codec:?}")).or_default();
                    e.0 += 1;
                    e.1 += ours;
                    e.2 += theirs;
                }
            }
        }
        eprintln!("corpus files, chunks ours, chunks exr's, by codec: {by_codec:?}");
        for codec in ["ZIP16", "PIZ"] {
            let (files, ours, _) = by_codec.get(codec).copied().unwrap_or_default();
            assert!(files >= 1 && ours > 0, "{codec}: {files} files, {ours} chunks ours");
        }
        let (ours, theirs) = by_codec.values().fold((0, 0), |a, v| (a.0 + v.1, a.1 + v.2));
        assert!(theirs * 50 < ours, "{theirs} chunks fell back to the exr crate, {ours} ours");
    }
}
