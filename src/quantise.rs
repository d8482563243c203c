//! Quantisation: display-linear RGB to sRGB-encoded integer codes (8 or 16
//! bits), exact to the curve by table (the render stage's last step and the
//! PNG encoder's input). A leaf module: rendering and output both use it.

use crate::colour::display::{PngColour, Transfer};
use crate::colour::srgb_oetf;
use serde::{Deserialize, Serialize};

/// Display-linear RGB of one frame, interleaved, in the display's primaries
/// and gamut: 1.0 = the display's peak for sRGB and Display P3; for
/// Rec.2100 PQ light over 10,000 cd/m², for HLG scene light (what the
/// display's transfer function encodes).
#[derive(Debug, Clone)]
pub struct DisplayImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `R, G, B` per pixel.
    pub rgb: Vec<f32>,
    /// The display the image is for.
    pub colour: PngColour,
}

/// PNG sample depth.
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum BitDepth {
    /// 8 bits per channel.
    #[default]
    #[cfg_attr(feature = "cli", value(name = "8"))]
    Eight,
    /// 16 bits per channel.
    #[cfg_attr(feature = "cli", value(name = "16"))]
    Sixteen,
}

/// Exact sRGB quantisation by table: code `k` is chosen when `v` lies in
/// `[eotf((k − ½)/max), eotf((k + ½)/max))`, which is what rounding the exact
/// curve gives, without a `powf`. A first guess comes from a table indexed by
/// the float's bits (the code at the lower end of the bit bucket), and is
/// raised past every edge that is ≤ `v` in a fixed number of branch-free
/// steps (the most edges any bucket holds: one at 8 bits). The first edge is
/// stored beside the guess, so at 8 bits a sample costs one load and one
/// compare (no load that waits on another).
struct Quantiser {
    /// Display-linear lower edge of each code above 0, as the smallest `f32`
    /// at or above the exact (f64) edge, so `v ≥ edge` compares exactly; then
    /// NaN above the top code, which no sample passes (+∞ would let +∞ through).
    edges: Vec<f32>,
    /// Bits of the smallest float the guess table covers.
    base: u32,
    shift: u32,
    /// Per bucket from `base` up to 1.0 (a whole table: over every
    /// non-negative float): the code at its lower end and that code's upper
    /// edge (`edges[code]`).
    guess: Vec<Bucket>,
    /// The most edges inside one bucket.
    steps: usize,
}

/// A guess-table entry of [`Quantiser`]: a bucket's first edge and the
/// code below it, side by side so one 8-byte load reads both.
#[derive(Debug, Clone, Copy)]
#[repr(C)]
struct Bucket {
    edge: f32,
    code: u32,
}

impl Quantiser {
    /// A quantiser to `max_code` with buckets of `2^shift` float steps from
    /// the first edge's bucket up to 1.0, or (`whole`) from 0 over every
    /// non-negative float up to +∞ and beyond.
    fn new(max_code: u32, shift: u32, whole: bool, eotf: fn(f64) -> f64) -> Quantiser {
        let mut edges: Vec<f32> = (1..=max_code)
            .map(|k| {
                let e = eotf((k as f64 - 0.5) / max_code as f64);
                let f = e as f32;
                if (f as f64) < e {
                    f32::from_bits(f.to_bits() + 1) // the next float up (e > 0)
                } else {
                    f
                }
            })
            .collect();
        let count = |v: f32| edges.partition_point(|&e| e <= v) as u16;
        let (base, n) = if whole {
            (0, (1usize << 31) >> shift)
        } else {
            let base = edges[0].to_bits() & !((1u32 << shift) - 1);
            (base, ((1.0f32.to_bits() - base) >> shift) as usize + 1)
        };
        // A bucket's lower end; the NaN buckets of a whole table (never
        // indexed: NaN goes to bucket 0) count as +∞.
        let lower = |k: usize| f32::from_bits((base + ((k as u32) << shift)).min(f32::INFINITY.to_bits()));
        let guess: Vec<u16> = (0..n).map(|k| count(lower(k))).collect();
        let steps = guess.windows(2).map(|g| (g[1] - g[0]) as usize).max().unwrap_or(0).max(1);
        edges.push(f32::NAN);
        let guess = guess.into_iter().map(|c| Bucket { edge: edges[c as usize], code: c as u32 }).collect();
        Quantiser { edges, base, shift, guess, steps }
    }

    /// The 8-bit guess table as a fixed-size array (see [`code8`]).
    fn buckets8(&self) -> &[Bucket; Q8_BUCKETS] {
        self.guess[..].try_into().expect("the 8-bit table has Q8_BUCKETS buckets")
    }

