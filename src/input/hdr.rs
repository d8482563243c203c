//! Radiance picture (RGBE, `.hdr`/`.pic`) decoding, hand-written because the
//! format is small and the `image` crate would bring a whole codec stack:
//! flat, new-style run-length and old-style run-length scanlines, the
//! `EXPOSURE` and `PRIMARIES` header lines, and standard `-Y H +X W` or
//! flipped resolution strings. Luminance is `179 · Y` unless
//! `--nits-per-unit` says otherwise (docs/science.md §0).

use super::{DecodeJob, Pixels, MAX_PIXELS};
use crate::colour::{Chromaticities, FileSpace, InputSpace};
use crate::error::{Error, Result};

/// A Radiance file's header, read and checked.
struct Header {
    /// Where the pixel data starts.
    data_at: usize,
    width: usize,
    height: usize,
    flip_x: bool,
    flip_y: bool,
    exposure: f64,
    /// The `PRIMARIES` line's, if there is one.
    primaries: FileSpace,
    xyze: bool,
    /// The `VIEW=` lines' view.
    view: Option<super::FileView>,
}

/// The frame a Radiance file holds, from its header alone.
pub(super) fn probe(file: &DecodeJob<'_>) -> Result<super::FrameInfo> {
    let h = header(file)?;
    let calibration =
        super::Calibration::resolve(file.opts.nits_per_unit, Some(super::RADIANCE_NITS_PER_UNIT));
    Ok(super::FrameInfo { width: h.width, height: h.height, fps: None, calibration, view: h.view })
}

/// Reads and checks a Radiance file's header.
fn header(file: &DecodeJob<'_>) -> Result<Header> {
    let DecodeJob { bytes, path, number, .. } = *file;
    let err = |reason: String| Error::decode(path, number, reason);
    let mut pos = 0usize;
    let mut line = || -> Option<String> {
        let start = pos;
        let end = bytes[start..].iter().position(|&b| b == b'\n')? + start;
        pos = end + 1;
        Some(String::from_utf8_lossy(&bytes[start..end]).trim_end_matches('\r').to_string())
    };
    let mut exposure = 1.0f64;
    let mut primaries = FileSpace::Absent;
    let mut xyze = false;
    let mut view_options = String::new();
    loop {
        let l = line().ok_or_else(|| err("truncated Radiance header".into()))?;
        if l.is_empty() {
            break;
        }
        if let Some(v) = l.strip_prefix("FORMAT=") {
            match v.trim() {
                "32-bit_rle_rgbe" => {}
                "32-bit_rle_xyze" => xyze = true,
                other => return Err(err(format!("unsupported Radiance FORMAT {other}"))),
            }
        } else if let Some(v) = l.strip_prefix("EXPOSURE=") {
            let e: f64 = v.trim().parse().map_err(|_| err(format!("bad EXPOSURE line {l:?}")))?;
            if !(e.is_finite() && e > 0.0) {
                return Err(err(format!("bad EXPOSURE value {e}")));
            }
            exposure *= e;
        } else if let Some(v) = l.strip_prefix("VIEW=") {
            view_options.push(' ');
            view_options.push_str(v.trim());
        } else if let Some(v) = l.strip_prefix("PRIMARIES=") {
            let p: Vec<f64> = v.split_whitespace().filter_map(|s| s.parse().ok()).collect();
            if p.len() == 8 {
                primaries = FileSpace::of(Chromaticities {
                    red: [p[0], p[1]],
                    green: [p[2], p[3]],
                    blue: [p[4], p[5]],
                    white: [p[6], p[7]],
                });
            } else {
                primaries =
                    FileSpace::Invalid(Chromaticities { red: [f64::NAN; 2], ..Chromaticities::RADIANCE });
            }
        }
    }
    let res = line().ok_or_else(|| err("missing resolution line".into()))?;
    let parts: Vec<&str> = res.split_whitespace().collect();
    if parts.len() != 4 {
        return Err(err(format!("bad resolution line {res:?}")));
    }
    let parse = |s: &str| -> Result<usize> {
        s.parse::<usize>().map_err(|_| err(format!("bad resolution line {res:?}")))
    };
    // Only Y-major layouts (the standard); X-major pictures are rare.
    let (flip_y, h, flip_x, w) = match (parts[0], parts[2]) {
        ("-Y", "+X") => (false, parse(parts[1])?, false, parse(parts[3])?),
        ("+Y", "+X") => (true, parse(parts[1])?, false, parse(parts[3])?),
        ("-Y", "-X") => (false, parse(parts[1])?, true, parse(parts[3])?),
        ("+Y", "-X") => (true, parse(parts[1])?, true, parse(parts[3])?),
        _ => return Err(err(format!("unsupported resolution layout {res:?}"))),
    };
    if w == 0 || h == 0 || w.checked_mul(h).is_none_or(|n| n > MAX_PIXELS) {
        return Err(err(format!("picture of {w} x {h} pixels is empty or too large")));
    }
    super::check_budget((path, number), (w, h), 0, (file.file_len, false), file.opts)?;
    let view = super::FileView::from_radiance(&view_options);
    Ok(Header { data_at: pos, width: w, height: h, flip_x, flip_y, exposure, primaries, xyze, view })
}

