//! The fast PNG setting's deflate stream: one dynamic Huffman block with
//! `fdeflate`'s fixed code (fitted to filtered image data), holding literals
//! and runs of zero bytes only (a zero, then a match of distance 1), as
//! `fdeflate` 0.3 writes it. The same symbols, so the same bytes (a test
//! checks), written with a branch-free bit writer into room made for the
//! worst case, four literals a write. `fdeflate` pushes every 8 bytes of
//! output through `io::Write` and tests each write's bit count: it was a
//! fifth of `map`'s time on noisy frames (docs/bench.md).
//!
//! The code is read from the block header `fdeflate` writes (RFC 1951
//! §3.2.7), so it is `fdeflate`'s by construction; a header this reader
//! does not expect makes [`Code::get`] `None`, and the caller falls back to
//! `fdeflate` itself.

use std::sync::OnceLock;

/// The code of one deflate stream, ready to write.
pub(super) struct Code {
    /// The zlib header and the block header, whole bytes.
    head: Vec<u8>,
    /// The block header's last, partial byte: its bits and their count.
    head_tail: (u64, u32),
    /// Per literal/length symbol: the code bit-reversed (as deflate sends
    /// it, least significant bit first) in the low 16 bits, its length above.
    sym: [u32; 286],
    /// Per pair of literals `a | b << 8`: their two codes in sequence in
    /// the low 24 bits, their lengths' sum above (so a word is four loads).
    pairs: Box<[u32; 1 << 16]>,
    /// The code of distance 1 (symbol 0), likewise.
    dist1: u32,
    /// Per run of 1..=258 zeros: its symbols' bits (a literal zero, then a
    /// match of distance 1 or literal zeros) and their count.
    runs: Box<[(u64, u32); 259]>,
}

/// The longest run of zeros [`Code::write_row`] writes without a branch. A
/// run of up to 5 is literal zeros (shorter than a match's symbols, as
/// `fdeflate` writes it); 4 keeps a word's first write below 64 bits: 7
/// bits pending, 4 zeros' (2 bits each) and 4 literals' of at most 12 bits.
const SHORT_RUN: u32 = 4;

