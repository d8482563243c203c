//! ZIP/ZIPS and RLE blocks (OpenEXR's `ImfZip`, `ImfRle`): the bytes are
//! split into two halves (every even byte, then every odd one) and
//! delta-coded, then deflated (ZIP) or run-length coded (RLE). Decoding
//! inflates with libdeflate (what OpenEXR itself uses since 3.2) and undoes
//! the predictor with a vectorised prefix sum; the halves are left apart
//! (byte k of the first and of the second make sample word k).

type Result<T> = std::result::Result<T, &'static str>;

/// Working memory of a block, reused from block to block.
pub(crate) struct ZipScratch {
    inflater: libdeflater::Decompressor,
    bytes: Vec<u8>,
}

impl Default for ZipScratch {
    fn default() -> Self {
        ZipScratch { inflater: libdeflater::Decompressor::new(), bytes: Vec::new() }
    }
}

/// Decodes a ZIP block (a zlib stream) of `expected` bytes: the two
/// halves, one after the other.
pub(crate) fn decompress_zip<'a>(input: &[u8], expected: usize, s: &'a mut ZipScratch) -> Result<&'a [u8]> {
    // Every byte is written by a successful inflate.
    s.bytes.resize(expected, 0);
    let n =
        s.inflater.zlib_decompress(input, &mut s.bytes[..expected]).map_err(|_| "zlib stream malformed")?;
    if n != expected {
        return Err("zlib stream of the wrong size");
    }
    unpredict(&mut s.bytes[..expected]);
    Ok(&s.bytes[..expected])
}

/// Decodes an RLE block of `expected` bytes, the halves one after the
/// other (a negative count byte: that many literal bytes follow; else the
/// next byte, count + 1 times).
pub(crate) fn decompress_rle<'a>(input: &[u8], expected: usize, s: &'a mut ZipScratch) -> Result<&'a [u8]> {
    let b = &mut s.bytes;
    b.clear();
    let mut at = 0;
    while at < input.len() {
        let count = input[at] as i8;
        at += 1;
        if count < 0 {
            let n = -(count as isize) as usize;
            b.extend_from_slice(input.get(at..at + n).ok_or("run cut short")?);
            at += n;
        } else {
            let v = *input.get(at).ok_or("run cut short")?;
            b.resize(b.len() + count as usize + 1, v);
            at += 1;
        }
        if b.len() > expected {
            return Err("too much data");
        }
    }
    if b.len() != expected {
        return Err("not enough data");
    }
    unpredict(b);
    Ok(b)
}

/// Undoes the predictor: `t[i] = t[i − 1] + t[i] − 128` (mod 256), a
/// prefix sum of `t[0], t[1] − 128, t[2] − 128, …`.
pub(crate) fn unpredict(t: &mut [u8]) {
    if t.len() < 2 {
        return;
    }
    #[cfg(target_arch = "x86_64")]
    {
        unpredict_sse2(t);
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        unpredict_scalar(t, 1);
    }
}

/// The predictor undone from byte `from` on (`t[from − 1]` already final).
fn unpredict_scalar(t: &mut [u8], from: usize) {
    let mut p = t[from - 1];
    for v in &mut t[from..] {
        p = p.wrapping_add(*v).wrapping_sub(128);
        *v = p;
    }
}

/// [`unpredict`] 16 bytes at a time: each block's bytes minus 128 are
/// summed in four shift-and-add steps, then the block before's last byte
/// is added to all of them.
#[cfg(target_arch = "x86_64")]
fn unpredict_sse2(t: &mut [u8]) {
    use std::arch::x86_64::*;
    let blocks = (t.len() - 1) / 16;
    // SAFETY: SSE2 is part of x86-64. Every load and store below is of the
    // 16 bytes at 1 + 16k, k < blocks, which lie inside `t`
    // (1 + 16 · blocks ≤ t.len()); the pointer is derived from `t`'s own.
    #[allow(unsafe_code)]
    unsafe {
        let bias = _mm_set1_epi8(-128i8);
        let mut carry = _mm_set1_epi8(t[0] as i8);
        let base = t.as_mut_ptr().add(1);
        for k in 0..blocks {
            let at = base.add(16 * k) as *mut __m128i;
            let mut x = _mm_add_epi8(_mm_loadu_si128(at), bias);
            x = _mm_add_epi8(x, _mm_slli_si128(x, 1));
            x = _mm_add_epi8(x, _mm_slli_si128(x, 2));
            x = _mm_add_epi8(x, _mm_slli_si128(x, 4));
            x = _mm_add_epi8(x, _mm_slli_si128(x, 8));
            x = _mm_add_epi8(x, carry);
            _mm_storeu_si128(at, x);
            // The last byte, broadcast, carries into the next block.
            let hi = _mm_unpackhi_epi8(x, x);
            let hi = _mm_unpackhi_epi16(hi, hi);
            carry = _mm_shuffle_epi32(hi, 0xff);
        }
    }
    unpredict_scalar(t, 1 + 16 * blocks);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_vectorised_predictor_is_the_scalar_one() {
        for n in [0usize, 1, 2, 16, 17, 18, 33, 1000, 4097] {
            let data: Vec<u8> = (0..n).map(|i| (i * 7919 % 251) as u8).collect();
            let mut fast = data.clone();
            unpredict(&mut fast);
            let mut slow = data.clone();
            if n >= 2 {
                unpredict_scalar(&mut slow, 1);
            }
            assert_eq!(fast, slow, "{n} bytes");
        }
    }
}
