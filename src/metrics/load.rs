//! Reading back what was written: each PNG decoded (8 or 16 bits, any of the
//! displays' transfers) into relative luminance and L*, ahead of the
//! measuring on a thread of its own, into recycled buffers.

use super::*;

/// A decoded output frame: per-pixel L* and the output key.
pub(super) struct DecodedPng {
    pub(super) width: usize,
    pub(super) lstar: Vec<f32>,
    pub(super) mean_lstar: f64,
    pub(super) key_ev: f64,
}

pub(super) fn decode_png(path: &Path, frame: Option<i64>, pools: &LoadPools) -> Result<DecodedPng> {
    let err = |reason: String| Error::Png { path: path.to_path_buf(), frame: FrameLabel(frame), reason };
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut dec = png::Decoder::new(std::io::BufReader::new(file));
    dec.set_transformations(png::Transformations::EXPAND);
    let mut reader = dec.read_info().map_err(|e| err(e.to_string()))?;
    let mut buf = pools.bytes.take_overwritten(reader.output_buffer_size(), 0);
    let colour = crate::colour::display::PngColour::of_png(reader.info());
    let info = reader.next_frame(&mut buf).map_err(|e| err(e.to_string()))?;
    let ch = info.color_type.samples();
    let sixteen = info.bit_depth == png::BitDepth::Sixteen;
    let n = info.width as usize * info.height as usize;
    // Each code's linear value, from a table made once: the same values as
    // the display's EOTF of the code, without a `powf` a sample.
    let transfer = colour.space.transfer();
    let eotf = if sixteen { eotf_table::<65536>(transfer) } else { eotf_table::<256>(transfer) };
    let lin = |i: usize| -> f64 {
        if sixteen {
            eotf[u16::from_be_bytes([buf[2 * i], buf[2 * i + 1]]) as usize]
        } else {
            eotf[buf[i] as usize]
        }
    };
    // Relative luminance (1.0 = the display's peak) of the linear values.
    let w = match colour.space {
        crate::colour::DisplaySpace::Srgb => [0.2126, 0.7152, 0.0722],
        space => space.luminance_weights().map(|v| v as f64),
    };
    let (per_peak, hlg_gamma) = match transfer {
        Transfer::Srgb => (1.0, None),
        Transfer::Pq => (crate::colour::display::PQ_PEAK_CD_M2 / colour.peak_cd_m2.max(1e-6), None),
        Transfer::Hlg => (1.0, Some(crate::colour::display::hlg_gamma(colour.peak_cd_m2))),
    };
    let mut lstars = pools.rows.take();
    lstars.clear();
    lstars.reserve(n);
    let (mut sum_l, mut sum_ln) = (0.0, 0.0);
    for p in 0..n {
        let v = match ch {
            1 | 2 => lin(p * ch),
            _ => w[0] * lin(p * ch) + w[1] * lin(p * ch + 1) + w[2] * lin(p * ch + 2),
        };
        // HLG: the display's OOTF, `Yd = Ys^γ` of the scene luminance.
        let y = match hlg_gamma {
            Some(g) => v.max(0.0).powf(g),
            None => v * per_peak,
        };
        let l = lstar(y);
        lstars.push(l as f32);
        sum_l += l;
        sum_ln += y.max(KEY_FLOOR).log2();
    }
    pools.bytes.give(buf);
    Ok(DecodedPng {
        width: info.width as usize,
        lstar: lstars,
        mean_lstar: sum_l / n.max(1) as f64,
        key_ev: sum_ln / n.max(1) as f64,
    })
}

/// The linear value of every code of an `N`-level PNG sample (`N` = 256
/// or 65536) under a transfer function, made once: `srgb_eotf`, PQ's
/// light over 10,000 cd/m², HLG's scene light.
pub(super) fn eotf_table<const N: usize>(transfer: Transfer) -> &'static [f64] {
    use std::sync::OnceLock;
    static TABLES: [OnceLock<Vec<f64>>; 6] = [const { OnceLock::new() }; 6];
    let (t, f): (usize, fn(f64) -> f64) = match transfer {
        Transfer::Srgb => (0, srgb_eotf),
        Transfer::Pq => (2, crate::colour::display::pq_decode),
        Transfer::Hlg => (4, crate::colour::display::hlg_inverse_oetf),
    };
    let cell = &TABLES[t + usize::from(N != 256)];
    cell.get_or_init(|| (0..N).map(|c| f(c as f64 / (N - 1) as f64)).collect())
}

/// One frame decoded for [`measure`]: its PNG and, with the input, what
/// the input says.
pub(super) struct Loaded {
    pub(super) png: DecodedPng,
    pub(super) input: Option<LoadedInput>,
}

/// An input frame as the metrics read it.
pub(super) struct LoadedInput {
    /// ln luminance per pixel, cd/m².
    pub(super) ln: Vec<f32>,
    /// Its key and robust level, log2 cd/m².
    pub(super) key_ev: f64,
    pub(super) level_ev: f64,
    /// The veil the run's glare puts on each foveal cell at full strength,
    /// cd/m² (with the run's report only).
    pub(super) veil_cells: Option<Vec<f32>>,
}