impl Code {
    /// `fdeflate`'s code, read once; `None` if its header is not the kind
    /// this writer expects.
    pub(super) fn get() -> Option<&'static Code> {
        static CODE: OnceLock<Option<Code>> = OnceLock::new();
        CODE.get_or_init(Code::from_fdeflate).as_ref()
    }

    fn from_fdeflate() -> Option<Code> {
        let empty = fdeflate::Compressor::new(Vec::new()).ok()?.finish().ok()?;
        let mut bits = BitReader { bytes: empty.get(2..)?, pos: 0 };
        let (lit, dist) = read_dynamic_header(&mut bits)?;
        if lit.len() != 286 || dist.first().copied().unwrap_or(0) == 0 {
            return None;
        }
        let sym_codes = canonical_codes(&lit)?;
        let dist_codes = canonical_codes(&dist)?;
        let mut sym = [0u32; 286];
        for (s, (&c, &l)) in sym.iter_mut().zip(sym_codes.iter().zip(&lit)) {
            *s = c as u32 | (l as u32) << 16;
        }
        // Every literal and the symbols runs use must have a code; the zero
        // byte's code must be zero bits, and a word's first write (bits
        // pending, a short run's zeros, four literals) fit 64 bits.
        let longest = lit[..256].iter().copied().max().unwrap_or(0) as u32;
        if lit[..=256].contains(&0)
            || lit[285] == 0
            || sym_codes[0] != 0
            || 7 + SHORT_RUN * lit[0] as u32 + 4 * longest >= 64
        {
            return None;
        }
        // A run of `k`: a zero, then `k − 1` as a match when more than 4.
        let mut runs: Box<[(u64, u32); 259]> = vec![(0u64, 0u32); 259].try_into().ok()?;
        let code = |e: u32| ((e & 0xFFFF) as u64, e >> 16);
        for (k, entry) in runs.iter_mut().enumerate().skip(1) {
            let rest = k - 1;
            let mut parts = vec![code(sym[0])];
            if rest > 4 {
                let i = LENGTH_BASE.partition_point(|&b| b as usize <= rest) - 1;
                if lit[257 + i] == 0 {
                    return None;
                }
                parts.extend([
                    code(sym[257 + i]),
                    ((rest - LENGTH_BASE[i] as usize) as u64, LENGTH_EXTRA[i] as u32),
                ]);
                parts.push(code(dist_codes[0] as u32 | (dist[0] as u32) << 16));
            } else {
                parts.extend(std::iter::repeat_n(code(sym[0]), rest));
            }
            *entry = parts.iter().fold((0, 0), |(bits, len), &(b, l)| (bits | b << len, len + l));
        }
        let mut pairs: Box<[u32; 1 << 16]> = vec![0u32; 1 << 16].try_into().ok()?;
        for (k, p) in pairs.iter_mut().enumerate() {
            let (a, b) = (sym[k & 0xFF], sym[k >> 8]);
            let len_a = a >> 16;
            *p = ((a & 0xFFFF) | (b & 0xFFFF) << len_a) | (len_a + (b >> 16)) << 24;
        }
        let head_bits = 16 + bits.pos;
        let head = empty[..head_bits / 8].to_vec();
        let tail_len = (head_bits % 8) as u32;
        let tail = (empty[head_bits / 8] as u64) & ((1 << tail_len) - 1);
        Some(Code {
            head,
            head_tail: (tail, tail_len),
            sym,
            pairs,
            dist1: dist_codes[0] as u32 | (dist[0] as u32) << 16,
            runs,
        })
    }

    /// A zlib stream onto the end of `out`: its header now, then
    /// [`Stream::row`] for each row and [`Stream::finish`].
    pub(super) fn stream(&self, out: &mut Vec<u8>) -> Stream<'_> {
        out.extend_from_slice(&self.head);
        Stream {
            code: self,
            adler: simd_adler32::Adler32::new(),
            pos: out.len(),
            acc: self.head_tail.0,
            n: self.head_tail.1,
            bmi2: crate::simd::Bmi2::detect(),
        }
    }

    /// [`Code::write_row`] compiled with BMI2 (shifts by a register without
    /// the `cl` register) and LZCNT: the bit writer's shifts and a word's
    /// zero bytes count (docs/bench.md).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "bmi1,bmi2,lzcnt")]
    fn write_row_bmi2(&self, row: &[u8], w: &mut BitWriter<'_>) {
        self.write_row(row, w)
    }

    /// One row's symbols, by `fdeflate`'s run logic: a run opens at a
    /// word's high zero bytes, takes in words of zeros, and closes at the
    /// low zero bytes of the next word (or the row's last whole word); every
    /// other byte is a literal. A run of 5 or fewer is literal zeros, whose
    /// code is all zero bits: so a word that closes a run of up to
    /// [`SHORT_RUN`] is the run's zero bits before the word, then the
    /// word's eight literals less its high zero bytes' bits (which become
    /// the next run). That is the common word, and it takes no branch.
    #[inline(always)]
    fn write_row(&self, row: &[u8], w: &mut BitWriter<'_>) {
        let len0 = self.sym[0] >> 16;
        let mut run = 0u32;
        let mut words = row.chunks_exact(8);
        for word in &mut words {
            let word: &[u8; 8] = word.try_into().expect("8 bytes");
            let x = u64::from_le_bytes(*word);
            if x == 0 {
                run += 8;
                continue;
            }
            let high = x.leading_zeros() / 8;
            let low = if run > 0 { x.trailing_zeros() / 8 } else { 0 };
            let p = [0, 16, 32, 48].map(|s| self.pairs[((x >> s) & 0xFFFF) as usize]);
            let (c, l) = (p.map(|p| (p & 0xFF_FFFF) as u64), p.map(|p| p >> 24));
            let (lo, hi) = (c[0] | c[1] << l[0], c[2] | c[3] << l[2]);
            // The high zeros' bits come off the top half, then (when there
            // are more than 4) off the low half.
            let cut = high * len0;
            let (lo_len, hi_len) = (l[0] + l[1], l[2] + l[3]);
            let (lo_len, hi_len) = (lo_len - cut.saturating_sub(hi_len), hi_len.saturating_sub(cut));
            if run + low <= SHORT_RUN {
                w.skip(run * len0);
                w.put(lo, lo_len);
                w.put(hi, hi_len);
            } else {
                // The run, then the word without its low zeros (all in the
                // low half, or the whole low half and some of the high).
                self.run(run + low, w);
                let drop = low * len0;
                if low < 4 {
                    w.put(lo >> drop, lo_len - drop);
                    w.put(hi, hi_len);
                } else {
                    let drop = drop - lo_len;
                    w.put(hi >> drop, hi_len - drop);
                }
            }
            run = high;
        }
        if run > 0 {
            self.run(run, w);
        }
        self.literals(words.remainder(), w);
    }

    #[inline(always)]
    fn literals(&self, bytes: &[u8], w: &mut BitWriter<'_>) {
        for &b in bytes {
            w.put_code(self.sym[b as usize]);
        }
    }

    /// `run` zero bytes: a literal zero, then the rest as matches of
    /// distance 1 (258 at a time), or as literal zeros when 4 or fewer.
    fn run(&self, run: u32, w: &mut BitWriter<'_>) {
        let mut rest = run - 1;
        if rest >= 258 {
            w.put_code(self.sym[0]);
            while rest >= 258 {
                w.put_code(self.sym[285]);
                w.put_code(self.dist1);
                rest -= 258;
            }
            // The rest as a run of `rest + 1` without its first zero (whose
            // code is zero bits, at the bottom).
            let (bits, len) = self.runs[rest as usize + 1];
            let len0 = self.sym[0] >> 16;
            w.put(bits >> len0, len - len0);
        } else {
            let (bits, len) = self.runs[run as usize];
            w.put(bits, len);
        }
    }
}

