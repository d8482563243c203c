//! An EXR's header as eyetone reads it: the chosen layer, its size,
//! chromaticities, calibration and view, checked before any pixel is decoded.

use super::*;

/// An OpenEXR file's header, read and checked: the part and channels to
/// decode, and what the frame will be.
pub(super) struct Header {
    pub(super) meta: exr::meta::MetaData,
    pub(super) cand: Candidate,
    /// The display window's size, which is the frame's.
    pub(super) size: (usize, usize),
    /// The space the frame is read in (the option's, the file's, or Rec.709).
    pub(super) colour: InputColour,
    pub(super) fps: Option<f64>,
    /// The `whiteLuminance` attribute, cd/m² of RGB (1, 1, 1).
    pub(super) white_luminance: Option<f64>,
    /// Byte position where the headers end and the offset tables begin.
    pub(super) headers_end: usize,
}

/// The frame an OpenEXR file holds, from its header alone.
pub(crate) fn probe(file: &DecodeJob<'_>) -> Result<crate::input::FrameInfo> {
    let h = header(file)?;
    let calibration = crate::input::Calibration::resolve(file.opts.nits_per_unit, h.white_luminance);
    Ok(crate::input::FrameInfo { width: h.size.0, height: h.size.1, fps: h.fps, calibration, view: None })
}

/// Reads and checks an OpenEXR file's header.
pub(super) fn header(file: &DecodeJob<'_>) -> Result<Header> {
    let DecodeJob { bytes, path, number, opts, file_len, .. } = *file;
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
    // The data window's planes are allocated too (then placed in the display
    // window's, when it is not the same).
    let data_pixels = data_size.x() * data_size.y();
    let extra_pixels = if (data_size.x(), data_size.y()) == (dw, dh) { 0 } else { data_pixels };
    let alpha = header
        .channels
        .list
        .iter()
        .any(|c| split_channel(&c.name.to_string()) == (cand.prefix.as_str(), "A"));
    crate::input::check_budget((path, number), (dw, dh), extra_pixels, (file_len, alpha), opts)?;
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
