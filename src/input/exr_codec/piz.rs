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
/// The direct table's entry for a longer code or none.
const LONG: u8 = 0x40;
/// The direct table's bytes: per entry its code length ([`LONG`] for a
/// longer code or none, with [`RUN`] added for the run-length code), then per
/// entry its symbol, 16 bits little-endian. Lengths and symbols apart so
/// that the length, which the next code waits on, is one byte load.
const TABLE_BYTES: usize = 3 << TABLE_BITS;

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

/// `N` blocks as [`decompress`] decodes each, their Huffman streams in
/// one loop: a stream's symbols wait on each other (each code's length
/// says where the next starts), independent streams overlap in the CPU.
pub(crate) fn decompress_many<'a, const N: usize>(
    inputs: [&[u8]; N],
    u16s: &[usize],
    sizes: [(usize, usize); N],
    mut s: [&'a mut PizScratch; N],
) -> [Result<Values<'a>>; N] {
    let prepared: Vec<Result<Prepared<'_>>> =
        s.iter_mut().zip(inputs).zip(sizes).map(|((s, input), size)| prepare(input, u16s, size, s)).collect();
    let decoded: [Result<()>; N] = if prepared.iter().all(|p| p.is_ok()) {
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
            code: Code { table: &s.table, long: &s.long_syms, lengths: &s.long_lengths, rlc: self.rlc },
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

/// The code of OpenEXR's Huffman stream (`hufUncompress`), built into `s`:
/// the stream's bytes, its bit count and its run-length symbol.
fn huffman_code<'i>(input: &'i [u8], s: &mut PizScratch) -> Result<(&'i [u8], u64, u32)> {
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
    Ok((stream, n_bits, i_max as u32))
}

/// The decoder of the code lengths `s.coded`: canonical
/// codes as `hufCanonicalCodeTable` assigns them (the longest codes are
/// numerically first, a length's codes consecutive in symbol order), the
/// direct table (`TABLE_BITS` bits, [`TABLE_BYTES`]: a length, with
/// [`RUN`] added for the run-length symbol `i_max`, [`LONG`] for a longer code;
/// and a symbol), and per longer length its first code and its symbols.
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
    s.table[..1 << TABLE_BITS].fill(LONG);
    for &(sym, l) in &s.coded {
        let l = l as usize;
        let code = next[l];
        next[l] += 1;
        if code >> l != 0 {
            return Err("invalid code");
        }
        if l <= TABLE_BITS as usize {
            let first = (code << (TABLE_BITS as usize - l)) as usize;
            let len = l as u8 | if sym as usize == i_max { RUN as u8 } else { 0 };
            let n = 1 << (TABLE_BITS as usize - l);
            s.table[first..first + n].fill(len);
            // The run-length symbol (up to 2^16) is never read from here.
            let sym = (sym as u16).to_le_bytes();
            for k in first..first + n {
                let at = (1 << TABLE_BITS) + 2 * k;
                s.table[at..at + 2].copy_from_slice(&sym);
            }
        } else {
            s.long_syms[slot[l]] = sym;
            slot[l] += 1;
        }
    }
    Ok(())
}

/// One block's Huffman symbols being decoded into `out`: `n_bits` bits
/// of codes. The stream must hold exactly the values, in exactly `n_bits`
/// bits.
struct Stream<'a> {
    at: Cursor<'a>,
    out: &'a mut [u16],
    code: Code<'a>,
    n_bits: u64,
}

/// Where a stream's decoding is: copied into a local for the loops, so
/// that the compiler keeps it in registers (it cannot tell that writes to
/// `out` leave a field behind a reference alone).
#[derive(Clone, Copy)]
struct Cursor<'a> {
    r: Bits<'a>,
    produced: usize,
}

/// A block's Huffman code ([`build_decoder`]) and its run-length symbol
/// `rlc` (followed by 8 bits: how often the value before repeats).
#[derive(Clone, Copy)]
struct Code<'a> {
    table: &'a [u8; TABLE_BYTES],
    long: &'a [u32],
    lengths: &'a [(u64, u64, u64, usize)],
    rlc: u32,
}