/// A zlib stream being written by [`Code::stream`] onto a vector whose
/// length runs ahead of what is written (zeros, room for the worst case).
pub(super) struct Stream<'c> {
    code: &'c Code,
    adler: simd_adler32::Adler32,
    /// Where the next whole byte goes.
    pos: usize,
    acc: u64,
    n: u32,
    /// Rows by [`Code::write_row_bmi2`], when the CPU has BMI2.
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    bmi2: Option<crate::simd::Bmi2>,
}

impl Stream<'_> {
    /// One PNG row (filter byte first), encoded as `fdeflate` encodes one
    /// `write_data` call: in 8-byte words from its start, zero bytes
    /// gathered into runs within the row.
    pub(super) fn row(&mut self, row: &[u8], out: &mut Vec<u8>) {
        self.adler.write(row);
        // At most 12 bits a byte, and a word of slack for the last store.
        let room = self.pos + row.len() * 2 + 64;
        if out.len() < room {
            out.resize(room, 0);
        }
        let mut w = BitWriter { buf: &mut out[..], pos: self.pos, acc: self.acc, n: self.n };
        #[cfg(target_arch = "x86_64")]
        if self.bmi2.is_some() {
            // SAFETY: the `Bmi2` token proves the CPU has BMI1, BMI2 and LZCNT.
            #[allow(unsafe_code)]
            unsafe {
                self.code.write_row_bmi2(row, &mut w)
            };
            (self.pos, self.acc, self.n) = (w.pos, w.acc, w.n);
            return;
        }
        self.code.write_row(row, &mut w);
        (self.pos, self.acc, self.n) = (w.pos, w.acc, w.n);
    }

    /// The end of block, padding and checksum; `out` ends with the stream.
    pub(super) fn finish(self, out: &mut Vec<u8>) {
        let room = self.pos + 64;
        if out.len() < room {
            out.resize(room, 0);
        }
        let mut w = BitWriter { buf: &mut out[..], pos: self.pos, acc: self.acc, n: self.n };
        w.put_code(self.code.sym[256]);
        let end = w.finish();
        out.truncate(end);
        out.extend_from_slice(&self.adler.finish().to_be_bytes());
    }
}

