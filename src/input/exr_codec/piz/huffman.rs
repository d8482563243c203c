//! PIZ's Huffman stage: the code table read from the block, the decoding
//! table built from it, and the bit streams decoded (alone, or several
//! interleaved in one loop).

use super::*;

/// Symbols of the Huffman code (every u16 and the run-length code).
pub(super) const ENC_SIZE: usize = (1 << 16) + 1;

/// Bits of the direct decoding table: 14 holds nine in ten codes of a
/// block as noisy as 83 % of its raw size (12 held six in ten), and four
/// such codes fit one refill of the bit buffer (56 bits).
pub(super) const TABLE_BITS: u32 = 14;
const _: () = assert!(4 * TABLE_BITS <= 56 && 2 * (TABLE_BITS + SUB_BITS) <= 56);

/// Code lengths at which the packed table says "a run of zeros".
pub(super) const SHORT_ZEROCODE_RUN: u64 = 59;

pub(super) const LONG_ZEROCODE_RUN: u64 = 63;

pub(super) const SHORTEST_LONG_RUN: u64 = 2 + LONG_ZEROCODE_RUN - SHORT_ZEROCODE_RUN;

/// Bits of a second-level table: codes up to `TABLE_BITS + SUB_BITS` long
/// are found in two lookups, longer ones by a search over the lengths.
pub(super) const SUB_BITS: u32 = 8;

/// The longest code this decoder reads (the bit buffer's guarantee).
pub(super) const MAX_CODE_BITS: u64 = 56;

/// Marks the run-length symbol's entries in the direct table.
pub(super) const RUN: u32 = 0x80;

/// The direct table's entry for a longer code or none.
pub(super) const LONG: u8 = 0x40;

/// The direct table's bytes: per entry its code length ([`LONG`] for a
/// longer code or none, with [`RUN`] added for the run-length code), then per
/// entry its symbol, 16 bits little-endian. Lengths and symbols apart so
/// that the length, which the next code waits on, is one byte load.
pub(super) const TABLE_BYTES: usize = 3 << TABLE_BITS;

/// The code of OpenEXR's Huffman stream (`hufUncompress`), built into `s`:
/// the stream's bytes, its bit count and its run-length symbol.
pub(super) fn huffman_code<'i>(input: &'i [u8], s: &mut PizScratch) -> Result<(&'i [u8], u64, u32)> {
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
pub(super) fn build_decoder(s: &mut PizScratch, i_max: usize) -> Result<()> {
    let mut count = [0u64; 59];
    for &(_, l) in &s.coded {
        count[l as usize] += 1;
    }
    // Kraft: more codes than the lengths allow would overlap. A length's
    // room is also how often its codes are met (2^-length each).
    let room_of = |l: usize| (count[l] as u128) << (58 - l);
    let room: u128 = (1..=58).map(room_of).sum();
    if room > 1u128 << 58 {
        return Err("code lengths over-subscribed");
    }
    let long_room: u128 = (TABLE_BITS as usize + 1..=58).map(room_of).sum();
    s.long_share = if room > 0 { long_room as f64 / room as f64 } else { 0.0 };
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
    build_second_level(s);
    Ok(())
}

/// The second-level tables of the longer codes (`s.long_lengths`,
/// `s.long_syms`): per direct-table prefix, a table of the bits after it, as many
/// as its longest code needs (at most [`SUB_BITS`]).
fn build_second_level(s: &mut PizScratch) {
    let tb = TABLE_BITS as u64;
    let mut longest = [0u8; 1 << TABLE_BITS];
    for &(l, first, count, _) in &s.long_lengths {
        for code in first..first + count {
            let p = (code >> (l - tb)) as usize;
            longest[p] = longest[p].max(l as u8);
        }
    }
    s.subs.clear();
    for (p, &l) in longest.iter().enumerate() {
        s.sub[p] = 0;
        if l > 0 {
            let bits = (l as u32 - TABLE_BITS).min(SUB_BITS);
            s.sub[p] = (s.subs.len() as u32) << 5 | bits;
            s.subs.resize(s.subs.len() + (1 << bits), 0);
        }
    }
    for &(l, first, count, at) in &s.long_lengths {
        let extra = (l - tb) as u32;
        for (k, code) in (first..first + count).enumerate() {
            let p = (code >> extra) as usize;
            let (offset, bits) = ((s.sub[p] >> 5) as usize, s.sub[p] & 31);
            if extra > bits {
                continue; // past the second level: searched for
            }
            let suffix = (code & ((1 << extra) - 1)) as usize;
            let from = offset + (suffix << (bits - extra));
            let entry = (l as u32) << 24 | s.long_syms[at + k];
            s.subs[from..from + (1 << (bits - extra))].fill(entry);
        }
    }
}

/// One block's Huffman symbols being decoded into `out`: `n_bits` bits
/// of codes. The stream must hold exactly the values, in exactly `n_bits`
/// bits.
pub(super) struct Stream<'a> {
    pub(super) at: Cursor<'a>,
    pub(super) out: &'a mut [u16],
    pub(super) code: Code<'a>,
    pub(super) n_bits: u64,
}

