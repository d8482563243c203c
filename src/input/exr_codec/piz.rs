//! PIZ (OpenEXR's wavelet + Huffman compression), decoded for speed: a
//! table-driven Huffman decoder over a 64-bit bit buffer, the 2-D Haar
//! wavelet inverse in place, and the value table. The layout follows
//! OpenEXR's `ImfPizCompressor` and `ImfHuf`: a bitmap of the 16-bit values
//! that occur, the Huffman stream of their indices, per channel a wavelet
//! pyramid over its samples. Any stream this decoder does not read exactly
//! is an error (the caller falls back to the `exr` crate).

/// Size of the bitmap of occurring values, bytes.
const BITMAP_SIZE: usize = 1 << 13;
/// Symbols of the Huffman code (every u16 and the run-length code).
const ENC_SIZE: usize = (1 << 16) + 1;
/// Bits of the direct decoding table.
const TABLE_BITS: u32 = 12;
/// Code lengths at which the packed table says "a run of zeros".
const SHORT_ZEROCODE_RUN: u64 = 59;
const LONG_ZEROCODE_RUN: u64 = 63;
const SHORTEST_LONG_RUN: u64 = 2 + LONG_ZEROCODE_RUN - SHORT_ZEROCODE_RUN;
/// The longest code this decoder reads (the bit buffer's guarantee).
const MAX_CODE_BITS: u64 = 56;
/// Marks the run-length symbol's entries in the direct table.
const RUN: u32 = 0x80;

type Result<T> = std::result::Result<T, &'static str>;

/// Working memory of [`decompress`], reused from block to block.
pub(crate) struct PizScratch {
    values: Vec<u16>,
    /// Bitmap index → value; a fixed size, so a u16 index needs no check.
    lut: Box<[u16; 1 << 16]>,
    /// Entries of `lut` the last block set (the rest are 0).
    lut_len: usize,
    /// (symbol, code length) of the symbols that have a code, in symbol order.
    coded: Vec<(u32, u8)>,
    table: Box<[u32; 1 << TABLE_BITS]>,
    /// Symbols of the codes longer than the table's bits, by length, then code.
    long_syms: Vec<u32>,
    /// Per longer length: (length, first code, count, index into `long_syms`).
    long_lengths: Vec<(u64, u64, u64, usize)>,
}

impl Default for PizScratch {
    fn default() -> Self {
        PizScratch {
            values: Vec::new(),
            lut: Box::new([0; 1 << 16]),
            lut_len: 0,
            coded: Vec::new(),
            table: Box::new([0; 1 << TABLE_BITS]),
            long_syms: Vec::new(),
            long_lengths: Vec::new(),
        }
    }
}

/// Decodes one PIZ block of `width × height` pixels whose channels have
/// `u16s[c]` 16-bit words a sample (1 for half, 2 for float and uint):
/// channel by channel, each all its lines (the order PIZ keeps them in).
pub(crate) fn decompress<'a>(
    input: &[u8],
    u16s: &[usize],
    (width, height): (usize, usize),
    s: &'a mut PizScratch,
) -> Result<&'a [u16]> {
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
    huffman(&input[at..], s)?;
    let mut start = 0;
    for &n in u16s {
        let len = width * height * n;
        let plane = &mut s.values[start..start + len];
        for j in 0..n {
            wavelet_decode(plane, j, (width, n), (height, width * n), max_value);
        }
        start += len;
    }
    for v in s.values.iter_mut() {
        *v = s.lut[*v as usize];
    }
    Ok(&s.values)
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

