//! Writes the shipped test sequences into `sequences/` (deterministic: the
//! same bytes on every run). Run with `cargo run --release --example make_sequences`.
//!
//! Every scene is defined in absolute luminance (cd/m², `--nits-per-unit 1`),
//! 160 × 90 pixels, 24 fps (stored in the `framesPerSecond` attribute),
//! half-float RGB with ZIP compression (float for `sunrise`, whose sun
//! disk exceeds half's range).

use exr::prelude::*;
use std::path::Path;

const W: usize = 160;
const H: usize = 90;

/// A small deterministic hash-based noise in [0, 1).
fn hash(a: u64, b: u64, c: u64) -> f32 {
    let mut z = a.wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ b.wrapping_mul(0xBF58_476D_1CE4_E5B9)
        ^ c.wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    z = z.wrapping_mul(0xD6E8_FEB8_6659_FD93);
    z ^= z >> 32;
    (z >> 40) as f32 / (1u64 << 24) as f32
}

type Rgb = (f32, f32, f32);

fn grey(v: f32) -> Rgb {
    (v, v, v)
}

fn scale(c: Rgb, k: f32) -> Rgb {
    (c.0 * k, c.1 * k, c.2 * k)
}

/// A lamp-lit room with a window: walls 7–60, floor, a table, a lamp with a bare bulb.
fn room(x: usize, y: usize) -> Rgb {
    let (fx, fy) = (x as f32 / W as f32, y as f32 / H as f32);
    // Smooth plaster texture (compresses well, unlike per-pixel grain).
    let grain = 0.9 + 0.1 * ((fx * 23.0).sin() * (fy * 17.0).cos());
    // Light falls off from the lamp at (0.3, 0.35).
    let d2 = (fx - 0.3).powi(2) * 3.0 + (fy - 0.35).powi(2) * 2.0;
    let light = 60.0 / (1.0 + 12.0 * d2);
    let mut c = if fy > 0.7 {
        // Floor: warm wood with stripes.
        let stripe = 0.8 + 0.2 * ((fx * 40.0).sin() * 0.5 + 0.5);
        (0.55 * stripe, 0.42 * stripe, 0.3 * stripe)
    } else {
        (0.75, 0.72, 0.65)
    };
    c = scale(c, light * grain);
    // Window: a dusk view outside, 5–40 cd/m².
    if (0.68..0.9).contains(&fx) && (0.15..0.55).contains(&fy) {
        let sky = 40.0 - 50.0 * (fy - 0.15);
        c = (sky * 0.8, sky * 0.9, sky * 1.2);
        if fy > 0.45 {
            c = (3.0 * grain, 5.0 * grain, 2.5 * grain); // hedge
        }
    }
    // Table: dark wood, and the deep shadow beneath it.
    if (0.35..0.6).contains(&fx) && (0.62..0.65).contains(&fy) {
        c = scale((0.3, 0.2, 0.12), light * 0.8);
    }
    if (0.37..0.58).contains(&fx) && (0.65..0.9).contains(&fy) {
        c = grey(0.25 * grain);
    }
    // Lamp shade and bare bulb.
    if (fx - 0.3).abs() < 0.04 && (0.2..0.3).contains(&fy) {
        c = (300.0, 260.0, 180.0);
    }
    if (fx - 0.3).powi(2) * 16.0 + (fy - 0.33).powi(2) * 5.0 < 0.0009 {
        c = (2.5e4, 2.3e4, 1.8e4);
    }
    c
}

