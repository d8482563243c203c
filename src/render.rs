//! Rendering one frame from its plan: acuity blur → veil → colour loss →
//! tone curve (docs/science.md §4 order) → the display's primaries, gamut
//! and transfer, giving display-linear RGB (1.0 = Ldmax) or its codes.
//! A pure function of the frame and its plan, so any frame can be rendered
//! alone and gives the same bytes (docs/architecture.md).

use crate::buffers::{Buffers, Recycler};
use crate::colour::display::{Finish, PngColour};
use crate::config::Quality;
use crate::curve::ToneCurve;
use crate::effects::cells::CellUpsampler;
use crate::effects::{acuity, glare, scotopic};
use crate::grid::{LUM_MAX_CD_M2, LUM_MIN_CD_M2};
use crate::input::Frame;
use crate::plan::FramePlan;
pub use crate::quantise::DisplayImage;
use crate::quantise::{quantise_display_row, BitDepth, Codes};
pub use crate::rows::Rows;
use crate::simd::Avx2;
use std::sync::atomic::{AtomicU64, Ordering};

/// The tone curve as rendering evaluates it: by formula (`exact`) or from a
/// table indexed by the float's bits (`balanced`, `fast`); gives `display value / L`.
enum CurveEval<'a> {
    Exact(&'a ToneCurve),
    Table(BitsTable<'a>),
}

/// `v(L)/L` tabulated at the floats whose low `shift` mantissa bits are zero,
/// from [`LUM_MIN_CD_M2`] to [`LUM_MAX_CD_M2`], and interpolated linearly in
/// `L` inside each bucket (a bucket never crosses a power of two, so the low
/// bits are linear in `L`). No logarithm per pixel: the index is the float's
/// bits shifted. With `shift` 15 a bucket spans 2⁻⁸ of an octave (0.4 % of
/// `L`) and the interpolation error of the curve's piecewise power laws is
/// about 1e-6 relative; above 1e7 cd/m² the formula is used.
struct BitsTable<'a> {
    curve: &'a ToneCurve,
    base: u32,
    shift: u32,
    inv_bucket: f32,
    /// Per bucket: the value at its lower end and the step to the next
    /// bucket's (`b − a`, as the interpolation would compute it), so a pixel
    /// is one 8-byte load.
    buckets: Vec<[f32; 2]>,
}

