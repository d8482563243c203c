//! End-to-end benchmark: frames per second of `eyetone map` against the I/O
//! floor (EXR decode + PNG encode and nothing else) measured in the same run,
//! with the time per stage from the report. Prints a Markdown table.
//!
//! `cargo bench --bench pipeline` (set `EYETONE_BENCH_FRAMES`, default 24;
//! `EYETONE_BENCH_SIZES`, default `1920x1080`).

use exr::prelude::*;
use eyetone::config::{Config, EffectMode, Effects, Quality};
use eyetone::input::{read_frame, ReadOptions, Sequence};
use eyetone::output::{encode_codes, write_atomic, BitDepth, Codes, EncodeOptions};
use eyetone::pipeline::{map, MapJob, NoProgress};
use rayon::prelude::*;
use std::path::Path;
use std::time::Instant;

fn hash(a: u64, b: u64) -> f32 {
    let mut z = a.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ b.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z ^= z >> 31;
    z = z.wrapping_mul(0xD6E8_FEB8_6659_FD93);
    ((z >> 40) as f32) / (1u64 << 24) as f32
}

/// A render-like HDR frame: smooth lighting, texture, a bright lamp, light noise.
fn make_frames(dir: &Path, w: usize, h: usize, n: usize, compression: Compression) {
    (0..n).into_par_iter().for_each(|t| {
        let px = |p: Vec2<usize>| {
            let (fx, fy) = (p.x() as f32 / w as f32, p.y() as f32 / h as f32);
            let light = 80.0 / (1.0 + 10.0 * ((fx - 0.3).powi(2) + (fy - 0.4).powi(2)));
            let tex = 0.8 + 0.2 * (fx * 90.0).sin() * (fy * 60.0).cos();
            let noise = 1.0 + 0.1 * (hash((p.y() * w + p.x()) as u64, t as u64) - 0.5);
            let mut v = light * tex * noise;
            if (fx - 0.3).powi(2) + (fy - 0.4).powi(2) < 0.0004 {
                v = 2e4;
            }
            let v = v * (1.0 + 0.01 * t as f32);
            (f16::from_f32(v * 1.1), f16::from_f32(v), f16::from_f32(v * 0.8))
        };
        let enc = Encoding { compression, blocks: Blocks::ScanLines, line_order: LineOrder::Increasing };
        let layer = Layer::new((w, h), LayerAttributes::named(""), enc, SpecificChannels::rgb(px));
        Image::from_layer(layer)
            .write()
            .non_parallel()
            .to_file(dir.join(format!("f.{:04}.exr", t + 1)))
            .unwrap();
    });
}

/// Decode every frame and encode a PNG of its clipped values (a plain
/// `v/100 · 255` to 8 bits, no transfer curve), in parallel over frames.
fn io_floor(input: &str, out: &Path) -> f64 {
    let seq = Sequence::discover(input, None, false).unwrap();
    let t = Instant::now();
    seq.frames.par_iter().for_each(|f| {
        let fr = read_frame(&f.path, f.number, &ReadOptions::default()).unwrap();
        let mut data = vec![0u8; fr.width * fr.height * 3];
        for (i, px) in data.chunks_exact_mut(3).enumerate() {
            for (o, plane) in px.iter_mut().zip(&fr.rgb) {
                *o = (plane[i] * 2.55).clamp(0.0, 255.0) as u8;
            }
        }
        let codes = Codes { width: fr.width, height: fr.height, bit_depth: BitDepth::Eight, data };
        let bytes = encode_codes(&codes, eyetone::output::Compression::Fast).unwrap();
        write_atomic(&out.join(format!("io.{:04}.png", f.number.unwrap_or(0))), &bytes, f.number).unwrap();
    });
    seq.frames.len() as f64 / t.elapsed().as_secs_f64()
}

fn main() {
    let n: usize = std::env::var("EYETONE_BENCH_FRAMES").ok().and_then(|v| v.parse().ok()).unwrap_or(24);
    let sizes = std::env::var("EYETONE_BENCH_SIZES").unwrap_or_else(|_| "1920x1080".into());
    println!("| size | input | run | frames/s | vs I/O floor | decode | analyse | plan | render | encode | write (ms/frame, one core) |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for size in sizes.split(',') {
        let (w, h) = size.split_once('x').map(|(a, b)| (a.parse().unwrap(), b.parse().unwrap())).unwrap();
        for (cname, comp) in [("ZIP", Compression::ZIP16), ("PIZ", Compression::PIZ)] {
            let dir = tempfile::tempdir().unwrap();
            make_frames(dir.path(), w, h, n, comp);
            let input = dir.path().join("f.%04d.exr").to_string_lossy().to_string();
            let out = tempfile::tempdir().unwrap();
            let floor = io_floor(&input, out.path());
            println!("| {size} | {cname} | I/O floor | {floor:.1} | 100 % | | | | | | |");
            let off = Effects { glare: EffectMode::Off, scotopic: EffectMode::Off, acuity: EffectMode::Off };
            let on = Effects { glare: EffectMode::On, scotopic: EffectMode::On, acuity: EffectMode::On };
            let mut runs: Vec<(String, Effects, Quality)> = Vec::new();
            for q in [Quality::Exact, Quality::Balanced, Quality::Fast] {
                runs.push((format!("{q:?}, effects off"), off, q));
                runs.push((format!("{q:?}, effects auto"), Effects::default(), q));
            }
            // Each effect forced on alone (balanced): what it costs when it runs.
            for (name, e) in [
                ("glare", Effects { glare: EffectMode::On, ..off }),
                ("scotopic", Effects { scotopic: EffectMode::On, ..off }),
                ("acuity", Effects { acuity: EffectMode::On, ..off }),
                ("all three", on),
            ] {
                runs.push((format!("Balanced, {name} on"), e, Quality::Balanced));
            }
            for (name, effects, quality) in runs {
                let job = MapJob {
                    input: input.clone(),
                    output: out.path().join("m.%04d.png").to_string_lossy().to_string(),
                    range: None,
                    allow_gaps: false,
                    config: Config { effects, quality, ..Config::default() },
                    encode: EncodeOptions::default(),
                    threads: None,
                    resume: false,
                };
                let t = Instant::now();
                let report = map(&job, &NoProgress).unwrap();
                let fps = n as f64 / t.elapsed().as_secs_f64();
                let avg = |f: &dyn Fn(&eyetone::report::StageTimes) -> f64| {
                    report.frames.iter().map(|r| f(&r.times)).sum::<f64>() / n as f64
                };
                println!(
                    "| {size} | {cname} | {name} | {fps:.1} | {:.0} % | {:.1} | {:.1} | {:.2} | {:.1} | {:.1} | {:.1} |",
                    100.0 * fps / floor,
                    avg(&|t| t.decode_ms),
                    avg(&|t| t.analyse_ms),
                    avg(&|t| t.plan_ms),
                    avg(&|t| t.render_ms),
                    avg(&|t| t.encode_ms),
                    avg(&|t| t.write_ms),
                );
            }
        }
    }
}
