//! PIZ (OpenEXR's wavelet + Huffman compression), decoded for speed: a
//! table-driven Huffman decoder over a 64-bit bit buffer that decodes
//! several blocks' streams in one loop ([`decompress_many`]), the 2-D Haar
//! wavelet inverse in place (its two finest levels with AVX2), and the
//! value table, applied as the samples become f32. The layout follows
//! OpenEXR's `ImfPizCompressor` and `ImfHuf`: a bitmap of the 16-bit values
//! that occur, the Huffman stream of their indices, per channel a wavelet
//! pyramid over its samples. Any stream this decoder does not read exactly
//! is an error (the caller falls back to the `exr` crate).

/// Size of the bitmap of occurring values, bytes.
const BITMAP_SIZE: usize = 1 << 13;

mod wavelet;
use wavelet::wavelet_decode;

mod huffman;
use huffman::{huffman_code, Bits, Code, Cursor, Stream, TABLE_BITS, TABLE_BYTES};

type Result<T> = std::result::Result<T, &'static str>;

/// Working memory of [`decompress`], reused from block to block.
pub(crate) struct PizScratch {
    values: Vec<u16>,
    /// Bitmap index → value; a fixed size, so a u16 index needs no check.
    lut: Box<[u16; 1 << 16]>,
    /// Entries of `lut` the last block set (the rest are 0).
    lut_len: usize,
    /// `lut` as f32 (the values are halves), for [`Values::Indexed`].
    lut_f32: Box<[f32; 1 << 16]>,
    /// Entries of `lut_f32` that may be other than 0.
    lut_f32_len: usize,
    /// (symbol, code length) of the symbols that have a code, in symbol order.
    coded: Vec<(u32, u8)>,
    table: Box<[u8; TABLE_BYTES]>,
    /// Symbols of the codes longer than the table's bits, by length, then code.
    long_syms: Vec<u32>,
    /// Per longer length: (length, first code, count, index into `long_syms`).
    long_lengths: Vec<(u64, u64, u64, usize)>,
    /// Per direct-table entry of a longer code: where its second-level
    /// table starts in `subs` and its bits (`offset << 5 | bits`).
    sub: Box<[u32; 1 << TABLE_BITS]>,
    /// The second-level tables: per entry `length << 24 | symbol`, 0 for a
    /// code longer than the table reaches (found by `long_lengths`).
    subs: Vec<u32>,
    /// The share of the block's codes longer than the direct table's
    /// (each code weighed by how often it is met, `2^-length`).
    long_share: f64,
}

impl Default for PizScratch {
    fn default() -> Self {
        PizScratch {
            values: Vec::new(),
            lut: Box::new([0; 1 << 16]),
            lut_len: 0,
            lut_f32: Box::new([0.0; 1 << 16]),
            lut_f32_len: 0,
            coded: Vec::new(),
            table: Box::new([0; TABLE_BYTES]),
            long_syms: Vec::new(),
            long_lengths: Vec::new(),
            sub: Box::new([0; 1 << TABLE_BITS]),
            subs: Vec::new(),
            long_share: 0.0,
        }
    }
}

/// Decodes one PIZ block of `width × height` pixels whose channels have
/// `u16s[c]` 16-bit words a sample (1 for half, 2 for float and uint):
/// channel by channel, each all its lines (the order PIZ keeps them in).
pub(crate) fn decompress<'a>(
    input: &[u8],
    u16s: &[usize],
    size: (usize, usize),
    s: &'a mut PizScratch,
) -> Result<Values<'a>> {
    let block = prepare(input, u16s, size, s)?;
    block.stream(s).run_alone()?;
    Ok(finish(u16s, size, block.max_value, s))
}

/// Above this share of long codes in any of them, blocks' streams are
/// decoded one after another, not interleaved: each long code takes its
/// stream out of the shared four-code loop, and with three streams one of
/// them nearly always has (docs/bench.md).
const LONG_SHARE_TO_INTERLEAVE: f64 = 0.02;