/// Decodes a Radiance file.
pub(super) fn read(file: &DecodeJob<'_>) -> Result<Pixels> {
    let DecodeJob { bytes, path, number, opts, pool, .. } = *file;
    let err = |reason: String| Error::decode(path, number, reason);
    let Header { data_at, width: w, height: h, flip_x, flip_y, exposure, primaries, xyze, .. } =
        header(file)?;
    let data = &bytes[data_at..];
    let mut scan = vec![[0u8; 4]; w];
    // A picture its data could plausibly hold (new-style run-length coding
    // packs at most 127 samples into 2 bytes) gets its planes at once,
    // zeroed (a zero exponent is black). Any other grows row by row as its
    // rows decode, so a short file that declares a huge picture fails at
    // its first missing row having allocated only what it held (old-style
    // runs can legitimately pack more, so such files are not refused).
    let plausible = (w as u64).saturating_mul(h as u64) <= (data.len() as u64).saturating_mul(64);
    let mut rgb: [Vec<f32>; 3] =
        std::array::from_fn(|_| if plausible { pool.take_filled(w * h, 0.0) } else { Vec::new() });
    let mut p = 0usize;
    for row in 0..h {
        p = read_scanline(data, p, &mut scan)
            .ok_or_else(|| err(format!("truncated or corrupt pixel data at scanline {row}")))?;
        if !plausible {
            for plane in rgb.iter_mut() {
                plane.resize((row + 1) * w, 0.0);
            }
        }
        // Rows land in file order; a bottom-up picture is turned over below.
        for (x, px) in scan.iter().enumerate() {
            let xx = if flip_x { w - 1 - x } else { x };
            let i = row * w + xx;
            if px[3] == 0 {
                continue;
            }
            // Radiance's colr_color: (m + 0.5) · 2^(e − 136).
            let f = (px[3] as i32 - 136) as f64;
            let scale = 2f64.powf(f) / exposure;
            for c in 0..3 {
                rgb[c][i] = ((px[c] as f64 + 0.5) * scale) as f32;
            }
        }
    }
    if flip_y {
        for plane in rgb.iter_mut() {
            for y in 0..h / 2 {
                let (top, bottom) = plane.split_at_mut((h - 1 - y) * w);
                top[y * w..(y + 1) * w].swap_with_slice(&mut bottom[..w]);
            }
        }
    }
    // XYZE pictures hold CIE XYZ (equal-energy white, as Radiance's):
    // read in that space, as any other.
    let file_space = if xyze { FileSpace::Given(InputSpace::Xyz.chromaticities()) } else { primaries };
    let colour = opts.colour(file_space, Chromaticities::RADIANCE);
    let file_nits = Some(super::RADIANCE_NITS_PER_UNIT);
    let calibration = super::Calibration::resolve(opts.nits_per_unit, file_nits);
    Ok(Pixels {
        width: w,
        height: h,
        rgb,
        colour,
        calibration,
        file_nits_per_unit: file_nits,
        fps: None,
        alpha: None,
    })
}

/// Decodes one scanline starting at `p`; returns the position after it.
fn read_scanline(data: &[u8], mut p: usize, scan: &mut [[u8; 4]]) -> Option<usize> {
    let w = scan.len();
    let head = data.get(p..p + 4)?;
    if (8..0x8000).contains(&w) && head[0] == 2 && head[1] == 2 && head[2] & 0x80 == 0 {
        // New-style RLE: four planes, each run-length coded.
        if ((head[2] as usize) << 8 | head[3] as usize) != w {
            return None;
        }
        p += 4;
        for c in 0..4 {
            let mut x = 0;
            while x < w {
                let code = *data.get(p)? as usize;
                p += 1;
                if code > 128 {
                    let n = code - 128;
                    let v = *data.get(p)?;
                    p += 1;
                    if x + n > w {
                        return None;
                    }
                    for px in &mut scan[x..x + n] {
                        px[c] = v;
                    }
                    x += n;
                } else {
                    let n = code;
                    if n == 0 || x + n > w {
                        return None;
                    }
                    let src = data.get(p..p + n)?;
                    for (px, &v) in scan[x..x + n].iter_mut().zip(src) {
                        px[c] = v;
                    }
                    p += n;
                    x += n;
                }
            }
        }
        return Some(p);
    }
    // Flat pixels, possibly with old-style runs (1,1,1,count).
    let mut x = 0;
    let mut shift = 0u32;
    while x < w {
        let px = data.get(p..p + 4)?;
        p += 4;
        if px[0] == 1 && px[1] == 1 && px[2] == 1 {
            if x == 0 {
                return None;
            }
            let n = (px[3] as usize).checked_shl(shift)?;
            if x + n > w {
                return None;
            }
            let prev = scan[x - 1];
            for q in &mut scan[x..x + n] {
                *q = prev;
            }
            x += n;
            shift += 8;
            if shift > 24 {
                return None;
            }
        } else {
            scan[x] = [px[0], px[1], px[2], px[3]];
            x += 1;
            shift = 0;
        }
    }
    Some(p)
}