/// Match length bases of length symbols 257..=285 (RFC 1951 §3.2.5).
const LENGTH_BASE: [u16; 29] = [
    3, 4, 5, 6, 7, 8, 9, 10, 11, 13, 15, 17, 19, 23, 27, 31, 35, 43, 51, 59, 67, 83, 99, 115, 131, 163, 195,
    227, 258,
];
/// Their extra bits.
const LENGTH_EXTRA: [u8; 29] =
    [0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0];

/// Deflate's bits, least significant first, into a buffer with room for
/// the worst case: each write stores a whole word and advances by the
/// bytes completed, so no write tests whether to flush.
struct BitWriter<'a> {
    buf: &'a mut [u8],
    pos: usize,
    acc: u64,
    /// Bits in `acc` not yet past `pos`: always < 8 between writes.
    n: u32,
}

impl BitWriter<'_> {
    /// Appends the low `len` bits of `bits` (nothing above them but zeros;
    /// `len` plus the bits pending below 64).
    #[inline(always)]
    fn put(&mut self, bits: u64, len: u32) {
        self.acc |= bits << self.n;
        self.n += len;
        debug_assert!(self.n < 64);
        self.buf[self.pos..self.pos + 8].copy_from_slice(&self.acc.to_le_bytes());
        let done = self.n / 8;
        self.pos += done as usize;
        // Fewer than 64 bits, so fewer than 8 bytes done: the shift is < 64.
        self.acc >>= done * 8;
        self.n &= 7;
    }

    /// Appends `len` zero bits, as long as the next write fits (see [`put`](Self::put)).
    #[inline(always)]
    fn skip(&mut self, len: u32) {
        self.n += len;
    }

    /// A table entry: code in the low 16 bits, length above.
    #[inline(always)]
    fn put_code(&mut self, e: u32) {
        self.put((e & 0xFFFF) as u64, e >> 16);
    }

    /// Pads to a byte boundary; the bytes written.
    fn finish(mut self) -> usize {
        if self.n > 0 {
            self.put(0, 8 - self.n);
        }
        self.pos
    }
}

/// Deflate's bits, least significant first.
struct BitReader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl BitReader<'_> {
    fn bits(&mut self, n: usize) -> Option<u32> {
        let mut v = 0;
        for i in 0..n {
            let byte = *self.bytes.get((self.pos + i) / 8)?;
            v |= (((byte >> ((self.pos + i) % 8)) & 1) as u32) << i;
        }
        self.pos += n;
        Some(v)
    }
}

/// The code lengths of a final dynamic block's header (literal/length,
/// distance), read up to its first data symbol (RFC 1951 §3.2.7).
fn read_dynamic_header(r: &mut BitReader<'_>) -> Option<(Vec<u8>, Vec<u8>)> {
    const ORDER: [usize; 19] = [16, 17, 18, 0, 8, 7, 9, 6, 10, 5, 11, 4, 12, 3, 13, 2, 14, 1, 15];
    if r.bits(1)? != 1 || r.bits(2)? != 2 {
        return None;
    }
    let (hlit, hdist, hclen) = (r.bits(5)? as usize + 257, r.bits(5)? as usize + 1, r.bits(4)? as usize + 4);
    let mut cl = [0u8; 19];
    for &k in &ORDER[..hclen] {
        cl[k] = r.bits(3)? as u8;
    }
    let cl_codes = canonical_codes(&cl)?;
    let mut lengths = Vec::with_capacity(hlit + hdist);
    while lengths.len() < hlit + hdist {
        // Canonical codes are read most significant bit first, one bit a time.
        let (mut code, mut len) = (0u32, 0u8);
        let sym = loop {
            code = code << 1 | r.bits(1)?;
            len += 1;
            if len > 7 {
                return None;
            }
            let reversed = reverse(code, len);
            if let Some(s) = (0..19).find(|&s| cl[s] == len && cl_codes[s] as u32 == reversed) {
                break s;
            }
        };
        let (value, count) = match sym {
            0..=15 => (sym as u8, 1),
            16 => (*lengths.last()?, 3 + r.bits(2)? as usize),
            17 => (0, 3 + r.bits(3)? as usize),
            _ => (0, 11 + r.bits(7)? as usize),
        };
        lengths.extend(std::iter::repeat_n(value, count));
    }
    if lengths.len() != hlit + hdist {
        return None;
    }
    let dist = lengths.split_off(hlit);
    Some((lengths, dist))
}