/// `N` blocks as [`decompress`] decodes each, their Huffman streams in
/// one loop: a stream's symbols wait on each other (each code's length
/// says where the next starts), independent streams overlap in the CPU.
/// Noisy blocks (many long codes) are decoded one after another.
pub(crate) fn decompress_many<'a, const N: usize>(
    inputs: [&[u8]; N],
    u16s: &[usize],
    sizes: [(usize, usize); N],
    mut s: [&'a mut PizScratch; N],
) -> [Result<Values<'a>>; N] {
    let prepared: Vec<Result<Prepared<'_>>> =
        s.iter_mut().zip(inputs).zip(sizes).map(|((s, input), size)| prepare(input, u16s, size, s)).collect();
    let together = s.iter().all(|s| s.long_share <= LONG_SHARE_TO_INTERLEAVE);
    let decoded: [Result<()>; N] = if together && prepared.iter().all(|p| p.is_ok()) {
        let streams: Vec<Stream<'_>> =
            s.iter_mut().zip(&prepared).filter_map(|(s, p)| Some(p.as_ref().ok()?.stream(s))).collect();
        match <[Stream<'_>; N]>::try_from(streams) {
            Ok(mut streams) => Stream::run_many(&mut streams),
            Err(_) => [(); N].map(|()| Err("a block without its stream")),
        }
    } else {
        std::array::from_fn(|k| match &prepared[k] {
            Ok(p) => p.stream(&mut *s[k]).run_alone(),
            Err(e) => Err(*e),
        })
    };
    let mut finished = s
        .into_iter()
        .zip(prepared)
        .zip(decoded)
        .zip(sizes)
        .map(|(((s, p), d), size)| d.and_then(|()| Ok(finish(u16s, size, p?.max_value, s))));
    [(); N].map(|()| finished.next().unwrap_or(Err("missing block")))
}

/// A block read up to its Huffman stream, its decoder built.
struct Prepared<'i> {
    stream: &'i [u8],
    n_bits: u64,
    /// The run-length symbol.
    rlc: u32,
    /// The largest bitmap index (the wavelet's range).
    max_value: u16,
}

impl<'i> Prepared<'i> {
    /// The block's stream, decoding into `s.values`.
    fn stream<'a>(&self, s: &'a mut PizScratch) -> Stream<'a>
    where
        'i: 'a,
    {
        Stream {
            at: Cursor { r: Bits { data: self.stream, pos: 0, buf: 0, have: 0 }, produced: 0 },
            out: &mut s.values[..],
            code: Code {
                table: &s.table,
                long: &s.long_syms,
                lengths: &s.long_lengths,
                sub: &s.sub,
                subs: &s.subs,
                rlc: self.rlc,
            },
            n_bits: self.n_bits,
        }
    }
}

/// The bitmap, the value table and the Huffman code of a block, and room
/// for its values in `s.values`.
fn prepare<'i>(
    input: &'i [u8],
    u16s: &[usize],
    (width, height): (usize, usize),
    s: &mut PizScratch,
) -> Result<Prepared<'i>> {
    let total: usize = u16s.iter().sum::<usize>() * width * height;
    let word = |at: usize| input.get(at..at + 2).map(|b| u16::from_le_bytes([b[0], b[1]]) as usize);
    let (min_nz, max_nz) = (word(0).ok_or("short")?, word(2).ok_or("short")?);
    if min_nz >= BITMAP_SIZE || max_nz >= BITMAP_SIZE {
        return Err("bitmap range");
    }
    let mut bitmap = [0u8; BITMAP_SIZE];
    let mut at = 4;
    if min_nz <= max_nz {
        let n = max_nz - min_nz + 1;
        bitmap[min_nz..=max_nz].copy_from_slice(input.get(at..at + n).ok_or("short bitmap")?);
        at += n;
    }
    let max_value = reverse_lut(&bitmap, &mut s.lut, &mut s.lut_len);
    // The Huffman data's length (the `exr` crate reads to the block's end;
    // a block whose length disagrees is left to it).
    let length =
        input.get(at..at + 4).map(|b| i32::from_le_bytes([b[0], b[1], b[2], b[3]])).ok_or("short")?;
    at += 4;
    if length < 0 || at + length as usize != input.len() {
        return Err("length");
    }
    // Every value is written by a successful decode (it checks the count),
    // so the old ones are not cleared.
    s.values.resize(total, 0);
    let (stream, n_bits, rlc) = huffman_code(&input[at..], s)?;
    Ok(Prepared { stream, n_bits, rlc, max_value })
}