impl BitsTable<'_> {
    fn new(curve: &ToneCurve, shift: u32) -> BitsTable<'_> {
        let base = (LUM_MIN_CD_M2 as f32).to_bits() & !((1u32 << shift) - 1);
        let top = (LUM_MAX_CD_M2 as f32).to_bits();
        let n = ((top - base) >> shift) as usize + 2;
        let at = |k: usize| f32::from_bits(base + ((k as u32) << shift)) as f64;
        let scale = |lw: f64| curve.display_value(lw) / lw;
        let mut values: Vec<f32> = (0..n).map(|k| scale(at(k)) as f32).collect();
        // The first bucket starts below LUM_MIN_CD_M2, where the curve is 0:
        // its lower end takes the line through the curve at the smallest
        // luminance the table serves and at the bucket's upper end (else
        // the scale there came out up to half what it is).
        let (l0, l1, lmin) = (at(0), at(1), LUM_MIN_CD_M2 as f32 as f64);
        if l0 < lmin {
            let (vm, v1) = (scale(lmin), scale(l1));
            values[0] = (v1 - (v1 - vm) * (l1 - l0) / (l1 - lmin)) as f32;
        }
        let buckets = values.windows(2).map(|ab| [ab[0], ab[1] - ab[0]]).collect();
        BitsTable { curve, base, shift, inv_bucket: 1.0 / (1u32 << shift) as f32, buckets }
    }

    /// `v(L)/L` in place of each luminance of `lum` (0 below [`LUM_MIN_CD_M2`]
    /// and for NaN), from the table; light above [`LUM_MAX_CD_M2`] (rare: a
    /// row holding any keeps a copy of its luminance) takes the formula.
    #[inline(always)]
    fn scale_row(&self, lum: &mut [f32]) {
        let max = LUM_MAX_CD_M2 as f32;
        let over = lum.iter().fold(false, |over, &l| over | (l > max)).then(|| lum.to_vec());
        // In blocks: the bucket indices and fractions in one loop and the
        // interpolation in another (both vectorise), with only the table
        // loads between them one by one (no gather instruction in the
        // baseline x86-64 the crate is built for). Below the table's range
        // the index wraps to some bucket, and the select gives 0.
        const BLOCK: usize = 64;
        let (last, mask) = (self.buckets.len() - 1, (1u32 << self.shift) - 1);
        let (mut index, mut frac, mut pair) = ([0u32; BLOCK], [0f32; BLOCK], [[0f32; 2]; BLOCK]);
        for block in lum.chunks_mut(BLOCK) {
            let n = block.len();
            for ((i, f), &l) in index.iter_mut().zip(frac.iter_mut()).zip(block.iter()) {
                let d = l.to_bits().wrapping_sub(self.base);
                *i = (d >> self.shift).min(last as u32);
                // The low bits fit an i32, whose conversion is one instruction.
                *f = ((d & mask) as i32) as f32 * self.inv_bucket;
            }
            for (p, &i) in pair[..n].iter_mut().zip(&index[..n]) {
                *p = self.buckets[i as usize];
            }
            for ((l, &[a, step]), &f) in block.iter_mut().zip(&pair[..n]).zip(&frac[..n]) {
                let v = a + step * f;
                *l = if *l >= LUM_MIN_CD_M2 as f32 { v } else { 0.0 };
            }
        }
        for (k, &l) in over.iter().flatten().enumerate() {
            if l > max {
                lum[k] = (self.curve.display_value(l as f64) / l as f64) as f32;
            }
        }
    }
}

impl<'a> CurveEval<'a> {
    fn new(curve: &'a ToneCurve, quality: Quality) -> CurveEval<'a> {
        match quality {
            Quality::Exact => CurveEval::Exact(curve),
            // 256 buckets an octave (≈ 12,000 entries).
            Quality::Balanced => CurveEval::Table(BitsTable::new(curve, 15)),
            // 64 buckets an octave.
            Quality::Fast => CurveEval::Table(BitsTable::new(curve, 17)),
        }
    }

    /// `v(L)/L` in place of each luminance of `lum`, 0 where there is no light.
    #[inline(always)]
    fn scale_row(&self, lum: &mut [f32]) {
        match self {
            CurveEval::Exact(c) => {
                for l in lum.iter_mut() {
                    *l = if *l > 0.0 { (c.display_value(*l as f64) / *l as f64) as f32 } else { 0.0 };
                }
            }
            CurveEval::Table(t) => t.scale_row(lum),
        }
    }
}

/// Renders `frame` with its `plan`, which carries everything needed.
pub fn render(frame: &Frame, plan: &FramePlan) -> DisplayImage {
    let r = Renderer::new(frame, plan, Buffers::FRESH, Rows::Parallel, Avx2::detect());
    let w = frame.width;
    let mut out = vec![0.0f32; w * frame.height * 3];
    let colour = r.png_colour(plan);
    Rows::Parallel.for_each_init(
        &mut out,
        w * 3,
        || r.scratch(),
        |s, y, row| {
            r.row(y, s);
            let [pr, pg, pb] = &s.rgb;
            for (((o, &r), &g), &b) in row.chunks_exact_mut(3).zip(pr).zip(pg).zip(pb) {
                o.copy_from_slice(&[r, g, b]);
            }
        },
    );
    DisplayImage { width: w, height: frame.height, rgb: out, colour }
}

/// Renders and quantises in one pass, row by row, so the display-linear
/// image never exists in full (a 1080p frame's 25 MB less to write and read
/// back: on a memory-bound machine that is most of the quantiser's cost).
/// The bytes equal `quantise(&render(..))`.
pub fn render_codes(frame: &Frame, plan: &FramePlan, bit_depth: BitDepth) -> Codes {
    render_codes_into(frame, plan, CodesTarget::new(bit_depth))
}

/// What [`render_codes_into`] renders into, and with what.
#[derive(Debug)]
pub struct CodesTarget<'a> {
    /// Sample depth of the codes.
    pub bit_depth: BitDepth,
    /// An allocation to reuse for the codes (whatever it holds is overwritten).
    pub data: Vec<u8>,
    /// Where the acuity pyramid's planes are taken from and given back to.
    pub pyramid: Buffers<'a, f32>,
    /// How the rows are shared out.
    pub rows: Rows,
}