/// How interleaved streams stopped: one done, or one failed (which, why).
type Which = std::result::Result<(), (usize, &'static str)>;

impl Stream<'_> {
    /// The whole stream, alone.
    fn run_alone(&mut self) -> Result<()> {
        #[cfg(target_arch = "x86_64")]
        if crate::simd::Bmi2::detect().is_some() {
            // SAFETY: the CPU has BMI1, BMI2 and LZCNT.
            #[allow(unsafe_code)]
            return unsafe { self.run_alone_bmi2() };
        }
        self.run_alone_any()
    }

    /// [`Stream::run_alone`] compiled with BMI2 (shifts by a register in
    /// one instruction, off the `cl` register).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "bmi1,bmi2,lzcnt")]
    fn run_alone_bmi2(&mut self) -> Result<()> {
        self.run_alone_any()
    }

    #[inline(always)]
    fn run_alone_any(&mut self) -> Result<()> {
        let (mut c, code, out) = (self.at, self.code, &mut *self.out);
        while c.produced < out.len() {
            c.r.refill();
            while c.can_take_four(out.len()) && code.four(&mut c, out) {
                c.r.refill();
            }
            code.shorts(&mut c, out);
            if c.produced < out.len() {
                code.one(&mut c, out)?;
            }
        }
        self.at = c;
        // Exactly the stream's bits: no code reached into the padding, and
        // no code is left unread.
        if c.r.consumed() != self.n_bits {
            return Err("stream length disagrees with its bit count");
        }
        Ok(())
    }

    /// `N` whole streams, their short codes interleaved; each result is
    /// its own stream's.
    fn run_many<const N: usize>(s: &mut [Self; N]) -> [Result<()>; N] {
        #[cfg(target_arch = "x86_64")]
        let stopped = if crate::simd::Bmi2::detect().is_some() {
            // SAFETY: the CPU has BMI1, BMI2 and LZCNT.
            #[allow(unsafe_code)]
            unsafe {
                Self::interleave_bmi2(s)
            }
        } else {
            Self::interleave(s)
        };
        #[cfg(not(target_arch = "x86_64"))]
        let stopped = Self::interleave(s);
        // One of them is done or failed: the others go on alone.
        std::array::from_fn(|k| match stopped {
            Err((which, e)) if which == k => Err(e),
            _ => s[k].run_alone(),
        })
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "bmi1,bmi2,lzcnt")]
    fn interleave_bmi2<const N: usize>(s: &mut [Self; N]) -> Which {
        Self::interleave(s)
    }

    /// All streams four short codes at a time until one of them is done;
    /// a stream that meets a longer code, a run or its end takes that one
    /// symbol alone and they go on.
    #[inline(always)]
    fn interleave<const N: usize>(s: &mut [Self; N]) -> Which {
        let mut c = s.each_ref().map(|st| st.at);
        let code = s.each_ref().map(|st| st.code);
        let out = s.each_mut().map(|st| &mut *st.out);
        let n = out.each_ref().map(|o| o.len());
        while (0..N).all(|k| c[k].produced < n[k]) {
            for c in c.iter_mut() {
                c.r.refill();
            }
            let mut full = [true; N];
            while (0..N).all(|k| c[k].can_take_four(n[k])) {
                for k in 0..N {
                    full[k] = code[k].four(&mut c[k], out[k]);
                }
                if !full.iter().all(|&f| f) {
                    break;
                }
                for c in c.iter_mut() {
                    c.r.refill();
                }
            }
            // A stream the fast loop finished (its values all there, with
            // bits left over: a damaged stream) takes no symbol more.
            for k in 0..N {
                if c[k].produced < n[k] && (!full[k] || !c[k].can_take_four(n[k])) {
                    code[k].one(&mut c[k], out[k]).map_err(|e| (k, e))?;
                }
            }
        }
        for (st, c) in s.iter_mut().zip(c) {
            st.at = c;
        }
        Ok(())
    }
}

impl Cursor<'_> {
    /// Whether the buffer holds four short codes (57 bits ≥ 4 × 12) and
    /// an output of `len` values has room for them.
    #[inline(always)]
    fn can_take_four(&self, len: usize) -> bool {
        self.r.have >= 4 * TABLE_BITS as u64 && self.produced + 4 <= len
    }
}