/// OpenEXR's Huffman stream (`hufUncompress`) into `s.values`, exactly.
fn huffman(input: &[u8], s: &mut PizScratch) -> Result<()> {
    let u32_at = |k: usize| input.get(k..k + 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as u64);
    let (im, i_max, n_bits) =
        (u32_at(0).ok_or("short")?, u32_at(4).ok_or("short")?, u32_at(12).ok_or("short")?);
    if im as usize >= ENC_SIZE || i_max as usize >= ENC_SIZE || im > i_max {
        return Err("code range");
    }
    let table_data = input.get(20..).ok_or("short")?;
    // Code lengths, 6 bits each, with runs of zeros (`hufUnpackEncTable`).
    s.coded.clear();
    let mut r = Bits { data: table_data, pos: 0, buf: 0, have: 0 };
    let mut take = |n: u64| -> Result<u64> {
        if r.have < n {
            r.refill();
            if r.have < n {
                return Err("table cut short");
            }
        }
        let v = r.buf >> (64 - n);
        r.skip(n);
        Ok(v)
    };
    let mut i = im;
    while i <= i_max {
        let l = take(6)?;
        let run = if l == LONG_ZEROCODE_RUN {
            take(8)? + SHORTEST_LONG_RUN
        } else if l >= SHORT_ZEROCODE_RUN {
            l - SHORT_ZEROCODE_RUN + 2
        } else {
            if l > 0 {
                s.coded.push((i as u32, l as u8));
            }
            i += 1;
            continue;
        };
        if i + run > i_max + 1 {
            return Err("table too long");
        }
        i += run;
    }
    let stream = &table_data[r.consumed().div_ceil(8) as usize..];
    // The `exr` crate decodes every byte left; a stream with bytes beyond
    // its bits is left to it.
    if n_bits.div_ceil(8) != stream.len() as u64 {
        return Err("bit count");
    }
    build_decoder(s, i_max as usize)?;
    decode(stream, n_bits, i_max as u32, s)
}

/// The decoder of the code lengths `s.coded`: canonical
/// codes as `hufCanonicalCodeTable` assigns them (the longest codes are
/// numerically first, a length's codes consecutive in symbol order), the
/// direct table (`TABLE_BITS` bits: symbol << 8 | length, with [`RUN`]
/// added for the run-length symbol `i_max`; 0 for a longer code), and per
/// longer length its first code and its symbols.
fn build_decoder(s: &mut PizScratch, i_max: usize) -> Result<()> {
    let mut count = [0u64; 59];
    for &(_, l) in &s.coded {
        count[l as usize] += 1;
    }
    // Kraft: more codes than the lengths allow would overlap.
    let room: u128 = (1..=58).map(|l| (count[l] as u128) << (58 - l)).sum();
    if room > 1u128 << 58 {
        return Err("code lengths over-subscribed");
    }
    if (MAX_CODE_BITS as usize + 1..=58).any(|l| count[l] > 0) {
        return Err("code too long");
    }
    let mut next = [0u64; 59];
    let mut c = 0u64;
    for l in (1..=58).rev() {
        next[l] = c;
        c = (c + count[l]) >> 1;
    }
    // Longer codes: a range per length, the first length whose range holds
    // the stream's next bits is the code's (the code is prefix-free).
    s.long_lengths.clear();
    let mut slot = [0usize; 59];
    let mut start = 0;
    for l in TABLE_BITS as usize + 1..=MAX_CODE_BITS as usize {
        if count[l] > 0 {
            s.long_lengths.push((l as u64, next[l], count[l], start));
            slot[l] = start;
            start += count[l] as usize;
        }
    }
    s.long_syms.clear();
    s.long_syms.resize(start, 0);
    s.table.fill(0);
    for &(sym, l) in &s.coded {
        let l = l as usize;
        let code = next[l];
        next[l] += 1;
        if code >> l != 0 {
            return Err("invalid code");
        }
        if l <= TABLE_BITS as usize {
            let first = (code << (TABLE_BITS as usize - l)) as usize;
            let entry = sym << 8 | l as u32 | if sym as usize == i_max { RUN } else { 0 };
            s.table[first..first + (1 << (TABLE_BITS as usize - l))].fill(entry);
        } else {
            s.long_syms[slot[l]] = sym;
            slot[l] += 1;
        }
    }
    Ok(())
}

/// Huffman symbols of `n_bits` bits of `stream` into `s.values`, with
/// `rlc` the run-length symbol (followed by 8 bits: how often the value
/// before repeats). The stream must hold exactly the values, in exactly
/// `n_bits` bits.
fn decode(stream: &[u8], n_bits: u64, rlc: u32, s: &mut PizScratch) -> Result<()> {
    #[cfg(target_arch = "x86_64")]
    if crate::simd::bmi2() {
        // SAFETY: the CPU has BMI1, BMI2 and LZCNT.
        #[allow(unsafe_code)]
        return unsafe { decode_bmi2(stream, n_bits, rlc, s) };
    }
    decode_any(stream, n_bits, rlc, s)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "bmi1,bmi2,lzcnt")]