impl CodesTarget<'_> {
    /// Fresh codes, rows over rayon's pool: one frame, every core.
    pub fn new(bit_depth: BitDepth) -> CodesTarget<'static> {
        CodesTarget { bit_depth, data: Vec::new(), pyramid: Buffers::FRESH, rows: Rows::Parallel }
    }

    /// The same, reusing `data`'s allocation and `pyramid`'s planes, with
    /// rows shared out as `rows` (the pipeline's choice).
    pub fn reusing<'a>(
        bit_depth: BitDepth,
        data: Vec<u8>,
        pyramid: &'a Recycler<f32>,
        rows: Rows,
    ) -> CodesTarget<'a> {
        CodesTarget { bit_depth, data, pyramid: Buffers::from(pyramid), rows }
    }
}

/// [`render_codes`] into `target`'s allocation, with its pyramid pool and
/// sharing of rows.
pub fn render_codes_into(frame: &Frame, plan: &FramePlan, target: CodesTarget<'_>) -> Codes {
    render_codes_simd(frame, plan, target, Avx2::detect())
}

/// [`render_codes_into`], with AVX2 (if the CPU has it) or without.
fn render_codes_simd(frame: &Frame, plan: &FramePlan, target: CodesTarget<'_>, avx2: Option<Avx2>) -> Codes {
    let CodesTarget { bit_depth, mut data, pyramid, rows } = target;
    let r = Renderer::new(frame, plan, pyramid, rows, avx2);
    let w = frame.width;
    let bytes = w * 3 * bit_depth.bytes();
    // Every byte is written below, so a recycled buffer's old bytes are left.
    data.truncate(bytes * frame.height);
    data.resize(bytes * frame.height, 0);
    rows.for_each_init(
        &mut data,
        bytes,
        || r.scratch(),
        |scratch, y, out| {
            r.row(y, scratch);
            quantise_display_row(&scratch.rgb, r.finish.transfer(), bit_depth, out);
        },
    );
    let colour = r.png_colour(plan);
    let gamut_mapped_px = r.gamut_mapped_px.into_inner();
    if let Some(blur) = r.blur {
        blur.recycle(pyramid);
    }
    let codes =
        Codes { width: w, height: frame.height, bit_depth, data, channels: 3, colour, gamut_mapped_px };
    match r.alpha {
        Some(alpha) => codes.with_alpha(alpha),
        None => codes,
    }
}

/// Per-thread working rows of [`Renderer::row`], reused from row to row
/// ([`Renderer::scratch`]).
#[derive(Default)]
struct RowScratch<'r> {
    /// The row being rendered, planar.
    rgb: [Vec<f32>; 3],
    /// Luminance, then the curve's scale, per pixel.
    lum: Vec<f32>,
    /// The blur's working rows, when the frame is blurred.
    blur: Option<acuity::BlurScratch<'r>>,
    cells: Vec<f32>,
    veil: Vec<f32>,
    /// `1/α` per pixel of an image with alpha (0 where α is 0).
    inv_alpha: Vec<f32>,
}