impl Code<'_> {
    /// The symbol of direct-table entry `i` (a short code's).
    #[inline(always)]
    fn sym(&self, i: usize) -> u16 {
        let at = (1 << TABLE_BITS) + 2 * (i & ((1 << TABLE_BITS) - 1));
        u16::from_le_bytes([self.table[at], self.table[at + 1]])
    }

    /// Up to four short codes, no checks between them
    /// ([`Cursor::can_take_four`] holds); whether all four were short.
    /// Four are read with one test of their entries' flags after them (a
    /// flagged entry's shift is garbage, but the buffer is not kept then);
    /// a group holding a longer code, a run or none is read again one code
    /// at a time, up to that one.
    #[inline(always)]
    fn four(&self, c: &mut Cursor<'_>, out: &mut [u16]) -> bool {
        let dst = &mut out[c.produced..c.produced + 4];
        let (mut buf, mut used, mut flags) = (c.r.buf, 0u32, 0u32);
        for d in dst.iter_mut() {
            let i = (buf >> (64 - TABLE_BITS)) as usize;
            let l = self.table[i] as u32;
            flags |= l;
            buf = buf.wrapping_shl(l);
            used += l;
            *d = self.sym(i);
        }
        if flags & (RUN | LONG as u32) == 0 {
            c.r.buf = buf;
            c.r.have -= used as u64;
            c.produced += 4;
            return true;
        }
        let mut k = 0;
        while k < 4 {
            let i = (c.r.buf >> (64 - TABLE_BITS)) as usize;
            let l = self.table[i] as u32;
            if l.wrapping_sub(1) >= TABLE_BITS {
                break;
            }
            c.r.buf <<= l;
            c.r.have -= l as u64;
            dst[k] = self.sym(i);
            k += 1;
        }
        c.produced += k;
        k == 4
    }

    /// Short codes, as many as the buffer holds.
    #[inline(always)]
    fn shorts(&self, c: &mut Cursor<'_>, out: &mut [u16]) {
        while c.r.have >= TABLE_BITS as u64 && c.produced < out.len() {
            let i = (c.r.buf >> (64 - TABLE_BITS)) as usize;
            let l = self.table[i] as u32;
            if l.wrapping_sub(1) >= TABLE_BITS {
                break; // a longer code, the run-length code or none
            }
            c.r.buf <<= l;
            c.r.have -= l as u64;
            out[c.produced] = self.sym(i);
            c.produced += 1;
        }
    }

    /// One symbol the slow way: a long code, a run, or the stream's end.
    #[inline(always)]
    fn one(&self, c: &mut Cursor<'_>, out: &mut [u16]) -> Result<()> {
        let r = &mut c.r;
        r.refill();
        let i = (r.buf >> (64 - TABLE_BITS)) as usize;
        let l = self.table[i] as u32;
        let (sym, len) = if l & RUN != 0 {
            (self.rlc, (l & 0x7f) as u64)
        } else if l != LONG as u32 {
            (self.sym(i) as u32, l as u64)
        } else {
            self.lengths
                .iter()
                .find_map(|&(l, first, count, at)| {
                    let k = (r.buf >> (64 - l)).wrapping_sub(first);
                    (k < count).then(|| (self.long[at + k as usize], l))
                })
                .ok_or("invalid code")?
        };
        if len > r.have {
            return Err("stream cut short");
        }
        r.skip(len);
        let produced = c.produced;
        if sym == self.rlc {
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
            c.produced += run;
        } else {
            // No caller asks for a value past the end; if one did, that is
            // a damaged stream's error, not an index out of bounds.
            *out.get_mut(produced).ok_or("a value past the block's end")? = sym as u16;
            c.produced += 1;
        }
        Ok(())
    }
}

/// An MSB-first bit reader: `buf`'s top `have` bits are the next ones.
#[derive(Clone, Copy)]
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
    let simd = crate::simd::Avx2::detect().is_some();
    if mx < 1 << 14 {
        let kernels: [Squares; 2] = [squares_avx2::<false, 1>, squares_avx2::<false, 2>];
        wavelet_levels(v, base, (nx, ox), (ny, oy), wdec14, simd.then_some(kernels));
    } else {
        let kernels: [Squares; 2] = [squares_avx2::<true, 1>, squares_avx2::<true, 2>];
        wavelet_levels(v, base, (nx, ox), (ny, oy), wdec16, simd.then_some(kernels));
    }
}

/// A vectorised level of a half channel: `(top, bottom)` rows → samples
/// done (the finest level, then the next: [`squares_avx2`]).
type Squares = fn(&mut [u16], &mut [u16]) -> usize;

