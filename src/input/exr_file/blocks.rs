//! Decoding an EXR's blocks (scanline or tiled, in parallel) into the
//! frame's planes, calibrating each row once all three colour planes hold
//! it, and luminance–chroma files converted to RGB.

use super::*;

/// The chosen channels of `bytes` as data-window planes, decoded block by
/// block straight into them (no intermediate image of half samples: one
/// pass over the pixels fewer, and no frame-sized allocation that the
/// pipeline cannot recycle). `None` when the channels need [`read_image`]:
/// luminance/chroma, or uint samples. Blocks of other parts and of smaller
/// mip levels are skipped unread.
pub(super) fn read_blocks(
    file: ExrBytes<'_>,
    cand: &Candidate,
    pool: Buffers<'_, f32>,
    want_alpha: bool,
    early: Option<ArrivalStart<'_>>,
) -> Option<std::result::Result<Planes, String>> {
    let header = &file.meta.headers[cand.part];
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
    let decoded = decode_blocks(file, cand.part, &target, (&mut planes, &mut written), early);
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

/// An OpenEXR file's bytes, its headers, and where its offset tables start.
#[derive(Clone, Copy)]
pub(super) struct ExrBytes<'a> {
    pub(super) bytes: &'a [u8],
    pub(super) meta: &'a exr::meta::MetaData,
    pub(super) headers_end: usize,
}

/// Decodes part `part`'s full-resolution blocks into `planes` (channel `i`
/// of the part goes to plane `target[i].0`, half if `target[i].1`), marking
/// in `written` (plane-major, one flag a row) the scanline rows it wrote.
/// Returns how many chunks eyetone's decoders took and how many the `exr`
/// crate's.
pub(super) fn decode_blocks(
    file: ExrBytes<'_>,
    part: usize,
    target: &[Option<(usize, bool)>],
    (planes, written): (&mut [Vec<f32>], &mut [bool]),
    early: Option<&dyn crate::input::RowsOnArrival>,
) -> std::result::Result<(usize, usize), String> {
    let header = &file.meta.headers[part];
    let (w, h) = (header.layer_size.x(), header.layer_size.y());
    let scanlines = matches!(header.blocks, exr::meta::BlockDescription::ScanLines);
    let chunks = super::chunks::part_chunks(file.bytes, file.headers_end, file.meta, part)?;
    let mut put = PlaneWriter { target, planes, written, size: (w, h), scanlines, early, calibrated: 0 };
    // Ours where it reads the block exactly, else the `exr` crate's.
    let fast = crate::input::exr_codec::handles(header);
    let u16s = crate::input::exr_codec::words_per_sample(header);
    let (mut ours, mut theirs) = (0, 0);
    // The decoders' working memory stays with the thread, frame to frame.
    thread_local! {
        static SCRATCH: std::cell::RefCell<crate::input::exr_codec::BlockScratch> = Default::default();
    }
    use crate::input::exr_codec::{decompress, decompress_many, PIZ_AT_ONCE};
    let groups = fast && header.compression == exr::compression::Compression::PIZ;
    let mut theirs_of = |put: &mut PlaneWriter<'_>, chunk: &crate::input::exr_codec::RawChunk<'_>| {
        theirs += 1;
        put.by_the_exr_crate(chunk.to_chunk(part), file.meta, &header.channels)
    };
    SCRATCH.with_borrow_mut(|scratch| {
        // PIZ blocks several at a time (their Huffman streams overlap).
        for group in chunks.chunks(if groups { PIZ_AT_ONCE } else { 1 }) {
            if let Ok(many) = <&[_; PIZ_AT_ONCE]>::try_from(group) {
                let many = many.each_ref();
                if let Some(blocks) = decompress_many(header, &u16s, many, scratch) {
                    for (block, chunk) in blocks.into_iter().zip(many) {
                        match block {
                            Ok(b) => {
                                put.block(&b, &u16s)?;
                                ours += 1;
                            }
                            Err(_) => theirs_of(&mut put, chunk)?,
                        }
                    }
                    continue;
                }
            }
            for chunk in group {
                if fast {
                    if let Ok(b) = decompress(header, &u16s, chunk, scratch) {
                        put.block(&b, &u16s)?;
                        ours += 1;
                        continue;
                    }
                }
                theirs_of(&mut put, chunk)?;
            }
        }
        Ok::<(), String>(())
    })?;
    Ok((ours, theirs))
}

/// Where decoded lines go: channel `c` of the part to plane
/// `target[c].0` (half samples if `target[c].1`), marking scanline rows.
pub(super) struct PlaneWriter<'a> {
    pub(super) target: &'a [Option<(usize, bool)>],
    pub(super) planes: &'a mut [Vec<f32>],
    pub(super) written: &'a mut [bool],
    pub(super) size: (usize, usize),
    pub(super) scanlines: bool,
    /// Where rows go once all three colour planes hold them.
    pub(super) early: Option<&'a dyn crate::input::RowsOnArrival>,
    /// Rows handed to the calibrator: final, so a block that repeats them
    /// (a damaged file) is not written over them.
    pub(super) calibrated: usize,
}

/// What [`read_blocks`] needs to start calibrating rows as they come.
pub(super) struct ArrivalStart<'a> {
    pub(super) rows: &'a dyn crate::input::RowsOnArrival,
    pub(super) colour: &'a InputColour,
    pub(super) nits_per_unit: f64,
}

impl PlaneWriter<'_> {
    /// Hands the calibrator the rows that all three colour planes now hold
    /// from the top down: in scanline blocks in increasing order, each row
    /// as soon as its last colour line is written, while it is in cache;
    /// blocks in any other order wait.
    pub(super) fn calibrate(&mut self) {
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
    pub(super) fn by_the_exr_crate(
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
    pub(super) fn block(
        &mut self,
        b: &crate::input::exr_codec::Block<'_>,
        u16s: &[usize],
    ) -> std::result::Result<(), String> {
        let (x, w) = (b.position.x(), b.size.x());
        b.lines(u16s, |c, y, line| self.line(c, (x, y), w, line))
    }

    /// `n` samples of channel `c` at pixel `(x, y)` of the data window
    /// (bytes native-endian: the `exr` crate's, or eyetone's on the
    /// little-endian hosts it decodes on).
    pub(super) fn line(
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
        use crate::input::exr_codec::convert::{half_table, split_to_f32, words_to_f32};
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
pub(super) fn luminance_chroma_to_rgb(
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