    #[inline]
    fn code(&self, v: f32) -> u32 {
        // NaN and v ≤ 0 go to bucket 0, whose guess is 0 and first edge above
        // them; v ≥ 1 to the last bucket, whose guess is the top code.
        let bits = if v > 0.0 { v.to_bits().min(1.0f32.to_bits()) } else { 0 };
        let b = self.guess[(bits.saturating_sub(self.base) >> self.shift) as usize];
        let mut c = (b.code + (b.edge <= v) as u32) as usize;
        for _ in 1..self.steps {
            c += (self.edges[c] <= v) as usize;
        }
        c as u32
    }
}

/// Buckets of the 8-bit table: every non-negative float's bits shifted by
/// 15 (512 KiB, of which images touch the 26 KiB from 1.5e-4 to 1.0).
const Q8_BUCKETS: usize = 1 << 16;

/// [`Quantiser::code`] at 8 bits, where a bucket holds at most one edge: the
/// bucket is the float's bits shifted (no clamp, no offset, no bounds check),
/// then one compare.
#[inline(always)]
fn code8(buckets: &[Bucket; Q8_BUCKETS], v: f32) -> u32 {
    // NaN and v ≤ 0 are +0: bucket 0, whose first edge is above it; v ≥ 1
    // takes a bucket whose code is 255.
    code8_clean(buckets, if v > 0.0 { v } else { 0.0 })
}

/// [`code8`] of a sample known to be +0 or positive (never NaN or
/// negative): no select to bucket 0 (which a vectorised loop upstream did,
/// four samples at a time). Another sample gets some code, not a panic.
/// The edge is compared as bits: non-negative floats order as their bits do
/// (the top bucket's NaN edge lies above every one, as its float compare
/// is false), and staying in the integer unit is faster (docs/bench.md).
#[inline(always)]
fn code8_clean(buckets: &[Bucket; Q8_BUCKETS], v: f32) -> u32 {
    let bits = v.to_bits();
    let b = buckets[((bits >> 15) & 0xFFFF) as usize];
    b.code + (bits >= b.edge.to_bits()) as u32
}

/// Planar 8-bit rows `R`, `G`, `B` to interleaved codes by `code`.
#[inline(always)]
fn planar8([r, g, b]: [&[f32]; 3], out: &mut [u8], code: impl Fn(f32) -> u32) {
    for (o, ((&r, &g), &b)) in out.chunks_exact_mut(3).zip(r.iter().zip(g).zip(b)) {
        o.copy_from_slice(&[code(r) as u8, code(g) as u8, code(b) as u8]);
    }
}

fn quantiser(bits: BitDepth) -> &'static Quantiser {
    quantiser_for(Transfer::Srgb, bits)
}

/// The quantiser of a transfer function at a depth, made once.
fn quantiser_for(transfer: Transfer, bits: BitDepth) -> &'static Quantiser {
    use std::sync::OnceLock;
    static TABLES: [OnceLock<Quantiser>; 6] = [const { OnceLock::new() }; 6];
    let eotf: fn(f64) -> f64 = match transfer {
        Transfer::Srgb => crate::colour::srgb_eotf,
        Transfer::Pq => crate::colour::display::pq_decode,
        Transfer::Hlg => crate::colour::display::hlg_inverse_oetf,
    };
    let t = match transfer {
        Transfer::Srgb => 0,
        Transfer::Pq => 2,
        Transfer::Hlg => 4,
    };
    match bits {
        BitDepth::Eight => {
            TABLES[t].get_or_init(|| Quantiser::new(255, 15, transfer == Transfer::Srgb, eotf))
        }
        BitDepth::Sixteen => TABLES[t + 1].get_or_init(|| Quantiser::new(65535, 11, false, eotf)),
    }
}

/// The exact sRGB code of one display-linear sample (reference for the table).
pub fn srgb_code_exact(v: f32, max_code: u32) -> u32 {
    (srgb_oetf(v as f64) * max_code as f64).round() as u32
}

impl BitDepth {
    /// Bytes per sample.
    pub fn bytes(self) -> usize {
        match self {
            BitDepth::Eight => 1,
            BitDepth::Sixteen => 2,
        }
    }
}

/// Quantised sRGB samples of one frame, as PNG stores them (RGB or RGBA,
/// row-major, 16-bit big-endian).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Codes {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Sample depth.
    pub bit_depth: BitDepth,
    /// `width × height × channels` samples of `bit_depth`.
    pub data: Vec<u8>,
    /// 3 (RGB) or 4 (RGB and straight alpha).
    pub channels: usize,
    /// The display the codes are for (which chunks the PNG carries).
    pub colour: PngColour,
    /// Pixels that gamut mapping moved when the codes were rendered.
    pub gamut_mapped_px: u64,
}