/// The 2 × 2 squares of level `P` (1, the finest, or 2) of a row pair,
/// 16 samples a step (eight squares of level 1, four of level 2, whose
/// samples are every other one): the first `16 k` samples of `top` and
/// `bottom` (as many as fit), each square as [`wavelet_levels`] takes it;
/// returns how many samples. With `WIDE`, the 16-bit step ([`wdec16`]),
/// else the 14-bit one ([`wdec14`]). None without AVX2.
#[cfg(target_arch = "x86_64")]
fn squares_avx2<const WIDE: bool, const P: usize>(top: &mut [u16], bottom: &mut [u16]) -> usize {
    #[target_feature(enable = "avx2")]
    fn run<const WIDE: bool, const P: usize>(top: &mut [u16], bottom: &mut [u16]) -> usize {
        use std::arch::x86_64::*;
        // The Haar step on 16 lanes, wrapping 16-bit arithmetic (the
        // scalar steps' results truncated to 16 bits).
        #[inline]
        #[target_feature(enable = "avx2")]
        fn dec<const WIDE: bool>(l: __m256i, h: __m256i) -> (__m256i, __m256i) {
            if WIDE {
                let b = _mm256_sub_epi16(l, _mm256_srli_epi16(h, 1));
                let a = _mm256_add_epi16(_mm256_add_epi16(h, b), _mm256_set1_epi16(i16::MIN));
                (a, b)
            } else {
                let one = _mm256_set1_epi16(1);
                let a =
                    _mm256_add_epi16(_mm256_add_epi16(l, _mm256_and_si256(h, one)), _mm256_srai_epi16(h, 1));
                (a, _mm256_sub_epi16(a, h))
            }
        }
        // Level 1: within each pair of lanes (even, odd) = (l, h) → (a, b):
        // the odd lanes shifted down, stepped, the b results shifted back.
        // Level 2: the same on lanes 4j and 4j + 2, lanes 4j + 1 and
        // 4j + 3 (level 1's samples) kept.
        #[inline]
        #[target_feature(enable = "avx2")]
        fn across<const WIDE: bool, const P: usize>(x: __m256i) -> __m256i {
            if P == 1 {
                let (a, b) = dec::<WIDE>(x, _mm256_srli_epi32(x, 16));
                _mm256_blend_epi16(a, _mm256_slli_epi32(b, 16), 0b1010_1010)
            } else {
                let (a, b) = dec::<WIDE>(x, _mm256_srli_epi64(x, 32));
                let x = _mm256_blend_epi16(x, a, 0b0001_0001);
                _mm256_blend_epi16(x, _mm256_slli_epi64(b, 32), 0b0100_0100)
            }
        }
        let n = top.len().min(bottom.len()) / 16 * 16;
        for (t, b) in top[..n].chunks_exact_mut(16).zip(bottom[..n].chunks_exact_mut(16)) {
            // SAFETY: `t` and `b` are 16 u16s (32 bytes) each; unaligned
            // loads and stores of 32 bytes from their own pointers.
            #[allow(unsafe_code)]
            unsafe {
                let (pt, pb) = (t.as_mut_ptr() as *mut __m256i, b.as_mut_ptr() as *mut __m256i);
                let (t, b) = (_mm256_loadu_si256(pt), _mm256_loadu_si256(pb));
                let (mut i0, mut i1) = dec::<WIDE>(t, b);
                if P == 2 {
                    // Only the even lanes are level 2's.
                    (i0, i1) =
                        (_mm256_blend_epi16(t, i0, 0b0101_0101), _mm256_blend_epi16(b, i1, 0b0101_0101));
                }
                _mm256_storeu_si256(pt, across::<WIDE, P>(i0));
                _mm256_storeu_si256(pb, across::<WIDE, P>(i1));
            }
        }
        n
    }
    if crate::simd::Avx2::detect().is_none() {
        return 0;
    }
    // SAFETY: the `Avx2` token (just made) proves the CPU has AVX2.
    #[allow(unsafe_code)]
    unsafe {
        run::<WIDE, P>(top, bottom)
    }
}

#[cfg(not(target_arch = "x86_64"))]
fn squares_avx2<const WIDE: bool, const P: usize>(_: &mut [u16], _: &mut [u16]) -> usize {
    0
}

#[inline(always)]
fn wavelet_levels(
    v: &mut [u16],
    base: usize,
    (nx, ox): (usize, usize),
    (ny, oy): (usize, usize),
    dec: impl Fn(u16, u16) -> (u16, u16),
    simd: Option<[Squares; 2]>,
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
            // work): adjacent 2 × 2 squares of two rows, independent.
            let pairs = nx / 2;
            while py <= ey {
                let (head, tail) = v.split_at_mut(py + oy);
                let (top, bottom) = (&mut head[py..py + 2 * pairs], &mut tail[..2 * pairs]);
                let done = simd.map_or(0, |[level1, _]| level1(top, bottom));
                let (top, bottom) = (&mut top[done..], &mut bottom[done..]);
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
            if let (2, 1, Some([_, level2])) = (p, ox, simd) {
                // The next level of a half channel: its squares' samples
                // are every other one of two rows, 4 · squares of each.
                let squares = (nx - p2) / p2 + 1;
                let (head, tail) = v.split_at_mut(py + oy1);
                px += level2(&mut head[py..py + 4 * squares], &mut tail[..4 * squares]);
            }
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

#[cfg(test)]
mod tests {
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
        let (w, h) = (211, 90); // blocks of 32, 32 and 26 rows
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
        // The halves' bits.
        let halves = |v: Values<'_>| -> Vec<u32> {
            match v {
                Values::Indexed(v, values) => v.iter().map(|&i| values[i as usize].to_bits()).collect(),
                Values::Words(_) => panic!("half channels come indexed"),
            }
        };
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
}