/// The room lit by ceiling lights of strength `ceiling` (1 = on) and by a
/// small table lamp and the window, which stay lit: lights never go off as
/// a uniform scaling.
fn room_partial(x: usize, y: usize, ceiling: f32) -> Rgb {
    let (fx, fy) = (x as f32 / W as f32, y as f32 / H as f32);
    let grain = 0.9 + 0.1 * ((fx * 23.0).sin() * (fy * 17.0).cos());
    let albedo = if fy > 0.7 {
        let stripe = 0.8 + 0.2 * ((fx * 40.0).sin() * 0.5 + 0.5);
        (0.55 * stripe, 0.42 * stripe, 0.3 * stripe)
    } else {
        (0.75, 0.72, 0.65)
    };
    // Ceiling lights: even light from above, brighter near the ceiling.
    let from_above = 50.0 * (1.2 - 0.5 * fy) * ceiling;
    // A small lamp on the left: a local pool of light.
    let d2 = (fx - 0.12).powi(2) * 3.0 + (fy - 0.6).powi(2) * 2.0;
    let pool = 6.0 / (1.0 + 60.0 * d2);
    let mut c = scale(albedo, (from_above + pool) * grain);
    if (0.68..0.9).contains(&fx) && (0.15..0.55).contains(&fy) {
        let sky = 40.0 - 50.0 * (fy - 0.15);
        c = (sky * 0.8, sky * 0.9, sky * 1.2);
        if fy > 0.45 {
            c = (3.0 * grain, 5.0 * grain, 2.5 * grain);
        }
    }
    if (0.35..0.6).contains(&fx) && (0.62..0.65).contains(&fy) {
        c = scale((0.3, 0.2, 0.12), (from_above + pool) * 0.8);
    }
    if (0.37..0.58).contains(&fx) && (0.65..0.9).contains(&fy) {
        c = scale(grey(0.25 * grain), 0.02 * from_above + 0.3 * pool);
    }
    // The lamp's shade and bulb.
    if (fx - 0.12).abs() < 0.025 && (0.5..0.56).contains(&fy) {
        c = (250.0, 210.0, 140.0);
    }
    // Ceiling light fittings: bright when on.
    if ((fx * 4.0).fract() - 0.5).abs() < 0.06 && fy < 0.04 {
        c = grey(5e3 * ceiling + 0.05);
    }
    c
}

/// Outdoor view at dawn: sky, hills, ground; `level` scales everything, and a
/// sun disk rises with `sun_y` (fraction of the height of its centre).
fn landscape(x: usize, y: usize, level: f32, sun_y: f32) -> Rgb {
    let (fx, fy) = (x as f32 / W as f32, y as f32 / H as f32);
    let horizon = 0.6 + 0.06 * (fx * 9.0).sin() * (fx * 3.1).cos();
    let grain = 0.9 + 0.1 * (fx * 31.0 + fy * 7.0).sin();
    let mut c = if fy < horizon {
        let g = 1.0 + 2.5 * (fy / horizon).powi(2);
        (0.6 * g, 0.75 * g, 1.1 * g)
    } else {
        (0.12 * grain, 0.15 * grain, 0.08 * grain)
    };
    // Sun disk, 3 px radius, behind the hills until it clears them.
    let (sx, sy) = (0.7, sun_y);
    if fy < horizon && ((fx - sx) * W as f32).powi(2) + ((fy - sy) * H as f32).powi(2) < 9.0 {
        c = (2000.0, 1800.0, 1500.0);
    }
    scale(c, level)
}

/// A starlit street: sky 1e-4–5e-4 with stars, houses darker, lit windows
/// 1–3 cd/m², a sodium street lamp of 2.2e4 cd/m² lighting a pool on textured grass.
fn night(x: usize, y: usize) -> Rgb {
    let (fx, fy) = (x as f32 / W as f32, y as f32 / H as f32);
    let grain = hash(x as u64, y as u64, 11);
    let roof = 0.45 + 0.1 * ((fx * 6.0).floor() * 1.7).sin().abs();
    let mut c = if fy < roof {
        let sky = 5e-4 - 4e-4 * fy / roof;
        let star = if grain > 0.995 { 2e-2 } else { 0.0 };
        (sky * 0.7 + star, sky * 0.8 + star, sky * 1.3 + star)
    } else if fy < 0.75 {
        (4e-5, 4e-5, 5e-5) // house fronts
    } else {
        let d = ((fx - 0.25).powi(2) * 4.0 + (fy - 0.8).powi(2) * 30.0).sqrt();
        let pool = 4.0 / (1.0 + 40.0 * d * d);
        let tex = 0.6 + 0.8 * (((x / 2) % 2) ^ ((y / 2) % 2)) as f32; // 2-px grass texture
        (pool * 1.2 * tex + 2e-5, pool * 0.8 * tex + 3e-5, pool * 0.25 * tex + 2e-5)
    };
    // Lit windows in the houses.
    let wx = (fx * 20.0).fract();
    let wy = ((fy - 0.5) * 12.0).fract();
    if (0.5..0.72).contains(&fy)
        && (0.3..0.7).contains(&wx)
        && (0.2..0.8).contains(&wy)
        && hash((fx * 20.0) as u64, ((fy - 0.5) * 12.0) as u64, 5) > 0.55
    {
        let v = 1.0 + 2.0 * hash((fx * 20.0) as u64, 1, 9);
        c = (v * 1.3, v, v * 0.55);
    }
    // Lamp post and head.
    if (fx - 0.25).abs() < 0.006 && (0.4..0.8).contains(&fy) {
        c = (2e-3, 2e-3, 2e-3);
    }
    if (fx - 0.25).powi(2) * 30.0 + (fy - 0.4).powi(2) * 8.0 < 0.0008 {
        c = (3.0e4, 2.0e4, 0.6e4);
    }
    c
}

