//! A part's chunks as slices of the file's bytes. The `exr` crate's chunk
//! reader copies each chunk into an allocation of its own (a 4K PIZ frame's
//! 67 blocks of 600–740 KB each, every frame), which grew a long run's
//! peak memory; here a chunk is its place in the file and the block it
//! claims to hold, and only a chunk the crate must decode is copied.

use crate::input::exr_codec::RawChunk;
use exr::block::chunk::{CompressedBlock, CompressedScanLineBlock, CompressedTileBlock, TileCoordinates};
use exr::math::Vec2;
use exr::meta::{BlockDescription, MetaData};

/// The chunks of part `part`'s full-resolution blocks, in the order they lie
/// in the file (the offset table's entries, as the `exr` crate's
/// `filter_chunks` picks and sorts them). `headers_end` is where the offset
/// tables start. A chunk is `[part: i32 if multi-part] y: i32 | tile: 4 ×
/// i32, size: i32, data`; one that lies past the file's end, claims another
/// part or more bytes than its block can hold is an error, as the crate's.
pub(super) fn part_chunks<'a>(
    bytes: &'a [u8],
    headers_end: usize,
    meta: &MetaData,
    part: usize,
) -> std::result::Result<Vec<RawChunk<'a>>, String> {
    let header = meta.headers.get(part).ok_or("no such part")?;
    if header.deep {
        return Err("deep data".into());
    }
    let before: usize = meta.headers[..part].iter().map(|h| h.chunk_count).sum();
    let table = before.checked_mul(8).and_then(|b| headers_end.checked_add(b));
    let table = table
        .and_then(|at| bytes.get(at..at.checked_add(header.chunk_count.checked_mul(8)?)?))
        .ok_or("the file ends inside its chunk offset table")?;
    let mut offsets: Vec<u64> = header
        .blocks_increasing_y_order()
        .zip(table.chunks_exact(8))
        .filter(|(tile, _)| tile.location.level_index == Vec2(0, 0))
        .map(|(_, o)| u64::from_le_bytes(o.try_into().unwrap_or([0; 8])))
        .collect();
    offsets.sort_unstable();
    let multi = meta.requirements.is_multilayer();
    let max = header.max_block_byte_size();
    offsets
        .into_iter()
        .map(|offset| {
            let mut at = usize::try_from(offset).map_err(|_| "chunk offset")?;
            let mut next = || {
                let v =
                    bytes.get(at..at.checked_add(4)?).map(|b| i32::from_le_bytes([b[0], b[1], b[2], b[3]]));
                at = at.saturating_add(4);
                v
            };
            let cut = || "a chunk lies past the file's end".to_string();
            if multi && usize::try_from(next().ok_or_else(cut)?).ok() != Some(part) {
                return Err("a chunk of another part in this part's table".into());
            }
            let block = match header.blocks {
                BlockDescription::ScanLines => CompressedBlock::ScanLine(CompressedScanLineBlock {
                    y_coordinate: next().ok_or_else(cut)?,
                    compressed_pixels_le: Vec::new(),
                }),
                BlockDescription::Tiles(_) => {
                    let v: Vec<usize> = (0..4)
                        .map(|_| next().and_then(|v| usize::try_from(v).ok()))
                        .collect::<Option<_>>()
                        .ok_or("a tile chunk's coordinates are cut short or negative")?;
                    if v[2] > 31 || v[3] > 31 {
                        return Err("level index exceeding integer maximum".into());
                    }
                    let coordinates =
                        TileCoordinates { tile_index: Vec2(v[0], v[1]), level_index: Vec2(v[2], v[3]) };
                    CompressedBlock::Tile(CompressedTileBlock {
                        coordinates,
                        compressed_pixels_le: Vec::new(),
                    })
                }
            };
            let size = next().ok_or_else(cut)?;
            let size = usize::try_from(size).ok().filter(|&s| s <= max).ok_or_else(|| {
                format!("a chunk declares {size} bytes, more than its block can hold ({max})")
            })?;
            let data = bytes.get(at..at.saturating_add(size)).ok_or_else(cut)?;
            Ok(RawChunk { block, data })
        })
        .collect()
}
