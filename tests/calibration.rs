//! Calibration: a relative EXR (no `whiteLuminance`) is read as 1.0 = 100
//! cd/m² and the run says so; a calibrated one keeps its meaning;
//! `--nits-per-unit` beats both.

mod util;
use serde_json::Value;
use std::path::Path;
use util::*;

fn relative() -> String {
    root().join("tests/data/carrots-relative.exr").to_string_lossy().into()
}

/// Maps `input` to one PNG in `dir` with `extra`; returns stderr and the report.
fn map(dir: &Path, input: &str, name: &str, extra: &[&str]) -> (String, Value) {
    let out = dir.join(format!("{name}.png"));
    let report = dir.join(format!("{name}.json"));
    let mut args =
        vec!["map", input, "-o", out.to_str().unwrap(), "-q", "--report", report.to_str().unwrap()];
    args.extend_from_slice(extra);
    let o = eyetone_ok(&args);
    (
        String::from_utf8_lossy(&o.stderr).into(),
        serde_json::from_slice(&std::fs::read(report).unwrap()).unwrap(),
    )
}

#[test]
fn a_relative_photograph_looks_right_by_default_and_the_run_says_so() {
    let d = tempfile::tempdir().unwrap();
    let (err, r) = map(d.path(), &relative(), "default", &[]);
    let (l, c) = lstar_chroma(&d.path().join("default.png"));
    eprintln!("relative file: mean L* {l:.1}, chroma {c:.2}");
    assert!((30.0..=70.0).contains(&l), "mean L* {l}");
    let (_, _) = map(d.path(), &relative(), "hundred", &["--nits-per-unit", "100"]);
    let (_, c100) = lstar_chroma(&d.path().join("hundred.png"));
    assert!((c / c100 - 1.0).abs() <= 0.2, "chroma {c} against {c100} at 100 cd/m² per unit");
    // Under the old default (1 cd/m² per unit) the same file came out a grey dusk.
    let (_, _) = map(d.path(), &relative(), "one", &["--nits-per-unit", "1"]);
    let (l1, c1) = lstar_chroma(&d.path().join("one.png"));
    eprintln!("at 100: chroma {c100:.2}; at 1: mean L* {l1:.1}, chroma {c1:.2}");
    assert!(c1 < 0.8 * c && l1 < l, "at 1 cd/m² per unit: L* {l1}, chroma {c1}");
    // Said once, with the assumption and the way to change it; and recorded.
    assert_eq!(err.matches("has no calibration").count(), 1, "{err}");
    assert!(err.contains("100 cd/m²") && err.contains("--nits-per-unit"), "{err}");
    assert_eq!(r["calibration"]["source"], "assumed");
    assert_eq!(r["calibration"]["nits_per_unit"], 100.0);
}

#[test]
fn the_files_calibration_is_used_and_the_option_beats_it() {
    // The shipped frames carry whiteLuminance = 1.
    let frame = root().join("sequences/lights-off/frame.0001.exr").to_string_lossy().to_string();
    let d = tempfile::tempdir().unwrap();
    let (err, r) = map(d.path(), &frame, "file", &[]);
    assert!(!err.contains("no calibration"), "{err}");
    assert_eq!(r["calibration"]["source"], "file");
    assert_eq!(r["calibration"]["nits_per_unit"], 1.0);
    let (_, r1) = map(d.path(), &frame, "one", &["--nits-per-unit", "1"]);
    assert_eq!(r1["calibration"]["source"], "option");
    let bytes = |n: &str| std::fs::read(d.path().join(format!("{n}.png"))).unwrap();
    assert!(bytes("file") == bytes("one"), "whiteLuminance 1 and --nits-per-unit 1 give the same bytes");
    let (_, r100) = map(d.path(), &frame, "hundred", &["--nits-per-unit", "100"]);
    assert_eq!(r100["calibration"]["nits_per_unit"], 100.0);
    assert!(bytes("file") != bytes("hundred"), "--nits-per-unit beats the attribute");
}