/// Half float with the 3 lowest mantissa bits cleared (steps of 0.8 %, finer
/// than Radiance's RGBE): smooth areas become runs that ZIP packs tightly,
/// keeping the shipped sequences a few MB.
fn quantise(v: f32) -> f16 {
    let h = f16::from_f32(v);
    if !h.is_finite() {
        return h;
    }
    f16::from_bits(h.to_bits() & !0b111)
}

fn write(dir: &Path, frame: usize, float: bool, f: impl Fn(usize, usize) -> Rgb + Sync) {
    let mut attrs = LayerAttributes::named("");
    attrs.frames_per_second = Some((24, 1));
    // The scenes are in cd/m²: 1.0 is 1 cd/m².
    attrs.white_luminance = Some(1.0);
    attrs.software_name = Some(Text::from("eyetone make_sequences"));
    let pixels = |p: Vec2<usize>| {
        let (r, g, b) = f(p.x(), p.y());
        (quantise(r), quantise(g), quantise(b))
    };
    let path = dir.join(format!("frame.{frame:04}.exr"));
    if float {
        // f32 for scenes beyond half's 65504 (a sun disk), quantised alike.
        let px = |p: Vec2<usize>| {
            let (r, g, b) = f(p.x(), p.y());
            let q = |v: f32| f32::from_bits(v.to_bits() & !0x1fff);
            (q(r), q(g), q(b))
        };
        let layer = Layer::new((W, H), attrs, Encoding::SMALL_LOSSLESS, SpecificChannels::rgb(px));
        Image::from_layer(layer).write().non_parallel().to_file(&path).expect("write frame");
    } else {
        let layer = Layer::new((W, H), attrs, Encoding::SMALL_LOSSLESS, SpecificChannels::rgb(pixels));
        Image::from_layer(layer).write().non_parallel().to_file(&path).expect("write frame");
    }
}

fn sequence(name: &str, frames: usize, float: bool, f: impl Fn(usize, usize, usize) -> Rgb + Sync) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("sequences").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create sequence folder");
    for t in 0..frames {
        write(&dir, t + 1, float, |x, y| f(x, y, t));
    }
    println!("sequences/{name}: {frames} frames");
}

/// A real image from `../shared/corpus` as a 160 × 90 frame: centre crop to
/// 16:9, box-filtered, its log-mean set to `key_cd_m2`.
fn corpus_image(file: &str, key_cd_m2: f64) -> Vec<Rgb> {
    let out = corpus_crop(file, W, H);
    let lum = |c: &Rgb| (0.2126 * c.0 + 0.7152 * c.1 + 0.0722 * c.2).max(1e-6) as f64;
    let key = (out.iter().map(|c| lum(c).ln()).sum::<f64>() / out.len() as f64).exp();
    let k = (key_cd_m2 / key) as f32;
    out.iter().map(|&c| scale(c, k)).collect()
}

/// A real image from `../shared/corpus`, centre-cropped to the aspect of
/// `w × h` and box-filtered to it, its values as in the file.
fn corpus_crop(file: &str, w: usize, h: usize) -> Vec<Rgb> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/corpus");
    let path = root.join(file);
    let opts = eyetone::ReadOptions { nits_per_unit: Some(1.0), ..Default::default() };
    let f = eyetone::read_frame(&path, None, &opts).unwrap_or_else(|e| panic!("{e}"));
    let (fw, fh) = (f.width as f64, f.height as f64);
    let aspect = w as f64 / h as f64;
    let (cw, ch) = if fw / fh > aspect { (fh * aspect, fh) } else { (fw, fw / aspect) };
    let (x0, y0) = ((fw - cw) / 2.0, (fh - ch) / 2.0);
    let mut out = vec![(0.0f32, 0.0f32, 0.0f32); w * h];
    for y in 0..h {
        for x in 0..w {
            let (ax, bx) =
                ((x0 + cw * x as f64 / w as f64) as usize, (x0 + cw * (x + 1) as f64 / w as f64) as usize);
            let (ay, by) =
                ((y0 + ch * y as f64 / h as f64) as usize, (y0 + ch * (y + 1) as f64 / h as f64) as usize);
            let (mut s, mut n) = ([0.0f64; 3], 0.0);
            for yy in ay..by.max(ay + 1).min(f.height) {
                for xx in ax..bx.max(ax + 1).min(f.width) {
                    for (c, p) in s.iter_mut().zip(&f.rgb) {
                        *c += p[yy * f.width + xx] as f64;
                    }
                    n += 1.0;
                }
            }
            out[y * w + x] = ((s[0] / n) as f32, (s[1] / n) as f32, (s[2] / n) as f32);
        }
    }
    out
}