/// Everything a frame's rows need, prepared once: the planes, the acuity
/// pyramid, the veil and the tone curve's evaluator.
struct Renderer<'a> {
    width: usize,
    planes: &'a [Vec<f32>; 3],
    /// Premultiplied alpha of the frame, if it has it and keeps it.
    alpha: Option<&'a [f32]>,
    blur: Option<acuity::Blur>,
    veil: Option<(Vec<f32>, CellUpsampler)>,
    glare_s: f32,
    keep: f32,
    scot_s: f32,
    /// Factor on each pixel's luminance that colour loss sees (the cones' sensitivity).
    colour_scale: f32,
    weights: [f32; 3],
    curve: CurveEval<'a>,
    /// The display's primaries, gamut and transfer.
    finish: Finish,
    /// Pixels the gamut mapping moved, over the rows so far.
    gamut_mapped_px: AtomicU64,
    /// Rows with AVX2, when asked for and the CPU has it.
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    avx2: Option<Avx2>,
}

impl<'a> Renderer<'a> {
    fn new(
        frame: &'a Frame,
        plan: &'a FramePlan,
        pyramid: Buffers<'_, f32>,
        rows: Rows,
        avx2: Option<Avx2>,
    ) -> Renderer<'a> {
        let (w, h) = (frame.width, frame.height);
        let [nx, ny] = plan.cells;
        let glare_s = plan.glare_strength();
        let keep = 1.0 - glare_s * glare::VEIL_K;
        let veil = plan.veil_cd_m2.clone().filter(|_| glare_s > 0.0);
        // Acuity: blur at the plan's per-cell rates.
        let blur = match &plan.acuity_rate {
            Some(rate) if plan.acuity.ran => {
                acuity::Blur::new(&frame.rgb, w, h, rate, (nx, ny), pyramid, rows)
            }
            _ => None,
        };
        Renderer {
            width: w,
            planes: &frame.rgb,
            alpha: frame.alpha.as_deref().filter(|a| a.len() == w * h),
            blur,
            veil: veil.map(|v| (v, CellUpsampler::new(nx, ny, w, h))),
            glare_s,
            keep,
            scot_s: if plan.scotopic.ran { plan.scotopic.strength as f32 } else { 0.0 },
            colour_scale: plan.colour_lum_scale as f32,
            weights: frame.scotopic_weights,
            curve: CurveEval::new(&plan.curve, plan.quality),
            finish: Finish::new(
                plan.display.space,
                plan.display.gamut,
                plan.display.ld_max_cd_m2,
                plan.curve.display_black_cd_m2(),
            ),
            gamut_mapped_px: AtomicU64::new(0),
            avx2,
        }
    }

    /// Display-linear RGB of pixel row `y` into `scratch.rgb` (three planar
    /// rows), with AVX2 when the renderer was made with it.
    /// Working rows for [`Renderer::row`], one per thread.
    fn scratch(&self) -> RowScratch<'_> {
        RowScratch { blur: self.blur.as_ref().map(acuity::Blur::scratch), ..RowScratch::default() }
    }

    fn row(&self, y: usize, scratch: &mut RowScratch<'_>) {
        #[cfg(target_arch = "x86_64")]
        if self.avx2.is_some() {
            // SAFETY: the `Avx2` token proves the CPU has AVX2.
            #[allow(unsafe_code)]
            unsafe {
                self.row_avx2(y, scratch)
            };
            return;
        }
        self.row_any(y, scratch)
    }

    /// [`Renderer::row_any`] compiled with AVX2: eight floats a vector in
    /// every loop it inlines (all of a row's: their functions are
    /// `#[inline(always)]` for this); docs/bench.md has what it saves.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn row_avx2(&self, y: usize, scratch: &mut RowScratch<'_>) {
        self.row_any(y, scratch)
    }

    /// [`Renderer::row`] for any x86-64 CPU. Planar so that the veil,
    /// luminance, colour-loss and scaling loops vectorise; only the curve's
    /// table lookup goes pixel by pixel.
    #[inline(always)]
    fn row_any(&self, y: usize, scratch: &mut RowScratch<'_>) {
        let w = self.width;
        let s = scratch;
        for p in s.rgb.iter_mut() {
            p.resize(w, 0.0);
        }
        let [r, g, b] = &mut s.rgb;
        let (r, g, b) = (&mut r[..w], &mut g[..w], &mut b[..w]);
        match (&self.blur, &mut s.blur) {
            (Some(blur), Some(bs)) => blur.row(self.planes, y, [&mut *r, &mut *g, &mut *b], bs),
            _ => {
                let at = y * w..(y + 1) * w;
                r.copy_from_slice(&self.planes[0][at.clone()]);
                g.copy_from_slice(&self.planes[1][at.clone()]);
                b.copy_from_slice(&self.planes[2][at]);
            }
        }
        if let Some((v, up)) = &self.veil {
            up.fill_row(v, y, &mut s.cells, &mut s.veil);
            let (keep, gs) = (self.keep, self.glare_s);
            for (((r, g), b), &v) in r.iter_mut().zip(g.iter_mut()).zip(b.iter_mut()).zip(&s.veil[..w]) {
                let lv = gs * v.max(0.0);
                *r = keep * *r + lv;
                *g = keep * *g + lv;
                *b = keep * *b + lv;
            }
        }
        let y709 = crate::colour::REC709_Y;
        // With alpha, the planes are premultiplied (the image over black,
        // which the blur and veil work on); the curve and colour loss see
        // each pixel's own luminance `L/α`, and the row leaves as straight
        // colour, divided by α again (PNG alpha is straight).
        if let Some(alpha) = self.alpha {
            s.inv_alpha.clear();
            s.inv_alpha
                .extend(alpha[y * w..(y + 1) * w].iter().map(|&a| if a > 0.0 { 1.0 / a } else { 0.0 }));
        }
        let straight = self.alpha.is_some();
        let luminance = |lum: &mut Vec<f32>, r: &[f32], g: &[f32], b: &[f32], inv: &[f32]| {
            lum.clear();
            lum.extend(r.iter().zip(g).zip(b).map(|((&r, &g), &b)| y709[0] * r + y709[1] * g + y709[2] * b));
            if straight {
                for (l, &k) in lum.iter_mut().zip(inv) {
                    *l *= k;
                }
            }
        };
        luminance(&mut s.lum, r, g, b, &s.inv_alpha);
        if self.scot_s > 0.0 {
            let (scale, weights, strength) = (self.colour_scale, &self.weights, self.scot_s);
            for (((r, g), b), &lum) in r.iter_mut().zip(g.iter_mut()).zip(b.iter_mut()).zip(&s.lum) {
                [*r, *g, *b] = scotopic::apply([*r, *g, *b], lum * scale, weights, strength);
            }
            luminance(&mut s.lum, r, g, b, &s.inv_alpha);
        }
        // `v(L)/L` per pixel (0 where there is no light), then the scaling.
        self.curve.scale_row(&mut s.lum);
        if straight {
            for (k, &i) in s.lum.iter_mut().zip(&s.inv_alpha) {
                *k *= i;
            }
        }
        // Every value left +0 or positive, none NaN (an overflowed blur's
        // ∞ · 0): what the quantiser's clean path needs.
        let moved = self.finish.row(r, g, b, &s.lum);
        if moved > 0 {
            self.gamut_mapped_px.fetch_add(moved, Ordering::Relaxed);
        }
    }

    /// What the PNG says about the display rendered for.
    fn png_colour(&self, plan: &FramePlan) -> PngColour {
        let d = &plan.display;
        PngColour { space: d.space, peak_cd_m2: d.ld_max_cd_m2, black_cd_m2: d.ld_min_cd_m2() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::Analyser;

    #[test]
    fn avx2_rows_give_the_baseline_bits() {
        use crate::adapt::{Model, Params};
        use crate::colour::Chromaticities;
        use crate::config::{Config, EffectMode::On, Effects};
        use crate::plan::Planner;
        // Dim texture, a lamp and a few values past the curve table; every
        // effect on; a width that leaves every vector loop a tail. Over 40°
        // the acuity rates pass 2 (per-pixel levels); over 2° at 300× they
        // lie in [1, 2) (one level-1 run a row).
        let Some(avx2) = Avx2::detect() else {
            eprintln!("avx2_rows_give_the_baseline_bits did not run: this CPU has no AVX2");
            return;
        };
        let (w, h) = (97, 61);
        let px = |x: usize, y: usize, k: f32| {
            let t = 0.02 * (1.0 + ((x * 7 + y * 3) % 5) as f32) * k;
            if (x as i32 - 30).pow(2) + (y as i32 - 20).pow(2) < 4 {
                [3e4 * k, 2e4 * k, 1e4 * k]
            } else if x == 90 && y.is_multiple_of(9) {
                [2e7, 1e8, 3e7]
            } else {
                [t * 2.0, t, t * 0.5]
            }
        };
        for (k, fov_deg) in [(1.0, 40.0), (300.0, 2.0)] {
            let pixels: Vec<[f32; 3]> = (0..w * h).map(|i| px(i % w, i / w, k)).collect();
            let rgb = [0, 1, 2].map(|c| pixels.iter().map(|p| p[c]).collect());
            let frame = Frame::from_rgb(None, "synthetic".into(), w, h, rgb, &Chromaticities::REC709, 1.0);
            for quality in [Quality::Exact, Quality::Balanced, Quality::Fast] {
                let config = Config {
                    effects: Effects { glare: On, scotopic: On, acuity: On },
                    quality,
                    adaptation: Params { model: Model::None, ..Params::default() },
                    ..Config::default()
                };
                let an = Analyser::new(w, h, fov_deg);
                let stats = an.analyse(&frame);
                let plan = Planner::new(&config, an.view.clone()).plan(&stats, 1.0 / 24.0);
                assert!(plan.glare.ran && plan.scotopic.ran && plan.acuity.ran);
                for bit_depth in [BitDepth::Eight, BitDepth::Sixteen] {
                    let codes = |avx2| {
                        let pyramid = Recycler::new(8);
                        let target = CodesTarget::reusing(bit_depth, vec![7; 5], &pyramid, Rows::Sequential);
                        render_codes_simd(&frame, &plan, target, avx2)
                    };
                    let base = codes(None);
                    assert!(base.data.iter().any(|&c| c != 0) && base.data.contains(&255));
                    assert_eq!(base, codes(Some(avx2)), "{quality:?} {bit_depth:?} at {fov_deg}°");
                }
            }
        }
    }

    #[test]
    fn curve_table_rows_follow_the_formula_on_every_side_of_its_range() {
        let curve =
            ToneCurve::Power { lwa_cd_m2: 100.0, exponent: 0.7, m_lda_cd_m2: 50.0, ld_max_cd_m2: 100.0 };
        let table = BitsTable::new(&curve, 15);
        let formula = |l: f32| (curve.display_value(l as f64) / l as f64) as f32;
        let (min, max) = (LUM_MIN_CD_M2 as f32, LUM_MAX_CD_M2 as f32);
        // Rows without and with light above the table (which then takes the formula).
        let inside = [0.0, -3.0, f32::NAN, min * 0.5, min, 1e-3, 1.0, 123.4, 5e4, max];
        for extra in [None, Some([max * 2.0, 1e12, f32::MAX])] {
            let row: Vec<f32> =
                inside.iter().chain(extra.iter().flatten()).cycle().take(150).cloned().collect();
            let mut got = row.clone();
            table.scale_row(&mut got);
            for (&l, &k) in row.iter().zip(&got) {
                if !(l >= min) {
                    assert_eq!(k, 0.0, "{l:e}");
                } else if l > max {
                    assert_eq!(k.to_bits(), formula(l).to_bits(), "{l:e}");
                } else {
                    assert!((k / formula(l) - 1.0).abs() < 1e-5, "{l:e}: {k} vs {}", formula(l));
                }
            }
        }
    }
}
