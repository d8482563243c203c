//! Per-stage benchmarks (criterion) on one 1920×1080 half-float RGB frame,
//! each stage on one thread: EXR decode (ZIP, PIZ), statistics, plan, render
//! (effects off and each effect forced on, per quality preset; fused with
//! 8-bit quantisation, as the pipeline runs it, for balanced), sRGB
//! quantisation and PNG encode (deflate of the quantised samples), and the
//! render per gamut mapping and display target. The end-to-end table is `benches/pipeline.rs`.
//!
//! `cargo bench --bench stages` (`EYETONE_BENCH_SIZE=3840x2160` for 4K).

mod common;

use criterion::{criterion_group, criterion_main, Criterion};
use exr::prelude::Compression;
use eyetone::internals::buffers::Recycler;
use eyetone::internals::output::quantise;
use eyetone::internals::render::{render_codes_into, CodesTarget, Rows};
use eyetone::{
    encode_codes, read_frame, render, render_codes, Analyser, BitDepth, Compression as Deflate, Config,
    EffectMode, Effects, Planner, Quality, ReadOptions,
};
use std::hint::black_box;

fn size() -> (usize, usize) {
    let s = std::env::var("EYETONE_BENCH_SIZE").unwrap_or_else(|_| "1920x1080".into());
    let (w, h) = s.split_once('x').expect("EYETONE_BENCH_SIZE is WxH");
    (w.parse().expect("width"), h.parse().expect("height"))
}

fn stages(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("pool");
    let (w, h) = size();
    let dir = tempfile::tempdir().expect("tempdir");
    let mut g = c.benchmark_group(format!("{w}x{h}"));
    g.sample_size(10);
    for (name, comp) in [("zip", Compression::ZIP16), ("piz", Compression::PIZ)] {
        let sub = dir.path().join(name);
        std::fs::create_dir(&sub).expect("bench folder");
        common::make_frames(&sub, w, h, 1, comp);
        let path = sub.join("f.0001.exr");
        g.bench_function(format!("decode_{name}"), |b| {
            b.iter(|| {
                pool.install(|| read_frame(black_box(&path), Some(1), &ReadOptions::default()).unwrap())
            })
        });
    }
    let frame = read_frame(&dir.path().join("zip/f.0001.exr"), Some(1), &ReadOptions::default()).unwrap();
    let analyser = Analyser::new(w, h, 40.0);
    g.bench_function("analyse", |b| b.iter(|| pool.install(|| analyser.analyse(black_box(&frame)))));
    let stats = analyser.analyse(&frame);

    let off = Effects { glare: EffectMode::Off, scotopic: EffectMode::Off, acuity: EffectMode::Off };
    let variants = [
        ("off", off),
        ("glare", Effects { glare: EffectMode::On, ..off }),
        ("scotopic", Effects { scotopic: EffectMode::On, ..off }),
        ("acuity", Effects { acuity: EffectMode::On, ..off }),
        ("glare_acuity", Effects { glare: EffectMode::On, acuity: EffectMode::On, ..off }),
        ("all", Effects { glare: EffectMode::On, scotopic: EffectMode::On, acuity: EffectMode::On }),
    ];
    for quality in [Quality::Exact, Quality::Balanced, Quality::Fast] {
        for (name, effects) in variants {
            let config = Config { effects, quality, ..Config::default() };
            let mut planner = Planner::new(&config, analyser.view.clone());
            planner.prime(std::slice::from_ref(&stats));
            if quality == Quality::Balanced && name == "off" {
                g.bench_function("plan", |b| b.iter(|| planner.clone().plan(black_box(&stats), 1.0 / 24.0)));
            }
            let plan = planner.plan(&stats, 1.0 / 24.0);
            g.bench_function(format!("render_{quality:?}_{name}").to_lowercase(), |b| {
                b.iter(|| pool.install(|| render(black_box(&frame), &plan)))
            });
            if name == "off" || quality == Quality::Balanced {
                // What the pipeline runs: rendering fused with 8-bit quantisation.
                let label = if name == "off" { String::new() } else { format!("_{name}") };
                g.bench_function(format!("render_codes_{quality:?}{label}").to_lowercase(), |b| {
                    b.iter(|| pool.install(|| render_codes(black_box(&frame), &plan, BitDepth::Eight)))
                });
            }
            if quality == Quality::Balanced && name == "glare_acuity" {
                // Exactly as a pipeline renderer runs it (what effects `auto`
                // gives the bench's frames): rows in order on this thread,
                // codes and acuity pyramid recycled from frame to frame.
                let (codes, pyramid) = (Recycler::new(1), Recycler::new(36));
                g.bench_function("render_codes_balanced_glare_acuity_in_order", |b| {
                    b.iter(|| {
                        let data = codes.take_overwritten(w * h * 3, 0);
                        let target = CodesTarget::reusing(BitDepth::Eight, data, &pyramid, Rows::Sequential);
                        let c = render_codes_into(black_box(&frame), &plan, target);
                        codes.give(c.data);
                    })
                });
            }
        }
    }
    let config = Config { effects: off, ..Config::default() };
    let mut planner = Planner::new(&config, analyser.view.clone());
    planner.prime(std::slice::from_ref(&stats));
    let img = render(&frame, &planner.plan(&stats, 1.0 / 24.0));
    for (bits, bit_depth) in [(8, BitDepth::Eight), (16, BitDepth::Sixteen)] {
        g.bench_function(format!("quantise{bits}"), |b| {
            b.iter(|| pool.install(|| quantise(black_box(&img), bit_depth)))
        });
        let codes = quantise(&img, bit_depth);
        g.bench_function(format!("deflate_png{bits}"), |b| {
            b.iter(|| pool.install(|| encode_codes(black_box(&codes), Deflate::Fast).unwrap()))
        });
        // The same bytes by the `png` crate's own fast setting (fdeflate),
        // which eyetone's writer of fdeflate's code replaced.
        g.bench_function(format!("deflate_png{bits}_fdeflate"), |b| {
            b.iter(|| pool.install(|| png_crate_fast(black_box(&codes))))
        });
    }
    gamut_and_displays(&mut g, &pool, (w, h), &analyser);
    g.finish();
}

