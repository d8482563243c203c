//! The EXR reader on generated and damaged files.

use super::blocks::decode_blocks;
use super::*;
use crate::input::ReadOptions;
use std::path::Path;

/// A file's headers and where they end (its offset tables start).
fn meta_of(bytes: &[u8]) -> Option<(exr::meta::MetaData, usize)> {
    let mut cursor = std::io::Cursor::new(bytes);
    let meta = exr::meta::MetaData::read_from_buffered(&mut cursor, false).ok()?;
    Some((meta, cursor.position() as usize))
}

/// Both decoders on one file: the block decoder must give the image
/// reader's planes bit for bit, or fail where it fails (a decoder panic,
/// which `decode_frame` catches, counts as failing). `None` when the file
/// is not one the block decoder takes.
fn compare(bytes: &[u8]) -> Option<bool> {
    use std::panic::{catch_unwind, AssertUnwindSafe};
    let (meta, headers_end) = catch_unwind(|| meta_of(bytes)).ok()??;
    let cand = choose(&candidates(&meta), None)?;
    let header = &meta.headers[cand.part];
    let pool = Buffers::FRESH;
    let panicked = || "decoder panicked".to_string();
    let file = ExrBytes { bytes, meta: &meta, headers_end };
    let fast = catch_unwind(AssertUnwindSafe(|| read_blocks(file, &cand, pool, true, None)))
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
    let bytes = exr_bytes((640, 480), &rgb, Blocks::ScanLines, Compression::Uncompressed, Vec2(0, 0), false);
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
        ("tiles, PIZ, data window", exr_bytes((70, 45), &rgb, tiles, Compression::PIZ, Vec2(5, -3), false)),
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
    let mut bytes =
        exr_bytes((w, h), &[("Y", false)], Blocks::ScanLines, Compression::Uncompressed, Vec2(0, 0), false);
    let u64_at = |b: &[u8], p: usize| u64::from_le_bytes(b[p..p + 8].try_into().unwrap());
    let table =
        (0..bytes.len() - 8 * h).find(|&p| u64_at(&bytes, p) == (p + 8 * h) as u64).expect("offset table");
    let first = bytes[table..table + 8].to_vec();
    bytes[table + 8..table + 16].copy_from_slice(&first);
    let decode = |pool: Buffers<'_, f32>| {
        let (meta, headers_end) = meta_of(&bytes).unwrap();
        let cand = choose(&candidates(&meta), None).unwrap();
        let file = ExrBytes { bytes: &bytes, meta: &meta, headers_end };
        read_blocks(file, &cand, pool, true, None).unwrap().unwrap().0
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
    let (meta, headers_end) = meta_of(bytes)?;
    let cand = choose(&candidates(&meta), None)?;
    let header = &meta.headers[cand.part];
    let n = header.channels.list.len();
    let (w, h) = (header.layer_size.x(), header.layer_size.y());
    let target: Vec<Option<(usize, bool)>> =
        (0..n).map(|i| Some((i, header.channels.list[i].sample_type == SampleType::F16))).collect();
    let mut planes = vec![vec![0.0f32; w * h]; n];
    let mut written = vec![false; n * h];
    let file = ExrBytes { bytes, meta: &meta, headers_end };
    let got = decode_blocks(file, cand.part, &target, (&mut planes, &mut written), None).ok()?;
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
        let mut frames: Vec<_> = std::fs::read_dir(e.path()).unwrap().flatten().map(|f| f.path()).collect();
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
                let enc =
                    Encoding { compression, blocks: Blocks::ScanLines, line_order: LineOrder::Increasing };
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