#[test]
fn the_first_frame_decides_the_calibration_of_a_sequence() {
    use exr::prelude::*;
    let d = tempfile::tempdir().unwrap();
    for (n, white) in [(1, Some(1.0f32)), (2, Some(4.0)), (3, None)] {
        let mut attrs = LayerAttributes::named("");
        attrs.white_luminance = white;
        let px = |p: Vec2<usize>| (5.0 + p.x() as f32, 4.0 + p.y() as f32, 3.0f32);
        let layer = Layer::new((16, 9), attrs, Encoding::SMALL_LOSSLESS, SpecificChannels::rgb(px));
        Image::from_layer(layer).write().to_file(d.path().join(format!("f.{n:04}.exr"))).unwrap();
    }
    let input = d.path().join("f.%04d.exr");
    let out = d.path().join("o.%04d.png");
    let report = d.path().join("r.json");
    let o = eyetone_ok(&[
        "map",
        input.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "-q",
        "--report",
        report.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    let r: Value = serde_json::from_slice(&std::fs::read(report).unwrap()).unwrap();
    assert_eq!(r["calibration"]["nits_per_unit"], 1.0);
    assert_eq!(r["calibration"]["disagreeing_frames"], serde_json::json!([2, 3]));
    assert!(err.contains("2 frame(s) carry another calibration") && err.contains("2, 3"), "{err}");
    // Every frame was read at the first's: frames 1 and 2 hold the same values.
    assert_eq!(r["frames"][0]["log_mean_cd_m2"], r["frames"][1]["log_mean_cd_m2"]);
}

#[test]
fn radiance_pictures_are_179_lm_per_w_with_their_exposure_divided_out() {
    use eyetone::{read_frame, CalibrationSource, ReadOptions};
    // Two 4 × 2 flat RGBE pictures: the same mantissas, one with exponents
    // one higher and EXPOSURE=2 (a picture brightened twofold by pfilt).
    let d = tempfile::tempdir().unwrap();
    let write = |name: &str, exposure: Option<&str>, e: u8| {
        let mut b = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n".to_vec();
        if let Some(x) = exposure {
            b.extend_from_slice(format!("EXPOSURE={x}\n").as_bytes());
        }
        b.extend_from_slice(b"\n-Y 2 +X 4\n");
        for i in 0..8u8 {
            b.extend_from_slice(&[100 + i, 80, 60 + 2 * i, e]);
        }
        let p = d.path().join(name);
        std::fs::write(&p, b).unwrap();
        p
    };
    let (bright, plain) = (write("a.hdr", Some("2"), 129), write("b.hdr", None, 128));
    let a = read_frame(&bright, None, &ReadOptions::default()).unwrap();
    let b = read_frame(&plain, None, &ReadOptions::default()).unwrap();
    assert_eq!(a.calibration.source, CalibrationSource::File);
    assert_eq!(a.calibration.nits_per_unit, 179.0);
    assert_eq!(a.lum_cd_m2, b.lum_cd_m2, "EXPOSURE divided out");
    // 179 cd/m² per unit of Radiance's luminance, (m + 0.5)/256 · 2^(e − 128).
    let y = |r: f64, g: f64, bl: f64| {
        let v = |m: f64| (m + 0.5) / 256.0;
        let m = eyetone::Chromaticities::RADIANCE.rgb_to_xyz();
        m[1][0] * v(r) + m[1][1] * v(g) + m[1][2] * v(bl)
    };
    assert!(
        (b.lum_cd_m2[0] as f64 / (179.0 * y(100.0, 80.0, 60.0)) - 1.0).abs() < 1e-5,
        "{}",
        b.lum_cd_m2[0]
    );
    let opt =
        read_frame(&plain, None, &ReadOptions { nits_per_unit: Some(1.0), ..Default::default() }).unwrap();
    assert_eq!(opt.calibration.source, CalibrationSource::Option);
    assert!((b.lum_cd_m2[3] / opt.lum_cd_m2[3] - 179.0).abs() < 1e-3);
}
