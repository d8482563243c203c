//! Guards against a damaged or hostile file, before its planes are
//! allocated: chunk tables that cannot hold the declared pixels, and DWA
//! chunks whose sizes do not add up.

/// Checks every flat chunk's declared data size against the bytes that
/// follow it, before the `exr` crate reads a chunk: it reserves
/// `min(declared, largest block)` bytes first, and a bad header can make the
/// largest block gigabytes (a 1.5 KB fuzzed file asked for 1.8 GB). A chunk
/// is `[part: i32 if multi-part] y: i32 | tile: 4 × i32, size: i32, data`.
/// The crate finds chunks two ways, so both are walked: through the offset
/// tables that follow the headers (at `headers_end`), and one after another
/// from the end of the tables. Deep parts are left to the crate (eyetone
/// refuses them anyway).
pub(super) fn check_chunk_sizes(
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
pub(super) fn check_dwa_chunks(bytes: &[u8], meta: &exr::meta::MetaData) -> std::result::Result<(), String> {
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
