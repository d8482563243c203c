//! `check` on the eye's own flash: flashes made here (1–3 frames, 10× to
//! 1000×, 5 to 50 % of the frame lit, three sizes, three adaptation models)
//! pass, because with the run's report a static pixel's change through the
//! run's own tone curve is the eye's, not flicker; flicker injected into the
//! same output still fails, naming its frame.

mod util;
use std::path::Path;
use util::*;

const FRAMES: usize = 48;
/// The first frame of the flash (1-based).
const FLASH_AT: usize = 16;

fn hash(a: usize, b: usize) -> f32 {
    let mut z =
        (a as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (b as u64).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z ^= z >> 31;
    z = z.wrapping_mul(0xD6E8_FEB8_6659_FD93);
    ((z >> 40) as f32) / (1u64 << 24) as f32
}

/// A dim textured room (about 5–25 cd/m²) whose "reflecting surfaces"
/// (blocks of an eighth of the height, `area` of the frame) are lit `k`×
/// for `len` frames from [`FLASH_AT`].
struct Flash {
    size: (usize, usize),
    len: usize,
    k: f32,
    area: f32,
}

impl Flash {
    fn lit(&self, x: usize, y: usize) -> bool {
        let b = (self.size.1 / 8).max(2);
        hash(x / b, y / b) < self.area
    }

    fn write(&self, dir: &Path) -> String {
        let (w, h) = self.size;
        for t in 1..=FRAMES {
            let on = (FLASH_AT..FLASH_AT + self.len).contains(&t);
            write_exr(&dir.join(format!("in.{t:04}.exr")), w, h, |x, y| {
                let v = 5.0 + 20.0 * hash(x / 3, y / 3 + 7919);
                let v = if on && self.lit(x, y) { v * self.k } else { v };
                (v, 0.9 * v, 0.8 * v)
            });
        }
        dir.join("in.%04d.exr").to_string_lossy().into_owned()
    }
}

/// Maps the flash with `model`; returns (input, output, report).
fn mapped(dir: &Path, f: &Flash, model: &str) -> (String, String, String) {
    let input = f.write(dir);
    let out = dir.join("f.%04d.png").to_string_lossy().into_owned();
    let report = dir.join("r.json").to_string_lossy().into_owned();
    eyetone_ok(&["map", &input, "-o", &out, "-q", "--report", &report, "--adaptation", model]);
    (input, out, report)
}

fn check(input: &str, out: &str, report: &str) -> std::process::Output {
    eyetone(&["check", out, "--input", input, "--report", report])
}

const MODELS: [&str; 3] = ["pattanaik00", "krawczyk05", "ev-speed"];

#[test]
fn every_flash_passes_check_at_160_by_90() {
    let mut failed = Vec::new();
    let mut n = 0;
    for len in [1, 2, 3] {
        for k in [10.0, 100.0, 1000.0] {
            for area in [0.05, 0.2, 0.5] {
                for model in MODELS {
                    let d = tempfile::tempdir().unwrap();
                    let f = Flash { size: (160, 90), len, k, area };
                    let (input, out, report) = mapped(d.path(), &f, model);
                    let o = check(&input, &out, &report);
                    n += 1;
                    if !o.status.success() {
                        let e = String::from_utf8_lossy(&o.stderr).trim().to_string();
                        failed.push(format!("{len} frames {k}x {area} {model}: {e}"));
                    }
                }
            }
        }
    }
    assert!(failed.is_empty(), "{} of {n} flashes fail check:\n{}", failed.len(), failed.join("\n"));
}

/// Moves the L* of the pixels of the 8-bit PNG at `path` that `inside`
/// takes by `dl` (through sRGB and L*, hue kept).
fn shift_lstar_where(path: &Path, dl: f64, inside: impl Fn(usize, usize) -> bool) {
    let p = read_png(path);
    let lin = eyetone::internals::colour::srgb_eotf;
    let mut data: Vec<u8> = p.data.iter().map(|&v| (v * 255.0).round() as u8).collect();
    for (i, px) in data.chunks_mut(3).enumerate() {
        if !inside(i % p.width, i / p.width) {
            continue;
        }
        let rgb = [lin(px[0] as f64 / 255.0), lin(px[1] as f64 / 255.0), lin(px[2] as f64 / 255.0)];
        let y = 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2];
        let l = eyetone::internals::colour::lstar(y);
        let target = ((l + dl).clamp(0.0, 100.0) + 16.0) / 116.0;
        let y2 = if target > 6.0 / 29.0 {
            target.powi(3)
        } else {
            (target - 16.0 / 116.0) * 3.0 * (6.0f64 / 29.0).powi(2)
        };
        let k = if y > 0.0 { y2 / y } else { 1.0 };
        for (c, v) in px.iter_mut().zip(rgb) {
            *c = (eyetone::internals::colour::srgb_oetf((v * k).clamp(0.0, 1.0)) * 255.0).round() as u8;
        }
    }
    let f = std::fs::File::create(path).unwrap();
    let mut e = png::Encoder::new(f, p.width as u32, p.height as u32);
    e.set_color(png::ColorType::Rgb);
    e.set_depth(png::BitDepth::Eight);
    e.write_header().unwrap().write_image_data(&data).unwrap();
}