/// Where a stream's decoding is: copied into a local for the loops, so
/// that the compiler keeps it in registers (it cannot tell that writes to
/// `out` leave a field behind a reference alone).
#[derive(Clone, Copy)]
pub(super) struct Cursor<'a> {
    pub(super) r: Bits<'a>,
    pub(super) produced: usize,
}

/// A block's Huffman code ([`build_decoder`]) and its run-length symbol
/// `rlc` (followed by 8 bits: how often the value before repeats).
#[derive(Clone, Copy)]
pub(super) struct Code<'a> {
    pub(super) table: &'a [u8; TABLE_BYTES],
    pub(super) long: &'a [u32],
    pub(super) lengths: &'a [(u64, u64, u64, usize)],
    pub(super) sub: &'a [u32; 1 << TABLE_BITS],
    pub(super) subs: &'a [u32],
    pub(super) rlc: u32,
}

/// How interleaved streams stopped: one done, or one failed (which, why).
pub(super) type Which = std::result::Result<(), (usize, &'static str)>;

impl Stream<'_> {
    /// The whole stream, alone.
    pub(super) fn run_alone(&mut self) -> Result<()> {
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
    pub(super) fn run_alone_bmi2(&mut self) -> Result<()> {
        self.run_alone_any()
    }

    #[inline(always)]
    pub(super) fn run_alone_any(&mut self) -> Result<()> {
        let (mut c, code, out) = (self.at, self.code, &mut *self.out);
        while c.produced < out.len() {
            c.r.refill();
            while c.can_take_four(out.len()) && code.four(&mut c, out) {
                c.r.refill();
            }
            code.shorts(&mut c, out);
            code.mixed(&mut c, out);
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
    pub(super) fn run_many<const N: usize>(s: &mut [Self; N]) -> [Result<()>; N] {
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
    pub(super) fn interleave_bmi2<const N: usize>(s: &mut [Self; N]) -> Which {
        Self::interleave(s)
    }

    /// All streams four short codes at a time until one of them is done;
    /// a stream that meets a longer code, a run or its end takes that one
    /// symbol alone and they go on.
    #[inline(always)]
    pub(super) fn interleave<const N: usize>(s: &mut [Self; N]) -> Which {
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
                    code[k].mixed(&mut c[k], out[k]);
                    if c[k].produced < n[k] {
                        code[k].one(&mut c[k], out[k]).map_err(|e| (k, e))?;
                    }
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
    /// Whether the buffer holds four short codes (a refill's 56 bits ≥ 4 × 14) and
    /// an output of `len` values has room for them.
    #[inline(always)]
    pub(super) fn can_take_four(&self, len: usize) -> bool {
        self.r.have >= 4 * TABLE_BITS as u64 && self.produced + 4 <= len
    }
}

impl Code<'_> {
    /// The symbol of direct-table entry `i` (a short code's).
    #[inline(always)]
    pub(super) fn sym(&self, i: usize) -> u16 {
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
    pub(super) fn four(&self, c: &mut Cursor<'_>, out: &mut [u16]) -> bool {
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

    /// The symbol and length of the longer code at the top of `buf`, whose
    /// first bits are direct-table entry `i`: from its second-level table,
    /// else by a search over the lengths; `None` for no code.
    #[inline(always)]
    pub(super) fn long_code(&self, i: usize, buf: u64) -> Option<(u32, u64)> {
        let e = self.second_level(i, buf);
        if e != 0 {
            return Some((e & 0xff_ffff, (e >> 24) as u64));
        }
        self.lengths.iter().find_map(|&(l, first, count, at)| {
            let k = (buf >> (64 - l)).wrapping_sub(first);
            (k < count).then(|| (self.long[at + k as usize], l))
        })
    }

    /// The second-level entry (`length << 24 | symbol`) of the longer code
    /// at the top of `buf`, whose first bits are direct-table entry `i`; 0
    /// where the second level does not reach (or holds no code).
    #[inline(always)]
    pub(super) fn second_level(&self, i: usize, buf: u64) -> u32 {
        let sub = self.sub[i];
        let bits = sub & 31;
        if bits == 0 {
            return 0;
        }
        let j = ((buf << TABLE_BITS) >> (64 - bits)) as usize;
        self.subs.get((sub >> 5) as usize + j).copied().unwrap_or(0)
    }

    /// Codes short and longer (those the second level holds), refilling as
    /// it goes, up to eight short codes in a row (the fast loops' again), a
    /// run, a code past the second level, or the end of the stream or of
    /// `out`: a noisy block's codes are often longer than the direct
    /// table's, and [`Code::one`] takes each alone.
    #[inline(always)]
    pub(super) fn mixed(&self, c: &mut Cursor<'_>, out: &mut [u16]) {
        const MAX: u64 = (TABLE_BITS + SUB_BITS) as u64;
        let mut shorts = 0;
        loop {
            c.r.refill();
            if c.r.have < MAX {
                return;
            }
            // Two codes of at most MAX bits a refill (2 × 22 ≤ 56). Eight
            // short codes in a row: the fast loops take them faster.
            for _ in 0..2 {
                if c.produced >= out.len() || shorts == 8 {
                    return;
                }
                let i = (c.r.buf >> (64 - TABLE_BITS)) as usize;
                let l = self.table[i] as u32;
                let (sym, len) = if l == LONG as u32 {
                    let e = self.second_level(i, c.r.buf);
                    if e == 0 || e & 0xff_ffff == self.rlc {
                        return; // past the second level, or the run-length code
                    }
                    shorts = 0;
                    (e as u16, e >> 24)
                } else if l & RUN != 0 {
                    return;
                } else {
                    shorts += 1;
                    (self.sym(i), l)
                };
                c.r.buf <<= len;
                c.r.have -= len as u64;
                out[c.produced] = sym;
                c.produced += 1;
            }
        }
    }

    /// Short codes, as many as the buffer holds.
    #[inline(always)]
    pub(super) fn shorts(&self, c: &mut Cursor<'_>, out: &mut [u16]) {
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
    pub(super) fn one(&self, c: &mut Cursor<'_>, out: &mut [u16]) -> Result<()> {
        let r = &mut c.r;
        r.refill();
        let i = (r.buf >> (64 - TABLE_BITS)) as usize;
        let l = self.table[i] as u32;
        let (sym, len) = if l & RUN != 0 {
            (self.rlc, (l & 0x7f) as u64)
        } else if l != LONG as u32 {
            (self.sym(i) as u32, l as u64)
        } else {
            self.long_code(i, r.buf).ok_or("invalid code")?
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
pub(super) struct Bits<'a> {
    pub(super) data: &'a [u8],
    pub(super) pos: usize,
    pub(super) buf: u64,
    pub(super) have: u64,
}

impl Bits<'_> {
    /// Tops the buffer up to at least 56 bits (fewer at the stream's end,
    /// where zeros follow).
    #[inline(always)]
    pub(super) fn refill(&mut self) {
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
    pub(super) fn consumed(&self) -> u64 {
        self.pos as u64 * 8 - self.have
    }

    #[inline(always)]
    pub(super) fn skip(&mut self, n: u64) {
        self.buf = if n >= 64 { 0 } else { self.buf << n };
        self.have -= n;
    }
}