impl Codes {
    /// RGB codes with a straight (not premultiplied) alpha channel added:
    /// `round(α · max code)` for each pixel's `alpha` in [0, 1] (NaN as 0).
    pub fn with_alpha(self, alpha: &[f32]) -> Codes {
        if self.channels != 3 || alpha.len() != self.width * self.height {
            return self;
        }
        let b = self.bit_depth.bytes();
        let max = match self.bit_depth {
            BitDepth::Eight => 255.0,
            BitDepth::Sixteen => 65535.0,
        };
        let mut data = Vec::with_capacity(self.data.len() / 3 * 4);
        for (px, &a) in self.data.chunks_exact(3 * b).zip(alpha) {
            data.extend_from_slice(px);
            let code = (if a.is_nan() { 0.0 } else { a.clamp(0.0, 1.0) } * max).round() as u16;
            match self.bit_depth {
                BitDepth::Eight => data.push(code as u8),
                BitDepth::Sixteen => data.extend_from_slice(&code.to_be_bytes()),
            }
        }
        Codes { data, channels: 4, ..self }
    }
}

/// sRGB-encodes display-linear samples (1.0 = peak; clipped) into `out`,
/// `bit_depth.bytes()` bytes a sample, exactly as rounding the sRGB curve.
pub fn quantise_into(linear: &[f32], bit_depth: BitDepth, out: &mut [u8]) {
    quantise_into_for(Transfer::Srgb, linear, bit_depth, out)
}

/// [`quantise_into`] by a display's transfer function (8-bit sRGB takes
/// the one-step table).
fn quantise_into_for(transfer: Transfer, linear: &[f32], bit_depth: BitDepth, out: &mut [u8]) {
    let q = quantiser_for(transfer, bit_depth);
    match bit_depth {
        BitDepth::Eight if transfer == Transfer::Srgb => {
            let buckets = q.buckets8();
            out.iter_mut().zip(linear).for_each(|(o, &v)| *o = code8(buckets, v) as u8)
        }
        BitDepth::Eight => out.iter_mut().zip(linear).for_each(|(o, &v)| *o = q.code(v) as u8),
        BitDepth::Sixteen => {
            for (o, &v) in out.chunks_exact_mut(2).zip(linear) {
                o.copy_from_slice(&(q.code(v) as u16).to_be_bytes());
            }
        }
    }
}

/// Planar 16-bit rows `R`, `G`, `B` to interleaved big-endian codes by `q`.
#[inline(always)]
fn planar16([r, g, b]: [&[f32]; 3], out: &mut [u8], q: &Quantiser) {
    for (o, ((&r, &g), &b)) in out.chunks_exact_mut(6).zip(r.iter().zip(g).zip(b)) {
        let [r, g, b] = [q.code(r) as u16, q.code(g) as u16, q.code(b) as u16];
        o[..2].copy_from_slice(&r.to_be_bytes());
        o[2..4].copy_from_slice(&g.to_be_bytes());
        o[4..].copy_from_slice(&b.to_be_bytes());
    }
}

/// [`quantise_into`] from planar rows (`R`, `G`, `B` of equal length), writing
/// interleaved samples.
pub fn quantise_planar_into(rgb: &[Vec<f32>; 3], bit_depth: BitDepth, out: &mut [u8]) {
    let q = quantiser(bit_depth);
    let [r, g, b] = rgb;
    match bit_depth {
        BitDepth::Eight => {
            let buckets = q.buckets8();
            planar8([r, g, b], out, |v| code8(buckets, v))
        }
        BitDepth::Sixteen => planar16([r, g, b], out, q),
    }
}

/// [`quantise_clean_planar_into`] for a display's transfer function.
pub(crate) fn quantise_display_row(
    rgb: &[Vec<f32>; 3],
    transfer: Transfer,
    bit_depth: BitDepth,
    out: &mut [u8],
) {
    if transfer == Transfer::Srgb {
        return quantise_clean_planar_into(rgb, bit_depth, out);
    }
    let q = quantiser_for(transfer, bit_depth);
    let [r, g, b] = rgb;
    match bit_depth {
        BitDepth::Eight => planar8([r, g, b], out, |v| q.code(v)),
        BitDepth::Sixteen => planar16([r, g, b], out, q),
    }
}

/// [`quantise_planar_into`] of samples that are all +0 or positive, none
/// NaN (as the renderer's scaling leaves them): the same codes, with a
/// compare and select less per 8-bit sample. Scalar: one 8-byte table load
/// and one compare a sample (why there is no AVX2 version: docs/bench.md,
/// "Quantising").
pub(crate) fn quantise_clean_planar_into(rgb: &[Vec<f32>; 3], bit_depth: BitDepth, out: &mut [u8]) {
    match bit_depth {
        BitDepth::Eight => {
            let buckets = quantiser(bit_depth).buckets8();
            let [r, g, b] = rgb;
            planar8([r, g, b], out, |v| code8_clean(buckets, v))
        }
        BitDepth::Sixteen => quantise_planar_into(rgb, bit_depth, out),
    }
}