fn decode_bmi2(stream: &[u8], n_bits: u64, rlc: u32, s: &mut PizScratch) -> Result<()> {
    decode_any(stream, n_bits, rlc, s)
}

#[inline(always)]
fn decode_any(stream: &[u8], n_bits: u64, rlc: u32, s: &mut PizScratch) -> Result<()> {
    let out = &mut s.values[..];
    let (table, long, lengths) = (&*s.table, &s.long_syms, &s.long_lengths);
    let mut r = Bits { data: stream, pos: 0, buf: 0, have: 0 };
    let mut produced = 0usize;
    while produced < out.len() {
        r.refill();
        // Four short codes a refill while the buffer holds them (57 bits ≥
        // 4 × 12) and the output has room: no checks between them.
        while r.have >= 4 * TABLE_BITS as u64 && produced + 4 <= out.len() {
            let dst = &mut out[produced..produced + 4];
            let mut k = 0;
            while k < 4 {
                let e = table[(r.buf >> (64 - TABLE_BITS)) as usize];
                let l = e & 0xff;
                if l.wrapping_sub(1) >= TABLE_BITS {
                    break;
                }
                r.buf <<= l;
                r.have -= l as u64;
                dst[k] = (e >> 8) as u16;
                k += 1;
            }
            produced += k;
            if k < 4 {
                break;
            }
            r.refill();
        }
        // Short codes, as many as the buffer holds.
        while r.have >= TABLE_BITS as u64 && produced < out.len() {
            let e = table[(r.buf >> (64 - TABLE_BITS)) as usize];
            let l = e & 0xff;
            if l.wrapping_sub(1) >= TABLE_BITS {
                break; // a longer code, the run-length code or none
            }
            r.buf <<= l;
            r.have -= l as u64;
            out[produced] = (e >> 8) as u16;
            produced += 1;
        }
        if produced == out.len() {
            break;
        }
        // One symbol the slow way: a long code, a run, or the stream's end.
        r.refill();
        let e = table[(r.buf >> (64 - TABLE_BITS)) as usize];
        let (sym, len) = if e != 0 {
            (e >> 8, (e & 0x7f) as u64)
        } else {
            lengths
                .iter()
                .find_map(|&(l, first, count, at)| {
                    let k = (r.buf >> (64 - l)).wrapping_sub(first);
                    (k < count).then(|| (long[at + k as usize], l))
                })
                .ok_or("invalid code")?
        };
        if len > r.have {
            return Err("stream cut short");
        }
        r.skip(len);
        if sym == rlc {
            r.refill();
            if r.have < 8 {
                return Err("stream cut short");
            }
            let run = (r.buf >> 56) as usize;
            r.skip(8);
            if produced == 0 || produced + run > out.len() {
                return Err("run out of place");
            }
            let v = out[produced - 1];
            out[produced..produced + run].fill(v);
            produced += run;
        } else {
            out[produced] = sym as u16;
            produced += 1;
        }
    }
    // Exactly the stream's bits: no code reached into the padding, and no
    // code is left unread.
    if r.consumed() != n_bits {
        return Err("stream length disagrees with its bit count");
    }
    Ok(())
}

/// An MSB-first bit reader: `buf`'s top `have` bits are the next ones.
struct Bits<'a> {
    data: &'a [u8],
    pos: usize,
    buf: u64,
    have: u64,
}

impl Bits<'_> {
    /// Tops the buffer up to at least 57 bits (fewer at the stream's end,
    /// where zeros follow).
    #[inline(always)]
    fn refill(&mut self) {
        if let Some(b) = self.data.get(self.pos..self.pos + 8) {
            let word = u64::from_be_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]);
            self.buf |= word >> self.have;
            let took = (63 - self.have) >> 3;
            self.pos += took as usize;
            self.have += took << 3;
        } else {
            while self.have <= 56 {
                let Some(&b) = self.data.get(self.pos) else {
                    return;
                };
                self.buf |= (b as u64) << (56 - self.have);
                self.pos += 1;
                self.have += 8;
            }
        }
    }

    /// Bits taken off the buffer so far.
    fn consumed(&self) -> u64 {
        self.pos as u64 * 8 - self.have
    }

    #[inline(always)]
    fn skip(&mut self, n: u64) {
        self.buf = if n >= 64 { 0 } else { self.buf << n };
        self.have -= n;
    }
}

