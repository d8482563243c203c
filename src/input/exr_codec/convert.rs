//! Half samples to f32, eight at a time with F16C where the CPU has it
//! (exact: every half is an f32), else through a table.

/// Every half value as f32 (256 KB, built once): exact, and faster than
/// converting in software where the CPU's F16C is not enabled.
pub(crate) fn half_table() -> &'static [f32] {
    static TABLE: std::sync::OnceLock<Vec<f32>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| (0..=u16::MAX).map(|b| exr::prelude::f16::from_bits(b).to_f32()).collect())
}

/// `dst[i]` = the half `src[i]`.
pub(crate) fn words_to_f32(src: &[u16], dst: &mut [f32], table: &[f32]) {
    #[cfg(target_arch = "x86_64")]
    if crate::simd::F16c::detect().is_some() {
        // SAFETY: the token proves the CPU has F16C and AVX.
        #[allow(unsafe_code)]
        unsafe {
            words_f16c(src, dst)
        };
        return;
    }
    for (d, &w) in dst.iter_mut().zip(src) {
        *d = table[w as usize];
    }
}

/// `dst[i]` = the half whose low byte is `lo[i]` and high byte `hi[i]`
/// (a ZIP or RLE block before its bytes are interleaved).
pub(crate) fn split_to_f32(lo: &[u8], hi: &[u8], dst: &mut [f32], table: &[f32]) {
    #[cfg(target_arch = "x86_64")]
    if crate::simd::F16c::detect().is_some() {
        // SAFETY: the token proves the CPU has F16C and AVX.
        #[allow(unsafe_code)]
        unsafe {
            split_f16c(lo, hi, dst)
        };
        return;
    }
    for ((d, &l), &h) in dst.iter_mut().zip(lo).zip(hi) {
        *d = table[l as usize | (h as usize) << 8];
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "f16c,avx")]
#[allow(unsafe_code)]
unsafe fn words_f16c(src: &[u16], dst: &mut [f32]) {
    use std::arch::x86_64::*;
    let n = src.len().min(dst.len());
    let whole = n / 8 * 8;
    for k in (0..whole).step_by(8) {
        // SAFETY: k + 8 ≤ n, within both slices.
        let h = unsafe { _mm_loadu_si128(src.as_ptr().add(k) as *const __m128i) };
        unsafe { _mm256_storeu_ps(dst.as_mut_ptr().add(k), _mm256_cvtph_ps(h)) };
    }
    for k in whole..n {
        let h = _mm_cvtsi32_si128(src[k] as i32);
        dst[k] = _mm_cvtss_f32(_mm_cvtph_ps(h));
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "f16c,avx")]
#[allow(unsafe_code)]
unsafe fn split_f16c(lo: &[u8], hi: &[u8], dst: &mut [f32]) {
    use std::arch::x86_64::*;
    let n = lo.len().min(hi.len()).min(dst.len());
    let whole = n / 8 * 8;
    for k in (0..whole).step_by(8) {
        // SAFETY: k + 8 ≤ n: the 8-byte loads and 8-float store are within
        // `lo`, `hi` and `dst`.
        let (l, h) = unsafe {
            (
                _mm_loadl_epi64(lo.as_ptr().add(k) as *const __m128i),
                _mm_loadl_epi64(hi.as_ptr().add(k) as *const __m128i),
            )
        };
        let words = _mm_unpacklo_epi8(l, h);
        unsafe { _mm256_storeu_ps(dst.as_mut_ptr().add(k), _mm256_cvtph_ps(words)) };
    }
    for k in whole..n {
        let h = _mm_cvtsi32_si128((lo[k] as u16 | (hi[k] as u16) << 8) as i32);
        dst[k] = _mm_cvtss_f32(_mm_cvtph_ps(h));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_half_converts_as_the_table_does() {
        let table: Vec<f32> = (0..=u16::MAX).map(|b| exr::prelude::f16::from_bits(b).to_f32()).collect();
        let words: Vec<u16> = (0..=u16::MAX).collect();
        let mut a = vec![0.0f32; words.len()];
        words_to_f32(&words, &mut a, &table);
        let (lo, hi): (Vec<u8>, Vec<u8>) = words.iter().map(|w| (*w as u8, (*w >> 8) as u8)).unzip();
        let mut b = vec![0.0f32; words.len()];
        split_to_f32(&lo, &hi, &mut b, &table);
        for (i, t) in table.iter().enumerate() {
            // NaNs compare by bits: a payload must survive.
            assert_eq!(a[i].to_bits(), t.to_bits(), "{i:#06x}");
            assert_eq!(b[i].to_bits(), t.to_bits(), "{i:#06x}");
        }
        // A tail shorter than a vector.
        let mut c = vec![0.0f32; 5];
        words_to_f32(&words[1000..1005], &mut c, &table);
        assert_eq!(c, table[1000..1005]);
    }
}