/// A block's decoded samples, channel by channel, each all its lines.
pub(crate) enum Values<'a> {
    /// The 16-bit words.
    Words(&'a [u16]),
    /// Every channel half: each sample's value is `table[index]` (the value
    /// table and the conversion to f32 in one step, where the planes are
    /// written, instead of a pass of its own).
    Indexed(&'a [u16], &'a [f32; 1 << 16]),
}

/// The wavelet inverse over the decoded `s.values`, then their value table.
fn finish<'a>(
    u16s: &[usize],
    (width, height): (usize, usize),
    max_value: u16,
    s: &'a mut PizScratch,
) -> Values<'a> {
    let mut start = 0;
    for &n in u16s {
        let len = width * height * n;
        let plane = &mut s.values[start..start + len];
        for j in 0..n {
            wavelet_decode(plane, j, (width, n), (height, width * n), max_value);
        }
        start += len;
    }
    if u16s.iter().all(|&n| n == 1) {
        // Entries past `lut_len` are 0 in `lut`, so converting up to the
        // longer of the two lengths clears what the last block left.
        let n = s.lut_len.max(s.lut_f32_len);
        super::convert::words_to_f32(&s.lut[..n], &mut s.lut_f32[..n], super::convert::half_table());
        s.lut_f32_len = s.lut_len;
        return Values::Indexed(&s.values, &s.lut_f32);
    }
    for v in s.values.iter_mut() {
        *v = s.lut[*v as usize];
    }
    Values::Words(&s.values)
}

/// The table from bitmap index to value (`lut`), and the largest index.
fn reverse_lut(bitmap: &[u8; BITMAP_SIZE], lut: &mut [u16; 1 << 16], len: &mut usize) -> u16 {
    // The set bits in order, a 64-bit word at a time (bit i of the bitmap
    // is bit i % 64 of little-endian word i / 64); value 0 always counts.
    let mut k = 0;
    for (w, word) in bitmap.chunks_exact(8).enumerate() {
        let mut bits = u64::from_le_bytes(word.try_into().unwrap_or([0; 8])) | (w == 0) as u64;
        while bits != 0 {
            lut[k] = (w * 64) as u16 + bits.trailing_zeros() as u16;
            k += 1;
            bits &= bits - 1;
        }
    }
    // Entries past the values are 0, as OpenEXR's: only those the last
    // block's table set are cleared.
    if *len > k {
        lut[k..*len].fill(0);
    }
    *len = k;
    (k - 1) as u16
}

#[cfg(test)]
mod tests {
    use super::huffman::TABLE_BITS;
    use super::wavelet::{squares_avx2, wavelet_levels, wdec14, wdec16, Squares};
    use super::*;
    use exr::prelude::*;