fn failed_naming(o: &std::process::Output, frames: std::ops::RangeInclusive<usize>, what: &str) {
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(1), "{what}: check must fail: {err}");
    let named =
        frames.clone().any(|f| err.contains(&format!("frame {f})")) || err.contains(&format!("frame {f} ")));
    assert!(named || err.contains("frames 1-48"), "{what}: names a frame in {frames:?}: {err}");
}

#[test]
fn flicker_injected_into_a_flash_still_fails_naming_its_frame() {
    let png = |d: &Path, n: usize| d.join(format!("f.{n:04}.png"));
    for model in MODELS {
        // The flash lights the right half only, so the left is far from it.
        let f = Flash { size: (320, 180), len: 2, k: 100.0, area: 0.2 };
        let lit_right = |d: &Path| {
            let (w, h) = f.size;
            for t in 1..=FRAMES {
                let on = (FLASH_AT..FLASH_AT + f.len).contains(&t);
                write_exr(&d.join(format!("in.{t:04}.exr")), w, h, |x, y| {
                    let v = 5.0 + 20.0 * hash(x / 3, y / 3 + 7919);
                    let v = if on && x > w / 2 && f.lit(x, y) { v * f.k } else { v };
                    (v, 0.9 * v, 0.8 * v)
                });
            }
        };
        let run = |d: &Path| {
            lit_right(d);
            let (input, out, report) = (
                d.join("in.%04d.exr").to_string_lossy().into_owned(),
                d.join("f.%04d.png").to_string_lossy().into_owned(),
                d.join("r.json").to_string_lossy().into_owned(),
            );
            eyetone_ok(&["map", &input, "-o", &out, "-q", "--report", &report, "--adaptation", model]);
            assert!(check(&input, &out, &report).status.success(), "{model}: the flash itself passes");
            (input, out, report)
        };
        // ±2 L* on alternate frames of the static stretch after the recovery.
        let d = tempfile::tempdir().unwrap();
        let (input, out, report) = run(d.path());
        for n in 36..=44 {
            shift_lstar_where(&png(d.path(), n), if n % 2 == 0 { 2.0 } else { -2.0 }, |_, _| true);
        }
        failed_naming(&check(&input, &out, &report), 36..=44, &format!("{model}: ±2 L* alternate frames"));
        // A 1 L* pump, every other pair of frames, in a corner far from the flash.
        let d = tempfile::tempdir().unwrap();
        let (input, out, report) = run(d.path());
        for n in 1..=FRAMES {
            if (n / 2) % 2 == 0 {
                shift_lstar_where(&png(d.path(), n), 1.0, |x, y| x < 90 && y < 90);
            }
        }
        failed_naming(&check(&input, &out, &report), 1..=FRAMES, &format!("{model}: 1 L* pump in a corner"));
        // A 0.5 L* one-frame spike during the recovery. It is half the
        // default GBF_jump limit, so it is asked for with a limit of 0.4 L*,
        // which the recovery itself meets: what the curve leaves of it is
        // rounding.
        let d = tempfile::tempdir().unwrap();
        let (input, out, report) = run(d.path());
        let strict = |input: &str, out: &str, report: &str| {
            eyetone(&["check", out, "--input", input, "--report", report, "--max-gbf-jump", "0.4"])
        };
        assert!(strict(&input, &out, &report).status.success(), "{model}: the recovery meets 0.4 L*");
        let spike = FLASH_AT + f.len + 4;
        shift_lstar_where(&png(d.path(), spike), 0.5, |_, _| true);
        failed_naming(&strict(&input, &out, &report), spike..=spike + 1, &format!("{model}: 0.5 L* spike"));
    }
}

#[test]
fn flashes_pass_check_at_320_by_180_and_at_1080p() {
    let mut failed = Vec::new();
    let mut cases: Vec<(Flash, &str)> = Vec::new();
    for len in [1, 3] {
        for k in [10.0, 1000.0] {
            for area in [0.05, 0.5] {
                for model in MODELS {
                    cases.push((Flash { size: (320, 180), len, k, area }, model));
                }
            }
        }
    }
    cases.push((Flash { size: (1920, 1080), len: 2, k: 100.0, area: 0.2 }, "pattanaik00"));
    for (f, model) in &cases {
        let d = tempfile::tempdir().unwrap();
        let (input, out, report) = mapped(d.path(), f, model);
        let o = check(&input, &out, &report);
        if !o.status.success() {
            let e = String::from_utf8_lossy(&o.stderr).trim().to_string();
            failed.push(format!("{:?} {} frames {}x {} {model}: {e}", f.size, f.len, f.k, f.area));
        }
    }
    assert!(
        failed.is_empty(),
        "{} of {} flashes fail check:\n{}",
        failed.len(),
        cases.len(),
        failed.join("\n")
    );
}