/// The real images the default `cargo test` needs (`tests/data/real/`, see
/// its SOURCES.md): corpus pictures centre-cropped and box-filtered to
/// 192 × 108, float, values as in the file, no calibration written.
pub const REAL_TEST_IMAGES: [(&str, &str); 6] = [
    ("goldengate", "openexr-images/Tiles/GoldenGate.exr"),
    ("carrots", "openexr-images/ScanLines/Carrots.exr"),
    ("cannon", "openexr-images/ScanLines/Cannon.exr"),
    ("vase", "radiance/test/renders/vase.hdr"),
    ("flower", "radiance/test/renders/flower.hdr"),
    ("fog", "openexr-images/MultiView/Fog.exr"),
];

fn real_test_images() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/real");
    std::fs::create_dir_all(&dir).expect("create tests/data/real");
    let (w, h) = (192, 108);
    for (name, file) in REAL_TEST_IMAGES {
        let img = corpus_crop(file, w, h);
        let px = |p: Vec2<usize>| img[p.y() * w + p.x()];
        let layer = Layer::new(
            (w, h),
            LayerAttributes::named(""),
            Encoding::SMALL_LOSSLESS,
            SpecificChannels::rgb(px),
        );
        let out = dir.join(format!("{name}.exr"));
        Image::from_layer(layer).write().non_parallel().to_file(&out).expect("write test file");
        println!("tests/data/real/{name}.exr: {w} x {h} from {file}");
    }
}

/// `tests/data/carrots-relative.exr`: the corpus' Carrots photograph (a
/// relative, scene-linear EXR with no `whiteLuminance`) box-filtered to
/// 160 pixels wide, its values unscaled and no calibration written.
fn relative_test_file() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let src = root.join("../shared/corpus/openexr-images/ScanLines/Carrots.exr");
    let opts = eyetone::ReadOptions { nits_per_unit: Some(1.0), ..Default::default() };
    let f = eyetone::read_frame(&src, None, &opts).unwrap_or_else(|e| panic!("{e}"));
    let (w, h) = (160usize, 160 * f.height / f.width);
    let k = f.width / w;
    let px = |p: Vec2<usize>| {
        let mut s = [0.0f32; 3];
        for y in p.y() * k..(p.y() + 1) * k {
            for x in p.x() * k..(p.x() + 1) * k {
                for (c, plane) in s.iter_mut().zip(&f.rgb) {
                    *c += plane[y.min(f.height - 1) * f.width + x.min(f.width - 1)];
                }
            }
        }
        let n = (k * k) as f32;
        (f16::from_f32(s[0] / n), f16::from_f32(s[1] / n), f16::from_f32(s[2] / n))
    };
    let layer =
        Layer::new((w, h), LayerAttributes::named(""), Encoding::SMALL_LOSSLESS, SpecificChannels::rgb(px));
    let out = root.join("tests/data/carrots-relative.exr");
    Image::from_layer(layer).write().non_parallel().to_file(&out).expect("write test file");
    println!("tests/data/carrots-relative.exr: {w} x {h}");
}