    /// The PIZ blocks' bytes of a `w × h` half RGB image: noise with heavy
    /// tails (codes longer than the table's bits), flat patches (runs).
    fn blocks(w: usize, h: usize, seed: u64) -> Vec<Vec<u8>> {
        let mut next = crate::testing::xorshift(seed);
        let px: Vec<(f16, f16, f16)> = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                if (x / 16 + y / 16) % 3 == 0 {
                    return (f16::from_f32(0.5), f16::from_f32(0.25), f16::from_f32(0.125));
                }
                let mut v = || {
                    let u = (next() % 10_000) as f32 / 10_000.0;
                    f16::from_f32(0.2 + 0.05 * u + if next().is_multiple_of(50) { 100.0 * u } else { 0.0 })
                };
                (v(), v(), v())
            })
            .collect();
        piz_blocks(w, h, &px)
    }

    /// The bits of a decoded half block's values.
    fn halves(v: Values<'_>) -> Vec<u32> {
        match v {
            Values::Indexed(v, values) => v.iter().map(|&i| values[i as usize].to_bits()).collect(),
            Values::Words(_) => panic!("half channels come indexed"),
        }
    }

    /// The PIZ blocks (32 lines each) of `px`, `w × h`, as the `exr` crate
    /// compresses them.
    fn piz_blocks(w: usize, h: usize, px: &[(f16, f16, f16)]) -> Vec<Vec<u8>> {
        let enc = Encoding {
            compression: Compression::PIZ,
            blocks: Blocks::ScanLines,
            line_order: LineOrder::Increasing,
        };
        let layer = Layer::new(
            (w, h),
            LayerAttributes::named(""),
            enc,
            SpecificChannels::rgb(|p: Vec2<usize>| px[p.y() * w + p.x()]),
        );
        let mut buf = std::io::Cursor::new(Vec::new());
        Image::from_layer(layer).write().to_buffered(&mut buf).unwrap();

        let chunks = exr::block::read(std::io::Cursor::new(buf.into_inner()), false)
            .unwrap()
            .all_chunks(false)
            .unwrap();
        chunks
            .map(|c| match c.unwrap().compressed_block {
                exr::block::chunk::CompressedBlock::ScanLine(b) => b.compressed_pixels_le,
                _ => unreachable!("scanlines"),
            })
            .collect()
    }

    #[test]
    fn the_vectorised_wavelet_levels_are_the_scalar_ones() {
        if crate::simd::Avx2::detect().is_none() {
            eprintln!("the_vectorised_wavelet_levels_are_the_scalar_ones did not run: this CPU has no AVX2");
            return;
        }
        let mut next = crate::testing::xorshift(3);
        for (nx, ny) in [(1, 1), (15, 2), (16, 2), (17, 3), (33, 32), (63, 5), (64, 4), (211, 32), (1920, 26)]
        {
            let v: Vec<u16> = (0..nx * ny).map(|_| next() as u16).collect();
            for wide in [false, true] {
                let (mut scalar, mut simd) = (v.clone(), v.clone());
                if wide {
                    let kernels: [Squares; 2] = [squares_avx2::<true, 1>, squares_avx2::<true, 2>];
                    wavelet_levels(&mut scalar, 0, (nx, 1), (ny, nx), wdec16, None);
                    wavelet_levels(&mut simd, 0, (nx, 1), (ny, nx), wdec16, Some(kernels));
                } else {
                    let kernels: [Squares; 2] = [squares_avx2::<false, 1>, squares_avx2::<false, 2>];
                    wavelet_levels(&mut scalar, 0, (nx, 1), (ny, nx), wdec14, None);
                    wavelet_levels(&mut simd, 0, (nx, 1), (ny, nx), wdec14, Some(kernels));
                }
                assert_eq!(simd, scalar, "{nx} x {ny}, 16-bit step {wide}");
                assert!(nx * ny < 4 || simd != v, "{nx} x {ny}: the levels changed something");
            }
        }
    }

    #[test]
    fn streams_decoded_together_decode_as_each_alone_does_even_when_one_is_damaged() {
        let (w, h) = (411, 90); // blocks of 32, 32 and 26 rows
        let mut inputs = blocks(w, h, 7);
        assert_eq!(inputs.len(), 3);
        let heights = [32, 32, 26];
        // Damaged copies: a flipped bit inside the Huffman stream, a block
        // cut short, and one whose stream has 64 bits more than its values
        // take (its bit count and length say so: the values are all in
        // while the fast loop still runs; a fuzzing find).
        let mut flipped = inputs[0].clone();
        let at = flipped.len() - flipped.len() / 3;
        flipped[at] ^= 0x10;
        let cut = inputs[1][..inputs[1].len() - 5].to_vec();
        let mut longer = inputs[2].clone();
        let word = |b: &[u8], at: usize| u16::from_le_bytes([b[at], b[at + 1]]) as usize;
        let length_at = 4 + (word(&longer, 2) + 1).saturating_sub(word(&longer, 0));
        let grow = |b: &mut Vec<u8>, at: usize, by: u32| {
            let v = u32::from_le_bytes(b[at..at + 4].try_into().unwrap()) + by;
            b[at..at + 4].copy_from_slice(&v.to_le_bytes());
        };
        grow(&mut longer, length_at, 8);
        grow(&mut longer, length_at + 4 + 12, 64);
        longer.extend([0x5a; 8]);
        inputs.extend([flipped, cut, longer]);
        let heights = [heights[0], heights[1], heights[2], heights[0], heights[1], heights[2]];
        let alone: Vec<super::Result<Vec<u32>>> = inputs
            .iter()
            .zip(heights)
            .map(|(b, h)| decompress(b, &[1, 1, 1], (w, h), &mut PizScratch::default()).map(halves))
            .collect();
        assert!(alone[..3].iter().all(|r| r.is_ok()), "the undamaged blocks decode");
        assert!(alone[4].is_err(), "a cut block fails");
        assert_eq!(alone[5], Err("stream length disagrees with its bit count"));
        // The blocks have codes longer than the table's and runs.
        let mut s = PizScratch::default();
        let block = prepare(&inputs[0], &[1, 1, 1], (w, 32), &mut s).unwrap();
        assert!(!s.long_lengths.is_empty(), "codes longer than {TABLE_BITS} bits");
        // Few long codes: these blocks take the interleaved loop.
        assert!(s.long_share <= LONG_SHARE_TO_INTERLEAVE, "long codes {}", s.long_share);
        let rlc = block.rlc;
        assert!(s.coded.iter().any(|&(sym, _)| sym == rlc), "a run-length code");
        // Every pair and every triple, through the same scratch memory.
        let mut s: [PizScratch; 3] = Default::default();
        let mut mixed = 0;
        for i in 0..inputs.len() {
            for j in 0..inputs.len() {
                let [s0, s1, s2] = &mut s;
                let sizes = [(w, heights[i]), (w, heights[j])];
                let got = decompress_many([&inputs[i], &inputs[j]], &[1, 1, 1], sizes, [s0, s1])
                    .map(|r| r.map(halves));
                assert_eq!(got, [alone[i].clone(), alone[j].clone()], "pair ({i}, {j})");
                mixed += (alone[i].is_err() != alone[j].is_err()) as usize;
                for k in 0..inputs.len() {
                    let (s0, s1) = (&mut *s0, &mut *s1);
                    let sizes = [(w, heights[i]), (w, heights[j]), (w, heights[k])];
                    let three = [&inputs[i][..], &inputs[j], &inputs[k]];
                    let got =
                        decompress_many(three, &[1, 1, 1], sizes, [s0, s1, &mut *s2]).map(|r| r.map(halves));
                    assert_eq!(
                        got,
                        [alone[i].clone(), alone[j].clone(), alone[k].clone()],
                        "({i}, {j}, {k})"
                    );
                }
            }
        }
        assert!(mixed > 0);
    }

    #[test]
    fn second_level_codes_are_the_searched_ones() {
        // One code of each length 1 to 29 and two of 30: every length past
        // the direct table's, some past the second level's reach.
        let coded = (0..30u32).map(|k| (k, k as u8 + 1)).chain([(30, 30)]).collect();
        let mut s = PizScratch { coded, ..Default::default() };
        huffman::build_decoder(&mut s, 30).unwrap();
        let code = Code {
            table: &s.table,
            long: &s.long_syms,
            lengths: &s.long_lengths,
            sub: &s.sub,
            subs: &s.subs,
            rlc: 30,
        };
        let mut found = 0;
        for &(l, first, count, at) in &s.long_lengths {
            for k in 0..count {
                // The code at the top, garbage after it.
                let buf = ((first + k) << (64 - l)) | (0x5a5a_5a5a_5a5a_5a5a >> l);
                let i = (buf >> (64 - TABLE_BITS)) as usize;
                assert_eq!(code.long_code(i, buf), Some((s.long_syms[at + k as usize], l)), "length {l}");
                found += 1;
            }
        }
        assert_eq!(found, 30 - TABLE_BITS as usize + 1);
        // Codes up to TABLE_BITS + SUB_BITS long are in the second level.
        let in_subs =
            s.subs.iter().filter(|&&e| e != 0).map(|&e| e >> 24).collect::<std::collections::BTreeSet<_>>();
        assert_eq!(in_subs, (TABLE_BITS + 1..=TABLE_BITS + huffman::SUB_BITS).collect());
    }

    #[test]
    fn noisy_blocks_decode_to_their_halves() {
        // Render noise from none to random exponent bits: the noisier, the
        // more codes are longer than the direct table's (up to the second
        // level's reach, and past it). Decoded here, not through a reader
        // that could fall back on the `exr` crate's decoder.
        let mut next = crate::testing::xorshift(11);
        let (w, h) = (1931, 64);
        let mut longest = 0;
        let (mut alone, mut shares) = (Vec::new(), Vec::new());
        for noise_bits in [0u32, 6, 10, 12, 13, 14] {
            let px: Vec<(f16, f16, f16)> = (0..w * h)
                .map(|i| {
                    let base = f16::from_f32(1.0 + (i % w) as f32 / w as f32).to_bits();
                    let mut v = || f16::from_bits(base ^ (next() as u16 & ((1u16 << noise_bits) - 1)));
                    (v(), v(), v())
                })
                .collect();
            let blocks = piz_blocks(w, h, &px);
            for (b, block) in blocks.iter().enumerate() {
                if block.len() >= w * 32 * 6 {
                    continue; // stored as is: PIZ did not make it smaller
                }
                let mut s = PizScratch::default();
                let got = halves(
                    decompress(block, &[1, 1, 1], (w, 32), &mut s)
                        .unwrap_or_else(|e| panic!("noise {noise_bits} block {b}: {e}")),
                );
                // Channel by channel (B, G, R), each all its lines.
                let want: Vec<u32> = (0..3)
                    .flat_map(|c| {
                        (b * 32..b * 32 + 32).flat_map(move |y| (0..w).map(move |x| (c, y * w + x)))
                    })
                    .map(|(c, i)| [px[i].2, px[i].1, px[i].0][c].to_f32().to_bits())
                    .collect();
                assert!(got == want, "noise of {noise_bits} bits, block {b}");
                longest = longest.max(s.long_lengths.last().map_or(0, |l| l.0));
                let share = s.long_share;
                alone.push((got, share));
            }
            // The two blocks together, interleaved or (noisy) one by one.
            let mut s: [PizScratch; 2] = Default::default();
            let [s0, s1] = &mut s;
            if let [a, b] = &blocks[..] {
                if a.len() < w * 32 * 6 && b.len() < w * 32 * 6 {
                    let both = decompress_many([a, b], &[1, 1, 1], [(w, 32), (w, 32)], [s0, s1]);
                    let both = both.map(|r| halves(r.unwrap()));
                    let n = alone.len();
                    assert!(both[0] == alone[n - 2].0 && both[1] == alone[n - 1].0, "noise {noise_bits}");
                    shares.push(alone[n - 2].1.max(alone[n - 1].1));
                }
            }
        }
        assert!(longest > TABLE_BITS as u64 + 2, "codes of up to {longest} bits");
        // Both ways of decoding blocks together ran.
        assert!(shares.iter().any(|&s| s <= LONG_SHARE_TO_INTERLEAVE), "{shares:?}");
        assert!(shares.iter().any(|&s| s > LONG_SHARE_TO_INTERLEAVE), "{shares:?}");
    }
}
