//! Cut detection that light changes and moving things do not fool: light
//! transitions made here (not the shipped sequences), on synthetic rooms
//! and on real photographs (`tests/data/real`), none of which may be taken
//! for a cut; and cuts between every pair of real images, all of which
//! must be found.

mod util;
use eyetone::{read_frame, Analyser, Chromaticities, Config, Frame, Planner, ReadOptions};
use std::path::Path;

const W: usize = 192;
const H: usize = 108;

type Image = Vec<[f32; 3]>;

fn hash(a: u64, b: u64) -> f32 {
    let mut z = a.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ b.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z ^= z >> 31;
    z = z.wrapping_mul(0xD6E8_FEB8_6659_FD93);
    ((z >> 40) as f32) / (1u64 << 24) as f32
}

/// A room: walls with panels, a floor, a window and a lamp, `w` pixels wide
/// (wider than the frame, for pans).
fn room(w: usize) -> Image {
    (0..w * H)
        .map(|i| {
            let (x, y) = ((i % w) as f32 / W as f32, (i / w) as f32 / H as f32);
            let panel = if ((x * 7.0).fract() < 0.08) || ((y * 5.0).fract() < 0.08) { 0.4 } else { 1.0 };
            let v = if y > 0.72 { 0.35 * (0.8 + 0.2 * (x * 50.0).sin()) } else { 0.7 * panel };
            let mut c = [v * 40.0, v * 36.0, v * 30.0];
            if (0.6..0.8).contains(&(x % 1.3)) && (0.15..0.5).contains(&y) {
                c = [30.0, 35.0, 45.0];
            }
            if ((x % 1.3) - 0.25).abs() < 0.02 && (y - 0.4).abs() < 0.04 {
                c = [2e4, 1.8e4, 1.4e4];
            }
            c
        })
        .collect()
}

/// A real picture shipped in `tests/data/real` (see its SOURCES.md): a
/// corpus image centre-cropped and box-filtered to `W × H`, read at
/// 1.0 = 100 cd/m².
fn real(name: &str) -> Image {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/real").join(format!("{name}.exr"));
    let f = read_frame(&path, None, &ReadOptions { nits_per_unit: Some(100.0), ..Default::default() })
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!((f.width, f.height), (W, H), "{}", path.display());
    (0..W * H).map(|i| [f.rgb[0][i], f.rgb[1][i], f.rgb[2][i]]).collect()
}

fn scaled(img: &Image, k: impl Fn(usize, usize) -> f32) -> Image {
    img.iter().enumerate().map(|(i, c)| c.map(|v| v * k(i % W, i / W))).collect()
}

/// The frames of a sequence where eyetone (default options) starts a
/// shot, and the largest cut score after the first frame.
fn scored(frames: &[Image]) -> (Vec<usize>, f64) {
    let an = Analyser::new(W, H, 40.0);
    let mut p = Planner::new(&Config::default(), an.view.clone());
    let (mut out, mut hi) = (Vec::new(), 0.0f64);
    for (t, img) in frames.iter().enumerate() {
        let planes = [0, 1, 2].map(|c| img.iter().map(|px| px[c]).collect::<Vec<f32>>());
        let f = Frame::from_rgb(Some(t as i64), "t".into(), W, H, planes, &Chromaticities::REC709, 1.0);
        let plan = p.plan(&an.analyse(&f), 1.0 / 24.0);
        if plan.cut {
            out.push(t);
        }
        if t > 0 {
            hi = hi.max(plan.cut_score);
        }
    }
    (out, hi)
}

