//! `check`: it passes eyetone's own output for light transitions (content,
//! not flicker) under every temporal model, and fails, naming the frame, on
//! the same output with flicker injected.

mod util;
use std::path::Path;
use util::*;

/// Maps `name` with `--adaptation model` into `dir`; returns the output
/// pattern and the report.
fn map(dir: &Path, name: &str, model: &str) -> (String, String) {
    let out = dir.join("f.%04d.png").to_str().unwrap().to_string();
    let report = dir.join("r.json").to_str().unwrap().to_string();
    eyetone_ok(&["map", &seq(name), "-o", &out, "-q", "--report", &report, "--adaptation", model]);
    (out, report)
}

fn check(out: &str, name: &str, report: &str) -> std::process::Output {
    eyetone(&["check", out, "--input", &seq(name), "--report", report])
}

#[test]
fn transitions_pass_check_under_every_temporal_model() {
    for (name, models) in [
        ("lights-off", &["pattanaik00", "krawczyk05", "ev-speed"][..]),
        ("lights-on", &["pattanaik00", "krawczyk05", "ev-speed"]),
        ("flash", &["pattanaik00", "krawczyk05", "ev-speed"]),
        ("partial-lights-off", &["pattanaik00", "krawczyk05", "ev-speed"]),
        ("fast-sunrise", &["pattanaik00", "krawczyk05", "ev-speed"]),
        ("sunrise", &["pattanaik00", "krawczyk05", "ev-speed"]),
        ("blink", &["pattanaik00"]),
        // Cuts between real photographs, each shot a pan: the dark ground
        // beside a bright edge brightens as the edge's glare comes nearer,
        // which per-pixel M2 read as flicker (0.605 L* on the fifth shot)
        // while pixels within two cells of a moving input counted as static.
        ("cut-reel", &["pattanaik00"]),
    ] {
        for model in models {
            let d = tempfile::tempdir().unwrap();
            let (out, report) = map(d.path(), name, model);
            let o = check(&out, name, &report);
            assert!(o.status.success(), "{name} {model}: {}", String::from_utf8_lossy(&o.stderr));
        }
    }
}

/// Rewrites the 8-bit RGB PNG at `path`, moving every pixel's L* by `dl`.
fn shift_lstar(path: &Path, dl: f64) {
    shift_lstar_where(path, dl, |_, _| true)
}

/// [`shift_lstar`] of the pixels `(x, y)` that `inside` takes; the others are left.
fn shift_lstar_where(path: &Path, dl: f64, inside: impl Fn(usize, usize) -> bool) {
    let p = read_png(path);
    assert_eq!(p.channels, 3);
    let data: Vec<u8> = p
        .data
        .chunks(3)
        .enumerate()
        .flat_map(|(i, c)| {
            let dl = if inside(i % p.width, i / p.width) { dl } else { 0.0 };
            let lin: Vec<f64> = c.iter().map(|&v| eyetone::internals::colour::srgb_eotf(v)).collect();
            let y = 0.2126 * lin[0] + 0.7152 * lin[1] + 0.0722 * lin[2];
            let l = eyetone::internals::colour::lstar(y) + dl;
            // Inverse of CIE L*, then the same factor on every channel.
            let fy = (l + 16.0) / 116.0;
            let y2 =
                if fy > 6.0 / 29.0 { fy.powi(3) } else { 3.0 * (6.0f64 / 29.0).powi(2) * (fy - 4.0 / 29.0) };
            let k = if y > 0.0 { y2.max(0.0) / y } else { 0.0 };
            let add = if y > 0.0 { 0.0 } else { y2.max(0.0) };
            lin.into_iter()
                .map(move |v| (eyetone::internals::colour::srgb_oetf(v * k + add) * 255.0).round() as u8)
                .collect::<Vec<_>>()
        })
        .collect();
    let f = std::fs::File::create(path).unwrap();
    let mut e = png::Encoder::new(f, p.width as u32, p.height as u32);
    e.set_color(png::ColorType::Rgb);
    e.set_depth(png::BitDepth::Eight);
    e.write_header().unwrap().write_image_data(&data).unwrap();
}

fn failed_naming_a_frame(o: &std::process::Output) -> String {
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(1), "check must fail with 1: {err}");
    assert!(err.contains("frame"), "names the frame: {err}");
    err
}

