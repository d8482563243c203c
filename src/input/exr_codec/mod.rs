//! eyetone's own EXR block decompression for the codecs that matter
//! (uncompressed, RLE, ZIPS, ZIP, PIZ) on flat images whose channels are
//! all full resolution: the `exr` crate reads the headers and chunk table,
//! these decoders turn a chunk into the samples the `exr` crate's would,
//! faster, each left in the form its codec ends in ([`Block::lines`] reads
//! them in OpenEXR's line-by-line, channel-by-channel order). Anything
//! else (PXR24, B44, DWA, deep, subsampled channels, a big-endian host) is
//! the `exr` crate's, as is any chunk these decoders cannot read exactly:
//! the caller falls back, so a damaged file gets the `exr` crate's verdict.

pub(crate) mod convert;
mod piz;
mod zip;

use exr::block::chunk::{Chunk, CompressedBlock, CompressedScanLineBlock, CompressedTileBlock};
use exr::compression::Compression;
use exr::math::Vec2;
use exr::meta::attribute::SampleType;
use exr::meta::header::Header;

/// Working memory of the decoders, reused from block to block and frame
/// to frame (one per decoding thread).
#[derive(Default)]
pub(crate) struct BlockScratch {
    zip: zip::ZipScratch,
    piz: piz::PizScratch,
    /// The other blocks of a PIZ group ([`decompress_many`]).
    piz_more: [piz::PizScratch; PIZ_AT_ONCE - 1],
}

/// A decompressed block: where it lies in the data window (pixels, from
/// the window's corner) and its samples.
pub(crate) struct Block<'a> {
    /// Top-left pixel.
    pub position: Vec2<usize>,
    /// Width and height in pixels.
    pub size: Vec2<usize>,
    samples: Samples<'a>,
}

/// A block's samples, in the form its decoder leaves them (so none is
/// copied into OpenEXR's layout only to be read once more).
enum Samples<'a> {
    /// OpenEXR's layout (line by line, channel by channel), little-endian.
    Interleaved(&'a [u8]),
    /// ZIP and RLE before the bytes are interleaved: byte 2k of the layout
    /// is `lo[k]`, byte 2k + 1 is `hi[k]`.
    Halves { lo: &'a [u8], hi: &'a [u8] },
    /// PIZ: channel by channel, each all its lines of 16-bit words.
    Planar(piz::Values<'a>),
}

/// One line of one channel's samples.
pub(crate) enum Line<'a> {
    /// Little-endian bytes.
    Bytes(&'a [u8]),
    /// 16-bit words split into low and high bytes.
    Split(&'a [u8], &'a [u8]),
    /// 16-bit words (a half each, or two a float, low word first).
    Words(&'a [u16]),
    /// Halves, each `values[index]` (PIZ's value table, as f32).
    Indexed(&'a [u16], &'a [f32; 1 << 16]),
}

impl Block<'_> {
    /// `f(channel, y, line)` for each line of each channel, `y` in the data
    /// window; `u16s[c]` is channel c's 16-bit words a sample.
    pub(crate) fn lines<E>(
        &self,
        u16s: &[usize],
        mut f: impl FnMut(usize, usize, Line<'_>) -> std::result::Result<(), E>,
    ) -> std::result::Result<(), E> {
        let (w, h) = (self.size.x(), self.size.y());
        let mut at = 0; // in 16-bit words of the layout
        let mut plane_start = 0;
        for y in 0..h {
            for (c, &n) in u16s.iter().enumerate() {
                let len = w * n;
                let mut planar = || {
                    let start = plane_start + y * len;
                    plane_start += w * h * n;
                    start..start + len
                };
                let line = match &self.samples {
                    Samples::Interleaved(b) => Line::Bytes(&b[2 * at..2 * (at + len)]),
                    Samples::Halves { lo, hi } => Line::Split(&lo[at..at + len], &hi[at..at + len]),
                    Samples::Planar(piz::Values::Words(v)) => Line::Words(&v[planar()]),
                    Samples::Planar(piz::Values::Indexed(v, values)) => Line::Indexed(&v[planar()], values),
                };
                at += len;
                f(c, self.position.y() + y, line)?;
            }
            plane_start = 0;
        }
        Ok(())
    }
}

/// 16-bit words a sample of each of `header`'s channels.
pub(crate) fn words_per_sample(header: &Header) -> Vec<usize> {
    header.channels.list.iter().map(|c| if c.sample_type == SampleType::F16 { 1 } else { 2 }).collect()
}

/// A flat chunk of a file: the block it holds (as the `exr` crate names
/// it, without its bytes) and its compressed bytes.
pub(crate) struct RawChunk<'a> {
    pub(crate) block: CompressedBlock,
    pub(crate) data: &'a [u8],
}

impl RawChunk<'_> {
    /// The chunk as the `exr` crate reads it, of part `part` (its bytes copied).
    pub(crate) fn to_chunk(&self, part: usize) -> Chunk {
        let compressed_block = match &self.block {
            CompressedBlock::ScanLine(b) => CompressedBlock::ScanLine(CompressedScanLineBlock {
                y_coordinate: b.y_coordinate,
                compressed_pixels_le: self.data.to_vec(),
            }),
            CompressedBlock::Tile(t) => CompressedBlock::Tile(CompressedTileBlock {
                coordinates: t.coordinates,
                compressed_pixels_le: self.data.to_vec(),
            }),
            deep => deep.clone(),
        };
        Chunk { layer_index: part, compressed_block }
    }
}