fn main() {
    relative_test_file();
    real_test_images();
    // Lights off: the lamp-lit room for 1 s, then everything 1000× darker for 2 s.
    sequence("lights-off", 72, false, |x, y, t| {
        let c = room(x, y);
        if t < 24 {
            c
        } else {
            scale(c, 1e-3)
        }
    });
    // Sunrise: five decades of luminance over 2 s, sky from 0.01 to 1000 cd/m²
    // (log-linear), the sun disk clearing the hills in the second half.
    sequence("sunrise", 48, true, |x, y, t| {
        let s = t as f32 / 47.0;
        let level = 1e-2 * 10f32.powf(5.0 * s);
        landscape(x, y, level, 0.75 - 0.35 * s)
    });
    // Noisy static: the room with per-frame Monte-Carlo-like noise (σ ≈ 15 %),
    // plus the odd NaN firefly and negative denoiser pixel.
    sequence("noisy-static", 48, false, |x, y, t| {
        let n = (hash(x as u64, y as u64, 1000 + t as u64) - 0.5) * 0.52;
        let c = scale(room(x, y), 1.0 + n);
        let k = hash(x as u64, y as u64, 5000 + t as u64);
        if k > 0.9998 {
            (f32::NAN, c.1, c.2)
        } else if k < 0.0002 {
            (-c.0, c.1, c.2)
        } else {
            c
        }
    });
    // Flash: a dim room (~0.5 cd/m²) lit for a single frame, 100× brighter (a lightning flash).
    sequence("flash", 48, false, |x, y, t| {
        let c = scale(room(x, y), 0.01);
        if t == 24 {
            scale(c, 100.0)
        } else {
            c
        }
    });
    // Night street: starlight, lit windows and a street lamp; faint sensor noise.
    sequence("night-street", 48, false, |x, y, t| {
        let n = 1.0 + (hash(x as u64, y as u64, 2000 + t as u64) - 0.5) * 0.04;
        scale(night(x, y), n)
    });
    // Partial lights-off: the ceiling lights go off (1000×) in one frame at
    // frame 25; the table lamp and the window stay lit.
    sequence("partial-lights-off", 72, false, |x, y, t| room_partial(x, y, if t < 24 { 1.0 } else { 1e-3 }));
    // Lights on: the same room, the ceiling lights coming on (1000×) at frame 25.
    sequence("lights-on", 72, false, |x, y, t| room_partial(x, y, if t < 24 { 1e-3 } else { 1.0 }));
    // Fast sunrise: the sky rises five decades in one second (frames 7–31),
    // with a sun disk at half float's largest value, 65504 cd/m².
    sequence("fast-sunrise", 48, false, |x, y, t| {
        let s = ((t as f32 - 6.0) / 24.0).clamp(0.0, 1.0);
        let level = 1e-2 * 10f32.powf(5.0 * s);
        let c = landscape(x, y, level, 0.75 - 0.35 * s);
        if c.0 >= 2000.0 * level * 0.999 {
            (65504.0, 65504.0, 65504.0)
        } else {
            c
        }
    });
    // Cut reel: 14 shots of 6 frames, real photographs from ../shared/corpus
    // and eyetone's own scenes, each shot panning slowly, with same-brightness
    // cuts (equal log-means) and dark-to-bright cuts between them.
    let shots: Vec<Vec<Rgb>> = vec![
        corpus_image("openexr-images/Tiles/GoldenGate.exr", 300.0),
        corpus_image("openexr-images/ScanLines/Carrots.exr", 300.0),
        (0..W * H).map(|i| night(i % W, i / W)).collect(),
        corpus_image("openexr-images/ScanLines/Cannon.exr", 800.0),
        corpus_image("radiance/test/renders/vase.hdr", 800.0),
        (0..W * H).map(|i| room(i % W, i / W)).collect(),
        corpus_image("tonemapper/data/example_images/cornell_box.exr", 30.0),
        (0..W * H).map(|i| scale(room(i % W, i / W), 1e-3)).collect(),
        corpus_image("radiance/resources/evalglare/testimage.hdr", 2000.0),
        corpus_image("radiance/test/renders/flower.hdr", 2000.0),
        (0..W * H).map(|i| landscape(i % W, i / W, 10.0, 0.5)).collect(),
        corpus_image("openexr-images/MultiView/Fog.exr", 0.05),
        corpus_image("openexr-images/Tiles/GoldenGate.exr", 0.05),
        corpus_image("openexr-images/ScanLines/Carrots.exr", 5000.0),
    ];
    sequence("cut-reel", 6 * shots.len(), false, |x, y, t| {
        // A pan of one pixel a frame, left to right, within each shot.
        let img = &shots[t / 6];
        img[y * W + (x + 5 - t % 6).min(W - 1)]
    });
    // Blink: the static room with one small indicator light (1 % of the pixels,
    // 12 × 12, ~50 cd/m² when on, brighter than the walls around it)
    // toggling 10 times in 2 s, as an indicator lamp would.
    sequence("blink", 48, false, |x, y, t| {
        let on = (t * 11 / 48) % 2 == 0;
        if (120..132).contains(&x) && (60..72).contains(&y) {
            if on {
                (150.0, 22.0, 11.0)
            } else {
                (2.0, 1.5, 1.2)
            }
        } else {
            room(x, y)
        }
    });
}