/// The blink sequence mapped into a fresh folder, passing `check`: its
/// folder, output pattern and report.
fn passing_blink() -> (tempfile::TempDir, String, String) {
    let d = tempfile::tempdir().unwrap();
    let (out, report) = map(d.path(), "blink", "pattanaik00");
    assert!(check(&out, "blink", &report).status.success());
    (d, out, report)
}

#[test]
fn flicker_injected_into_a_passing_output_fails_check() {
    // ±2 L* on alternate frames of the static stretch after lights-on.
    let d = tempfile::tempdir().unwrap();
    let (out, report) = map(d.path(), "lights-on", "pattanaik00");
    assert!(check(&out, "lights-on", &report).status.success());
    for n in 50..=60 {
        shift_lstar(&d.path().join(format!("f.{n:04}.png")), if n % 2 == 0 { 2.0 } else { -2.0 });
    }
    let err = failed_naming_a_frame(&check(&out, "lights-on", &report));
    assert!(err.contains("GBF_jump"), "{err}");

    // A whole-frame pump of 1.5 L* following the small blinking light. The
    // eye's own response to the blink (0.6 L* on the frame's mean) is what
    // the run's curve explains, so what is left is the pump: over GBF_jump's
    // 1 L* (a global pump is GBF's to find; M2 reads pixels).
    let (d, out, report) = passing_blink();
    for t in 0..48usize {
        if (t * 11 / 48) % 2 == 0 {
            shift_lstar(&d.path().join(format!("f.{:04}.png", t + 1)), 1.5);
        }
    }
    let err = failed_naming_a_frame(&check(&out, "blink", &report));
    assert!(err.contains("GBF_jump") && err.contains("worst at frame"), "{err}");
}

/// Render noise moves every input pixel, so M2 has none to measure: the
/// table reads - and `check` says why, rather than passing as if measured.
#[test]
fn check_says_when_m2_could_not_be_measured() {
    let d = tempfile::tempdir().unwrap();
    let (out, report) = map(d.path(), "noisy-static", "pattanaik00");
    let o = check(&out, "noisy-static", &report);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("| - |"), "M2 reads -");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("note: M2 is not measured where it reads -"), "{err}");
    // Where M2 is measured, no such note.
    let (_d, out, report) = passing_blink();
    let err = String::from_utf8_lossy(&check(&out, "blink", &report).stderr).to_string();
    assert!(!err.contains("M2 is not measured"), "{err}");
}

/// A light's own glare moving is not flicker, so M2 leaves out the pixels
/// within two foveal cells of an input change; flicker beyond them still
/// fails. The blinking light (x 120–131, y 60–71 of 160 × 90) and ±2 L* on
/// alternate frames of a 40-pixel patch in the far corner (an eighth of the
/// frame, as M2 is a 95th percentile): M2 alone sees it (the frame's mean
/// moves by 0.2 L*).
#[test]
fn local_flicker_away_from_a_moving_light_fails_check() {
    let (d, out, report) = passing_blink();
    for n in 1..=48 {
        let dl = if n % 2 == 0 { 2.0 } else { -2.0 };
        shift_lstar_where(&d.path().join(format!("f.{n:04}.png")), dl, |x, y| {
            (4..44).contains(&x) && (4..44).contains(&y)
        });
    }
    let err = failed_naming_a_frame(&check(&out, "blink", &report));
    assert!(err.contains("M2") && err.contains("frames 1-48"), "{err}");
}

/// Render noise moves every pixel's input, so M2 has no static pixel; with
/// the run's report the curve explains the noise's own wobble of the mean
/// (0.15 L* of GBF_jump without it), and ±0.7 L* on alternate frames is
/// found.
#[test]
fn flicker_on_a_noisy_render_is_found_with_the_report() {
    let d = tempfile::tempdir().unwrap();
    let (out, report) = map(d.path(), "noisy-static", "pattanaik00");
    assert!(check(&out, "noisy-static", &report).status.success());
    for n in 20..=30 {
        shift_lstar(&d.path().join(format!("f.{n:04}.png")), if n % 2 == 0 { 0.7 } else { -0.7 });
    }
    let err = failed_naming_a_frame(&check(&out, "noisy-static", &report));
    assert!(err.contains("GBF_jump"), "{err}");
}