/// The render's last step per gamut mapping and display, on an
/// ACEScg frame of saturated hues from 20 to 20,000 cd/m² (about a fifth
/// of its pixels past the sRGB display's peak or gamut), effects off.
fn gamut_and_displays(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    pool: &rayon::ThreadPool,
    (w, h): (usize, usize),
    analyser: &Analyser,
) {
    use eyetone::{DisplaySpace, GamutMapping, InputSpace};
    let mut rgb = [vec![0.0f32; w * h], vec![0.0; w * h], vec![0.0; w * h]];
    for y in 0..h {
        let level = 20.0 * 10f32.powf(3.0 * y as f32 / h as f32);
        for x in 0..w {
            let hue = x as f32 / w as f32 * std::f32::consts::TAU;
            for (c, off) in [0.0f32, -2.1, 2.1].iter().enumerate() {
                rgb[c][y * w + x] = level * (0.5 + 0.5 * (hue + off).cos()).powi(3);
            }
        }
    }
    let ap1 = InputSpace::Acescg.chromaticities();
    let frame = eyetone::Frame::from_rgb(None, "hues".into(), w, h, rgb, &ap1, 1.0);
    let stats = analyser.analyse(&frame);
    let off = Effects { glare: EffectMode::Off, scotopic: EffectMode::Off, acuity: EffectMode::Off };
    for (display, gamut) in [
        (DisplaySpace::Srgb, GamutMapping::Clip),
        (DisplaySpace::Srgb, GamutMapping::Desaturate),
        (DisplaySpace::Srgb, GamutMapping::Oklab),
        (DisplaySpace::DisplayP3, GamutMapping::Oklab),
        (DisplaySpace::Rec2100Pq, GamutMapping::Oklab),
        (DisplaySpace::Rec2100Hlg, GamutMapping::Oklab),
    ] {
        let mut config = Config { effects: off, ..Config::default() };
        config.display = eyetone::Display { gamut, ..eyetone::Display::of(display) };
        let plan = Planner::new(&config, analyser.view.clone()).plan(&stats, 1.0 / 24.0);
        let bits = if display.is_hdr() { BitDepth::Sixteen } else { BitDepth::Eight };
        g.bench_function(format!("render_codes_{}_{}", display.name(), gamut.name()), |b| {
            b.iter(|| pool.install(|| render_codes(black_box(&frame), &plan, bits)))
        });
    }
}

/// `codes` as PNG by the `png` crate at its fast setting (Up filter, fdeflate).
fn png_crate_fast(codes: &eyetone::Codes) -> Vec<u8> {
    let mut buf = Vec::new();
    let mut enc = png::Encoder::new(&mut buf, codes.width as u32, codes.height as u32);
    enc.set_color(png::ColorType::Rgb);
    enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
    enc.set_depth(match codes.bit_depth {
        BitDepth::Eight => png::BitDepth::Eight,
        BitDepth::Sixteen => png::BitDepth::Sixteen,
    });
    enc.set_compression(png::Compression::Fast);
    enc.set_filter(png::FilterType::Up);
    let mut w = enc.write_header().expect("PNG header");
    w.write_image_data(&codes.data).expect("PNG data");
    w.finish().expect("PNG end");
    buf
}

criterion_group!(benches, stages);
criterion_main!(benches);