/// OpenEXR's 14-bit Haar step inverse (`wdec14`).
#[inline(always)]
fn wdec14(l: u16, h: u16) -> (u16, u16) {
    let (ls, hs) = (l as i16 as i32, h as i16 as i32);
    let ai = ls + (hs & 1) + (hs >> 1);
    (ai as i16 as u16, (ai - hs) as i16 as u16)
}

/// OpenEXR's 16-bit Haar step inverse (`wdec16`).
#[inline(always)]
fn wdec16(l: u16, h: u16) -> (u16, u16) {
    let (m, d) = (l as i32, h as i32);
    let b = (m - (d >> 1)) & 0xffff;
    let a = (d + b - 0x8000) & 0xffff;
    (a as u16, b as u16)
}

/// The 2-D wavelet inverse in place (`wav2Decode`) of the `nx × ny`
/// samples starting at `base` of `v`, `ox` apart in x and `oy` in y; `mx`
/// is the largest value (under 2^14, the cheaper 14-bit step is exact).
fn wavelet_decode(v: &mut [u16], base: usize, (nx, ox): (usize, usize), (ny, oy): (usize, usize), mx: u16) {
    if mx < 1 << 14 {
        wavelet_levels(v, base, (nx, ox), (ny, oy), wdec14);
    } else {
        wavelet_levels(v, base, (nx, ox), (ny, oy), wdec16);
    }
}

#[inline(always)]
fn wavelet_levels(
    v: &mut [u16],
    base: usize,
    (nx, ox): (usize, usize),
    (ny, oy): (usize, usize),
    dec: impl Fn(u16, u16) -> (u16, u16),
) {
    let n = nx.min(ny);
    let mut p = 1usize;
    while p <= n {
        p <<= 1;
    }
    p >>= 1;
    let mut p2 = p;
    p >>= 1;
    while p >= 1 {
        let (ox1, oy1, ox2, oy2) = (ox * p, oy * p, ox * p2, oy * p2);
        let ey = base + oy * (ny - p2);
        let mut py = base;
        if p == 1 && ox == 1 {
            // The finest level of a half channel (three quarters of the
            // work): adjacent 2 × 2 squares of two rows, independent, so
            // the loop vectorises.
            let pairs = nx / 2;
            while py <= ey {
                let (head, tail) = v.split_at_mut(py + oy);
                let (top, bottom) = (&mut head[py..py + 2 * pairs], &mut tail[..2 * pairs]);
                for (t, b) in top.chunks_exact_mut(2).zip(bottom.chunks_exact_mut(2)) {
                    let (i00, i10) = dec(t[0], b[0]);
                    let (i01, i11) = dec(t[1], b[1]);
                    (t[0], t[1]) = dec(i00, i01);
                    (b[0], b[1]) = dec(i10, i11);
                }
                if nx & 1 != 0 {
                    let px = py + 2 * pairs;
                    (v[px], v[px + oy]) = dec(v[px], v[px + oy]);
                }
                py += oy2;
            }
        }
        while py <= ey {
            let ex = py + ox * (nx - p2);
            let mut px = py;
            while px <= ex {
                let (p01, p10) = (px + ox1, px + oy1);
                let p11 = p10 + ox1;
                let (i00, i10) = dec(v[px], v[p10]);
                let (i01, i11) = dec(v[p01], v[p11]);
                (v[px], v[p01]) = dec(i00, i01);
                (v[p10], v[p11]) = dec(i10, i11);
                px += ox2;
            }
            if nx & p != 0 {
                let p10 = px + oy1;
                (v[px], v[p10]) = dec(v[px], v[p10]);
            }
            py += oy2;
        }
        if ny & p != 0 {
            let ex = py + ox * (nx - p2);
            let mut px = py;
            while px <= ex {
                let p01 = px + ox1;
                (v[px], v[p01]) = dec(v[px], v[p01]);
                px += ox2;
            }
        }
        p2 = p;
        p >>= 1;
    }
}