/// Whether this module decodes `header`'s blocks (else the `exr` crate does).
pub(crate) fn handles(header: &Header) -> bool {
    cfg!(target_endian = "little")
        && !header.deep
        && matches!(
            header.compression,
            Compression::Uncompressed
                | Compression::RLE
                | Compression::ZIP1
                | Compression::ZIP16
                | Compression::PIZ
        )
        && header.channels.list.iter().all(|c| c.sampling == Vec2(1, 1))
}

/// Decompresses `chunk` of a part that [`handles`], whose channels have
/// `u16s` ([`words_per_sample`]); `Err` when the chunk is not one it reads
/// exactly (the caller lets the `exr` crate try).
pub(crate) fn decompress<'a>(
    header: &Header,
    u16s: &[usize],
    chunk: &RawChunk<'a>,
    s: &'a mut BlockScratch,
) -> std::result::Result<Block<'a>, &'static str> {
    let Located { position, size, data, stored } = locate(header, chunk)?;
    if stored {
        return Ok(Block { position, size, samples: Samples::Interleaved(data) });
    }
    let expected = size.area() * header.channels.bytes_per_pixel;
    let samples = match header.compression {
        Compression::ZIP1 | Compression::ZIP16 | Compression::RLE => {
            let bytes = if header.compression == Compression::RLE {
                zip::decompress_rle(data, expected, &mut s.zip)?
            } else {
                zip::decompress_zip(data, expected, &mut s.zip)?
            };
            // Every sample has an even number of bytes: the halves are equal.
            let (lo, hi) = bytes.split_at(expected / 2);
            Samples::Halves { lo, hi }
        }
        Compression::PIZ => Samples::Planar(piz::decompress(data, u16s, (size.x(), size.y()), &mut s.piz)?),
        _ => return Err("stored block of the wrong size"),
    };
    Ok(Block { position, size, samples })
}

/// PIZ blocks decoded at once by [`decompress_many`]: three streams were
/// quicker than two, four slower (registers run out; docs/bench.md).
pub(crate) const PIZ_AT_ONCE: usize = 3;

/// [`PIZ_AT_ONCE`] PIZ chunks as [`decompress`] reads each, their Huffman
/// streams decoded in one loop ([`piz::decompress_many`]); `None` when they
/// are not all PIZ-compressed blocks (the caller takes them one by one).
pub(crate) fn decompress_many<'a>(
    header: &Header,
    u16s: &[usize],
    chunks: [&RawChunk<'a>; PIZ_AT_ONCE],
    s: &'a mut BlockScratch,
) -> Option<[std::result::Result<Block<'a>, &'static str>; PIZ_AT_ONCE]> {
    if header.compression != Compression::PIZ {
        return None;
    }
    let at: Vec<Located<'a>> = chunks.iter().map(|c| locate(header, c)).collect::<Result<_, _>>().ok()?;
    if at.iter().any(|l| l.stored) {
        return None;
    }
    let data = std::array::from_fn(|k| at[k].data);
    let sizes = std::array::from_fn(|k| (at[k].size.x(), at[k].size.y()));
    let mut scratch = std::iter::once(&mut s.piz).chain(s.piz_more.iter_mut());
    let scratch = [(); PIZ_AT_ONCE].map(|()| scratch.next().expect("a scratch a block"));
    let mut at = at.iter();
    Some(piz::decompress_many(data, u16s, sizes, scratch).map(|v| {
        let l = at.next().expect("a block a result");
        v.map(|v| Block { position: l.position, size: l.size, samples: Samples::Planar(v) })
    }))
}

/// Where a chunk's block lies and its bytes.
struct Located<'a> {
    position: Vec2<usize>,
    size: Vec2<usize>,
    data: &'a [u8],
    /// Stored as it is: a block that would not compress (OpenEXR, and the
    /// `exr` crate's reading of it).
    stored: bool,
}

fn locate<'a>(header: &Header, chunk: &RawChunk<'a>) -> std::result::Result<Located<'a>, &'static str> {
    if !matches!(chunk.block, CompressedBlock::ScanLine(_) | CompressedBlock::Tile(_)) {
        return Err("deep block");
    }
    let indices = header.get_block_data_indices(&chunk.block).map_err(|_| "block index")?;
    let bounds = header.get_absolute_block_pixel_coordinates(indices).map_err(|_| "block bounds")?;
    bounds.validate(Some(header.layer_size)).map_err(|_| "block bounds")?;
    let position = bounds.position.to_usize("block position").map_err(|_| "block position")?;
    let size = bounds.size;
    let data = chunk.data;
    let stored = data.len() == size.area() * header.channels.bytes_per_pixel;
    Ok(Located { position, size, data, stored })
}