/// Quantises a display image (in parallel) by its display's transfer function.
pub fn quantise(img: &DisplayImage, bit_depth: BitDepth) -> Codes {
    use rayon::prelude::*;
    const CHUNK: usize = 1 << 14;
    let b = bit_depth.bytes();
    let mut data = vec![0u8; img.rgb.len() * b];
    let transfer = img.colour.space.transfer();
    data.par_chunks_mut(CHUNK * b)
        .zip(img.rgb.par_chunks(CHUNK))
        .for_each(|(o, v)| quantise_into_for(transfer, v, bit_depth, o));
    Codes {
        width: img.width,
        height: img.height,
        bit_depth,
        data,
        channels: 3,
        colour: img.colour,
        gamut_mapped_px: 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clean_quantiser_equals_the_full_one_on_clean_samples() {
        // +0, subnormals, every edge's neighbourhood, above 1, +∞.
        let mut v: Vec<f32> = vec![0.0, f32::from_bits(1), 1e-30, 1.0, 1.5, f32::MAX, f32::INFINITY];
        for &e in &quantiser(BitDepth::Eight).edges[..255] {
            v.extend([f32::from_bits(e.to_bits() - 1), e, f32::from_bits(e.to_bits() + 1)]);
        }
        let n = v.len();
        let rgb = [v.clone(), v.iter().rev().cloned().collect(), v.iter().map(|x| x * 0.5).collect()];
        let mut full = vec![0u8; 3 * n];
        quantise_planar_into(&rgb, BitDepth::Eight, &mut full);
        let mut clean = vec![1u8; 3 * n];
        quantise_clean_planar_into(&rgb, BitDepth::Eight, &mut clean);
        assert_eq!(full, clean);
        // Every row length from 0 to 40, and nothing written past the row.
        for len in 0..=40 {
            let short = rgb.clone().map(|mut p| {
                p.truncate(len);
                p
            });
            let mut clean = vec![1u8; 3 * len + 5];
            quantise_clean_planar_into(&short, BitDepth::Eight, &mut clean[..3 * len]);
            assert_eq!(clean[..3 * len], full[..3 * len], "{len} samples");
            assert_eq!(clean[3 * len..], [1; 5], "nothing written past the row");
        }
    }

    #[test]
    fn table_quantiser_equals_the_exact_curve() {
        for (bits, max) in [(BitDepth::Eight, 255), (BitDepth::Sixteen, 65535)] {
            let q = quantiser(bits);
            let mut x = 0u32;
            for i in 0..200_000 {
                let v = (i as f32 / 200_000.0).powi(3) * 1.2;
                let (a, b) = (q.code(v).min(max), srgb_code_exact(v, max));
                if a != b {
                    x += 1;
                }
            }
            // Only samples within float rounding of a code edge may differ.
            assert!(x <= 2, "{x} codes differ at {max}");
        }
        // The bit-indexed guess gives exactly the binary search over the edges.
        for bits in [BitDepth::Eight, BitDepth::Sixteen] {
            let q = quantiser(bits);
            let max = q.edges.len() - 1;
            let exact: Vec<f64> =
                (1..=max).map(|k| crate::colour::srgb_eotf((k as f64 - 0.5) / max as f64)).collect();
            for b in (0..=1.0f32.to_bits() + 5).step_by(89) {
                let v = f32::from_bits(b);
                let want = exact.partition_point(|&e| e <= v as f64) as u32;
                assert_eq!(q.code(v), want, "{v:e} at {bits:?}");
                if bits == BitDepth::Eight {
                    assert_eq!(code8(q.buckets8(), v), want, "{v:e}, one step");
                }
            }
        }
        assert_eq!(quantiser(BitDepth::Eight).steps, 1, "the 8-bit planar path takes one step");
        let b8 = quantiser(BitDepth::Eight).buckets8();
        assert_eq!(
            (code8(b8, f32::NAN), code8(b8, -0.0), code8(b8, 5.0), code8(b8, f32::INFINITY)),
            (0, 0, 255, 255)
        );
        for (bits, max) in [(BitDepth::Eight, 255), (BitDepth::Sixteen, 65535)] {
            let q = quantiser(bits);
            let codes = [f32::NAN, -0.0, -1.0, 5.0, f32::MAX, f32::INFINITY].map(|v| q.code(v));
            assert_eq!(codes, [0, 0, 0, max, max, max], "{bits:?}");
        }
    }
}