/// Light transitions: (name, frames). None of them is a cut.
fn transitions() -> Vec<(String, Vec<Image>)> {
    let wide = room(W + 48);
    let crop = |img: &Image, dx: usize| -> Image {
        (0..W * H).map(|i| img[(i / W) * (W + 48) + i % W + dx]).collect()
    };
    let base = crop(&wide, 0);
    let t48 = 0..48usize;
    let mut v: Vec<(String, Vec<Image>)> = vec![
        (
            "lights off 1000x".into(),
            t48.clone().map(|t| scaled(&base, |_, _| if t < 24 { 1.0 } else { 1e-3 })).collect(),
        ),
        (
            "partial lights off (window stays)".into(),
            t48.clone()
                .map(|t| {
                    scaled(&base, |x, y| {
                        if t < 24 || ((0.6..0.8).contains(&(x as f32 / W as f32)) && y < H / 2) {
                            1.0
                        } else {
                            1e-3
                        }
                    })
                })
                .collect(),
        ),
        (
            "lights on 1000x".into(),
            t48.clone().map(|t| scaled(&base, |_, _| if t < 24 { 1e-3 } else { 1.0 })).collect(),
        ),
        (
            "dimmer ramp".into(),
            t48.clone().map(|t| scaled(&base, |_, _| 10f32.powf(-3.0 * t as f32 / 47.0))).collect(),
        ),
        (
            "flash".into(),
            t48.clone().map(|t| scaled(&base, |_, _| if t == 24 { 1.0 } else { 0.01 })).collect(),
        ),
        (
            "strobe".into(),
            t48.clone().map(|t| scaled(&base, |_, _| if t % 2 == 0 { 1.0 } else { 0.1 })).collect(),
        ),
        (
            "pan during a lights-off".into(),
            t48.clone().map(|t| scaled(&crop(&wide, t), |_, _| if t < 24 { 1.0 } else { 1e-3 })).collect(),
        ),
        (
            "noise with fireflies".into(),
            t48.clone()
                .map(|t| {
                    scaled(&base, |x, y| {
                        let h = hash((y * W + x) as u64, t as u64);
                        if h > 0.998 {
                            1e3
                        } else {
                            0.74 + 0.52 * h
                        }
                    })
                })
                .collect(),
        ),
        (
            "zones switching on one by one".into(),
            t48.clone()
                .map(|t| scaled(&base, |x, _| if t >= 8 * (1 + 3 * x / W) { 1.0 } else { 1e-2 }))
                .collect(),
        ),
        (
            "a shadow sweeping across".into(),
            t48.clone().map(|t| scaled(&base, |x, _| if x < t * W / 47 { 0.05 } else { 1.0 })).collect(),
        ),
    ];
    // Things that move fast over a still background: a ball over black
    // (as OpenEXR's Beachball), a lamp crossing a dark room, a fast pan.
    let ball = |t: usize| -> Image {
        let (cx, cy, r) = (20.0 + 6.0 * t as f32, 30.0 + 1.2 * t as f32, 18.0 + 0.2 * t as f32);
        (0..W * H)
            .map(|i| {
                let (dx, dy) = ((i % W) as f32 - cx, (i / W) as f32 - cy);
                if dx * dx + dy * dy > r * r {
                    return [0.0; 3];
                }
                // Coloured segments that turn as the ball rolls.
                let seg = ((dy.atan2(dx) + 0.3 * t as f32).rem_euclid(std::f32::consts::TAU) / 1.05) as usize;
                [
                    [0.9, 0.1, 0.1],
                    [0.9, 0.9, 0.9],
                    [0.2, 0.3, 0.9],
                    [0.9, 0.9, 0.2],
                    [0.1, 0.8, 0.2],
                    [0.9, 0.3, 0.8],
                ][seg % 6]
                    .map(|v: f32| 200.0 * v)
            })
            .collect()
    };
    v.push(("a ball rolling fast over black".into(), t48.clone().map(ball).collect()));
    let dark = scaled(&base, |_, _| 1e-2);
    v.push((
        "a lamp crossing a dark room".into(),
        t48.clone()
            .map(|t| {
                let mut f = dark.clone();
                let (lx, ly) = (4 + 3 * t, 20 + t);
                for y in ly..ly + 3 {
                    for x in lx..lx + 3 {
                        f[y * W + x] = [2000.0, 1800.0, 1500.0];
                    }
                }
                f
            })
            .collect(),
    ));
    let wall = room(W + 660);
    v.push((
        "a fast pan over a textured wall".into(),
        t48.clone()
            .map(|t| (0..W * H).map(|i| wall[(i / W) * (W + 660) + i % W + 14 * t]).collect())
            .collect(),
    ));
    for what in ["goldengate", "carrots", "vase"] {
        let img = real(what);
        v.push((
            format!("{what}: exposure drop 1000x"),
            t48.clone().map(|t| scaled(&img, |_, _| if t < 24 { 1.0 } else { 1e-3 })).collect(),
        ));
        v.push((
            format!("{what}: sunrise over 5 decades"),
            t48.clone().map(|t| scaled(&img, |_, _| 10f32.powf(5.0 * t as f32 / 47.0 - 4.0))).collect(),
        ));
        v.push((
            format!("{what}: left half dims 100x"),
            t48.clone().map(|t| scaled(&img, |x, _| if t >= 24 && x < W / 2 { 0.01 } else { 1.0 })).collect(),
        ));
    }
    v
}