/// Memory lent to [`load`] from frame to frame, as `map` lends its
/// stages': a fresh allocation for every buffer of every frame faults its
/// pages in again (docs/bench.md, `flicker` on 1080p).
pub(super) struct LoadPools {
    /// File bytes and PNG samples.
    pub(super) bytes: Recycler<u8>,
    /// DecodedPng planes, and rows of L* and ln L a frame long.
    pub(super) rows: Recycler<f32>,
}

impl LoadPools {
    /// Pools for `in_flight` frames at a time.
    pub(super) fn new(in_flight: usize) -> LoadPools {
        LoadPools { bytes: Recycler::new(2 * in_flight + 2), rows: Recycler::new(8 * in_flight + 8) }
    }
}

/// What the glare of a run does to its input, for [`super::explain`]: the
/// view's statistics and veil weights, made for the first input frame's
/// size, as the planner makes them.
pub(super) type VeilModel =
    std::sync::OnceLock<Option<(crate::stats::Analyser, crate::effects::glare::VeilWeights)>>;

pub(super) fn load(
    out: &SequenceFrame,
    input: Option<&SequenceFrame>,
    opts: &FlickerOptions,
    pools: &LoadPools,
    veil: Option<&VeilModel>,
) -> Result<Loaded> {
    use std::io::Read as _;
    let png = decode_png(&out.path, out.number, pools)?;
    let input = match input {
        Some(f) => {
            let mut bytes = pools.bytes.take();
            bytes.clear();
            std::fs::File::open(&f.path)
                .and_then(|mut file| file.read_to_end(&mut bytes))
                .map_err(|e| Error::io(&f.path, e))?;
            // The luminance comes a row at a time, in order, as `map`'s statistics take it.
            let mut ln = pools.rows.take();
            ln.clear();
            // With the run's report, the frame's statistics too, as `map`
            // takes them, for the veil its glare puts on each cell.
            let model = veil.map(|m| {
                m.get_or_init(|| {
                    let info = crate::input::probe_frame(&f.path, f.number, &opts.read).ok()?;
                    let fov = opts
                        .report
                        .as_ref()
                        .map_or(crate::config::Config::default().fov_deg, |r| r.config.fov_deg);
                    let an = crate::stats::Analyser::new(info.width, info.height, fov);
                    let weights = crate::effects::glare::VeilWeights::new(&an.view);
                    Some((an, weights))
                })
            });
            let model = model.and_then(|m| m.as_ref());
            let mut stats_rows = model.map(|(an, _)| an.rows());
            let mut rows = |y: usize, lum: &[f32], rgb: [&[f32]; 3]| {
                ln.extend(lum.iter().map(|&v| v.max(1e-7).ln()));
                if let Some(r) = stats_rows.as_mut() {
                    r.row(y, lum, Some(rgb));
                }
            };
            let fr = decode_frame_streamed(&bytes, &f.path, f.number, &opts.read, &pools.rows, &mut rows);
            pools.bytes.give(bytes);
            let fr = fr?;
            let veil_cells = match (model, stats_rows) {
                (Some((an, weights)), Some(r))
                    if (fr.width, fr.height) == (an.view.width, an.view.height) =>
                {
                    let stats = r.finish(&fr);
                    Some(crate::effects::glare::Veiled::of(weights, &an.view, &stats).veil_cd_m2)
                }
                _ => None,
            };
            // With a sink the decoder keeps no luminance plane: `ln` is all of it.
            for plane in fr.rgb {
                pools.rows.give(plane);
            }
            let mean = ln.iter().map(|&v| v as f64).sum::<f64>() / ln.len().max(1) as f64;
            let mut scratch = pools.rows.take();
            let level = trimmed_mean(&ln, &mut scratch) / std::f64::consts::LN_2;
            pools.rows.give(scratch);
            Some(LoadedInput { ln, key_ev: mean / std::f64::consts::LN_2, level_ev: level, veil_cells })
        }
        None => None,
    };
    Ok(Loaded { png, input })
}

/// Frame `i`, decoded: a few frames are decoded at a time in parallel
/// (two per thread, so memory stays a few frames), then measured in order.
pub(super) fn next_loaded(
    loaded: &mut std::collections::VecDeque<Loaded>,
    i: usize,
    (seq, input): (&Sequence, Option<&Sequence>),
    opts: &FlickerOptions,
    pools: &LoadPools,
    veil: Option<&VeilModel>,
) -> Result<Loaded> {
    use rayon::prelude::*;
    if loaded.is_empty() {
        let end = (i + 2 * rayon::current_num_threads().max(1)).min(seq.frames.len());
        let got: Vec<Result<Loaded>> = (i..end)
            .into_par_iter()
            .map(|j| load(&seq.frames[j], input.map(|s| &s.frames[j]), opts, pools, veil))
            .collect();
        for l in got {
            loaded.push_back(l?);
        }
    }
    let total = seq.frames.len();
    loaded.pop_front().ok_or(Error::Sequence(SequenceError::Incomplete { written: i, total }))
}