/// Canonical Huffman codes of `lengths` (RFC 1951 §3.2.2), bit-reversed for
/// least-significant-first writing; `None` for an over-full code.
fn canonical_codes(lengths: &[u8]) -> Option<Vec<u16>> {
    let mut count = [0u32; 16];
    for &l in lengths {
        *count.get_mut(l as usize)? += 1;
    }
    count[0] = 0;
    let mut next = [0u32; 16];
    let mut code = 0u32;
    for bits in 1..16 {
        code = (code + count[bits - 1]) << 1;
        next[bits] = code;
        if code + count[bits] > 1 << bits {
            return None;
        }
    }
    Some(
        lengths
            .iter()
            .map(|&l| {
                if l == 0 {
                    return 0;
                }
                let c = next[l as usize];
                next[l as usize] += 1;
                reverse(c, l) as u16
            })
            .collect(),
    )
}

/// The low `len` bits of `code` in reverse order.
fn reverse(code: u32, len: u8) -> u32 {
    code.reverse_bits() >> (32 - len as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// fdeflate's own stream of `rows`, one `write_data` a row.
    fn fdeflate_of(rows: &[Vec<u8>]) -> Vec<u8> {
        let mut c = fdeflate::Compressor::new(Vec::new()).unwrap();
        for r in rows {
            c.write_data(r).unwrap();
        }
        c.finish().unwrap()
    }

    #[test]
    fn the_same_bytes_as_fdeflate_for_runs_of_every_length_and_place() {
        let code = Code::get().expect("fdeflate's header reads");
        let mut next = crate::testing::xorshift(0x9e37_79b9_7f4a_7c15);
        // Rows of every length 0..40 and some long ones, with zero runs of
        // 1 to 700 bytes at random places (across words, at row ends), and
        // every byte value.
        let mut rows: Vec<Vec<u8>> = (0..40).map(|n| (0..n).map(|_| next() as u8 | 1).collect()).collect();
        rows.push((0..=255u8).collect());
        for _ in 0..300 {
            let n = (next() % 2000) as usize;
            let mut row: Vec<u8> = (0..n).map(|_| ((next() % 7) as u8).wrapping_mul(next() as u8)).collect();
            for _ in 0..(next() % 4) {
                let (at, len) = ((next() as usize) % (n + 1), (next() % 700) as usize);
                for b in row.iter_mut().skip(at).take(len) {
                    *b = 0;
                }
            }
            rows.push(row);
        }
        rows.push(vec![0; 5000]);
        // With BMI2 (on a CPU that has it) and without.
        for bmi2 in [true, false] {
            let mut ours = vec![9; 3];
            let mut stream = code.stream(&mut ours);
            if !bmi2 {
                stream.bmi2 = None;
            }
            for r in &rows {
                stream.row(r, &mut ours);
            }
            stream.finish(&mut ours);
            assert_eq!(ours[..3], [9; 3], "appended after what was there");
            assert_eq!(ours[3..], fdeflate_of(&rows)[..], "bmi2 {bmi2}");
        }
        let mut ours = Vec::new();
        let mut stream = code.stream(&mut ours);
        for r in &rows {
            stream.row(r, &mut ours);
        }
        stream.finish(&mut ours);
        // And it inflates back.
        let want = rows.concat();
        let mut back = vec![0u8; want.len()];
        let n = libdeflater::Decompressor::new().zlib_decompress(&ours, &mut back).expect("inflates");
        assert_eq!((n, back), (want.len(), want));
    }

    #[test]
    fn an_empty_stream_is_fdeflates() {
        let mut ours = Vec::new();
        Code::get().unwrap().stream(&mut ours).finish(&mut ours);
        assert_eq!(ours, fdeflate_of(&[]));
    }
}