#[test]
fn light_transitions_are_not_cuts() {
    let set = transitions();
    assert_eq!(set.len(), 22, "{} transitions", set.len());
    let mut false_cuts = Vec::new();
    for (name, frames) in &set {
        let (c, hi) = scored(frames);
        eprintln!("{name}: highest cut score {hi:.2}");
        if !c.is_empty() {
            false_cuts.push(format!("{name}: {c:?}"));
        }
    }
    assert!(false_cuts.is_empty(), "taken for cuts: {false_cuts:?}");
}

#[test]
fn cuts_between_real_images_are_found() {
    let files = ["goldengate", "carrots", "cannon", "vase", "flower", "fog"];
    let images: Vec<Image> = files.iter().map(|f| real(f)).collect();
    let mut missed = Vec::new();
    let mut n = 0;
    for (i, a) in images.iter().enumerate() {
        for (j, b) in images.iter().enumerate() {
            if i == j {
                continue;
            }
            // Same brightness and 1000x apart: four frames of each.
            for k in [1.0f32, 1e-3] {
                let frames: Vec<Image> =
                    (0..8).map(|t| if t < 4 { a.clone() } else { scaled(b, |_, _| k) }).collect();
                n += 1;
                let (c, score) = scored(&frames);
                eprintln!("{} -> {} (x{k}): cut score {score:.2}", files[i], files[j]);
                if c != vec![4] {
                    missed.push(format!("{} -> {} (x{k}): {c:?}", files[i], files[j]));
                }
            }
        }
    }
    assert!(missed.is_empty(), "{} of {n} cuts wrong: {missed:?}", missed.len());
}

/// The shipped sequences, mapped by the binary: the cut reel's cuts, and
/// no light change taken for one.
fn cut_report(name: &str) -> serde_json::Value {
    util::map_and_measure(name, &[], false).0
}

#[test]
fn the_cut_reel_has_its_thirteen_cuts_and_nothing_else() {
    let r = cut_report("cut-reel");
    let cuts: Vec<i64> = r["cuts"].as_array().unwrap().iter().map(|c| c.as_i64().unwrap()).collect();
    let want: Vec<i64> = (1..14).map(|k| 6 * k + 1).collect();
    assert_eq!(cuts, want);
}

#[test]
fn light_changes_are_never_cuts() {
    for name in [
        "lights-off",
        "partial-lights-off",
        "lights-on",
        "fast-sunrise",
        "sunrise",
        "flash",
        "blink",
        "noisy-static",
    ] {
        let r = cut_report(name);
        assert_eq!(r["cuts"].as_array().unwrap().len(), 0, "{name}: {}", r["cuts"]);
        let worst = r["frames"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f["cut_score"].as_f64().unwrap())
            .fold(0.0, f64::max);
        // Margin under the threshold (0.7): the partial lights-off scores 0.56.
        assert!(worst < 0.6, "{name}: cut score {worst}");
    }
}
