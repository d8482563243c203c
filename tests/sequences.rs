//! eyetone's own output on the shipped sequences, measured with its flicker
//! metrics (binary level, default settings unless stated).

mod util;
use serde_json::Value;
use util::*;

/// Maps `name` with `extra` options, measures it, returns the flicker JSON.
fn run(name: &str, extra: &[&str]) -> Value {
    map_and_measure(name, extra, true).1
}

fn shot(m: &Value, key: &str) -> f64 {
    m["shots"][0][key].as_f64().unwrap_or_else(|| panic!("{key} missing: {}", m["shots"][0]))
}

#[test]
fn lights_off_drops_on_the_drop_frame_then_rises_monotonically() {
    let m = run("lights-off", &[]);
    let b: Vec<f64> =
        m["frames"].as_array().unwrap().iter().map(|f| f["mean_lstar"].as_f64().unwrap()).collect();
    assert_eq!(b.len(), 72);
    // Frame 25 (index 24) is the first dark frame.
    assert!(b[24] < b[23] - 20.0, "no drop: {} → {}", b[23], b[24]);
    assert!(b[24] < 1.0, "the eye is blinded on the drop frame: {}", b[24]);
    // Monotone to 0.01 L* (a JND is ~0.5 L*): at L* ≈ 0.06, while the range
    // of the smoothed histogram eases toward the dark frame's, the mean can
    // dip by ~0.0001 L* (measured at frame 47 with pcond's 1° cell edges).
    for t in 25..72 {
        assert!(b[t] >= b[t - 1] - 0.01, "darkened at frame {}: {} → {}", t + 1, b[t - 1], b[t]);
    }
    assert!(b[71] > b[24] + 0.2, "detail comes back: {} → {}", b[24], b[71]);
}

/// The tone curve's jitter (M4) stays under one JND on a lights-off, a
/// sunrise and the flash's recovery.
#[test]
fn the_curve_moves_smoothly_through_every_transition() {
    for name in ["lights-off", "sunrise", "flash"] {
        let m = run(name, &[]);
        assert!(shot(&m, "m4") <= 1.0, "{name}: M4 {}", shot(&m, "m4"));
    }
}

/// The rod-to-cone hand-over shortens the eye's lag during a steady sunrise
/// (Krawczyk's τ falls from 0.4 to 0.1 s, Pattanaik's slower rods give way
/// to the cones), so the displayed model darkens for a few frames while the
/// scene brightens. M3 leaves those frames out because the report shows the
/// eye outrunning the scene; only those frames may reverse.
#[test]
fn the_sunrise_darkens_only_where_the_eye_outruns_it() {
    for model in ["pattanaik00", "krawczyk05"] {
        let m = run("sunrise", &["--adaptation", model]);
        assert_eq!(shot(&m, "m3"), 0.0, "{model}: reversals at {}", m["shots"][0]["m3_frames"]);
        let col = |k: &str| -> Vec<f64> {
            m["frames"].as_array().unwrap().iter().map(|f| f[k].as_f64().unwrap()).collect()
        };
        let (input, output) = (col("input_key_ev"), col("output_key_ev"));
        let (level, eye) = (col("input_level_ev"), col("adaptation_ev"));
        let raw = eyetone::internals::metrics::reversals(&input, &output, None).1;
        assert!(!raw.is_empty(), "{model}: no hand-over reversal left to explain");
        for t in raw {
            let outran = (eye[t] - eye[t - 1]) - (level[t] - level[t - 1]);
            assert!(outran > 0.0, "{model} frame index {t}: darkens while the eye lags by more");
            let a_cd_m2 = eye[t].exp2();
            assert!(
                (4e-3..4.0).contains(&a_cd_m2),
                "{model}: reversal outside the mesopic range, A = {a_cd_m2}"
            );
        }
    }
}

#[test]
fn noisy_static_holds_still_and_per_frame_mapping_does_not() {
    // The output as it is, without the input to explain it by: a
    // per-frame mapping's curve follows the noise, and its own report would
    // explain that away (M4 is the curve's own measure).
    let raw = |extra: &[&str]| map_and_measure("noisy-static", extra, false).1;
    let m = raw(&[]);
    let hf = shot(&m, "gbf_hf");
    assert!(hf <= 0.1, "GBF_hf {hf}");
    assert!(shot(&m, "m4") <= 1.0);
    let none = raw(&["--adaptation", "none"]);
    let hf_none = shot(&none, "gbf_hf");
    assert!(hf_none >= 2.0 * hf, "per-frame mapping should flicker more: {hf_none} vs {hf}");
}

#[test]
fn a_small_blinking_light_does_not_pump_the_frame() {
    let m = run("blink", &[]);
    assert!(shot(&m, "gbf_hf") <= 0.5, "GBF_hf {}", shot(&m, "gbf_hf"));
    let m2 = shot(&m, "m2");
    assert!(m2 <= 0.5, "M2 {m2}");
    // Static: every pixel of 160 × 90 but the 12 × 12 light and the two
    // foveal cells (8 pixels) around it, where its glare blinks with it.
    assert_eq!(m["shots"][0]["m2_pixels"].as_u64(), Some(160 * 90 - 28 * 28), "static pixels");
    // The cells are the run's (its report's field of view): at 20° they are
    // 8.2 pixels tall, so two of them reach 17 pixels around the light.
    let narrow = run("blink", &["--fov", "20"]);
    assert_eq!(narrow["shots"][0]["m2_pixels"].as_u64(), Some(160 * 90 - 46 * 46), "static pixels at 20°");
    assert!(shot(&m, "m4") <= 1.0, "M4 {}", shot(&m, "m4"));
}

#[test]
fn the_flash_dazzles_without_strobing_the_curve() {
    // Frame 25 (index 24) is the flash. The eye, adapted to the dim room,
    // is dazzled by it and blinded after it, then recovers; a per-frame
    // mapping re-normalises both (the flash frame only 14 L* brighter, the
    // frame after it as before).
    let lstar = |m: &Value| -> Vec<f64> {
        m["frames"].as_array().unwrap().iter().map(|f| f["mean_lstar"].as_f64().unwrap()).collect()
    };
    let b = lstar(&run("flash", &[]));
    assert!(b[24] >= b[23] + 20.0, "dazzle: {} → {}", b[23], b[24]);
    assert!(b[25] <= b[23] - 10.0, "blinded after the flash: {}", b[25]);
    assert!(b[25..36].windows(2).all(|w| w[1] >= w[0]), "recovers: {:?}", &b[25..36]);
    let none = lstar(&run("flash", &["--adaptation", "none"]));
    assert!((none[25] - none[23]).abs() < 0.5, "per-frame mapping forgets the flash: {}", none[25]);
}

#[test]
fn night_street_decisions_do_not_toggle() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("f.%04d.png");
    let report = dir.path().join("r.json");
    eyetone_ok(&[
        "map",
        &seq("night-street"),
        "-o",
        out.to_str().unwrap(),
        "-q",
        "--report",
        report.to_str().unwrap(),
    ]);
    let r: Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    for effect in ["glare", "scotopic", "acuity"] {
        let ran: Vec<bool> =
            r["frames"].as_array().unwrap().iter().map(|f| f[effect]["ran"].as_bool().unwrap()).collect();
        // The night street needs every effect: each must run, and never toggle.
        assert!(ran[0], "{effect} does not run on the night street");
        assert!(ran.iter().all(|&x| x == ran[0]), "{effect} toggles within the shot: {ran:?}");
    }
}

/// Writes a PNG of one grey level with the given colour type and depth.
fn write_png(
    path: &std::path::Path,
    w: u32,
    h: u32,
    colour: png::ColorType,
    depth: png::BitDepth,
    level: f64,
) {
    let f = std::fs::File::create(path).unwrap();
    let mut e = png::Encoder::new(f, w, h);
    e.set_color(colour);
    e.set_depth(depth);
    let mut wr = e.write_header().unwrap();
    let ch = colour.samples();
    let data: Vec<u8> = match depth {
        png::BitDepth::Sixteen => (0..w * h * ch as u32)
            .flat_map(|i| {
                let v = if ch == 4 && i % 4 == 3 { 65535 } else { (level * 65535.0).round() as u16 };
                v.to_be_bytes()
            })
            .collect(),
        _ => (0..w * h * ch as u32)
            .map(|i| if ch == 4 && i % 4 == 3 { 255 } else { (level * 255.0).round() as u8 })
            .collect(),
    };
    wr.write_image_data(&data).unwrap();
}

#[test]
fn flicker_reads_other_tools_pngs_with_known_answers() {
    let d = tempfile::tempdir().unwrap();
    for (name, colour, depth) in [
        ("rgba16", png::ColorType::Rgba, png::BitDepth::Sixteen),
        ("grey8", png::ColorType::Grayscale, png::BitDepth::Eight),
        ("rgb8", png::ColorType::Rgb, png::BitDepth::Eight),
    ] {
        let dir = d.path().join(name);
        std::fs::create_dir_all(&dir).unwrap();
        // Constant for 12 frames, then alternating between two levels.
        for t in 0..24 {
            let level = if t < 12 {
                0.5
            } else if t % 2 == 0 {
                0.4
            } else {
                0.6
            };
            write_png(&dir.join(format!("f.{:04}.png", t + 1)), 8, 4, colour, depth, level);
        }
        let json = d.path().join(format!("{name}.json"));
        eyetone_ok(&["flicker", dir.join("f.%04d.png").to_str().unwrap(), "--json", json.to_str().unwrap()]);
        let m: Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
        let b: Vec<f64> =
            m["frames"].as_array().unwrap().iter().map(|f| f["mean_lstar"].as_f64().unwrap()).collect();
        assert_eq!(b.len(), 24);
        assert!(b[..12].windows(2).all(|w| w[0] == w[1]), "{name}: constant part not constant");
        let (lo, hi) = (b[12], b[13]);
        assert!(
            (eyetone::internals::metrics::gbf_jump(&b, &vec![true; b.len()]).0 - (hi - lo).abs()).abs()
                < 1e-9
        );
        assert!((shot(&m, "gbf_jump") - (hi - lo).abs()).abs() < 1e-9, "{name}");
        assert!(shot(&m, "gbf_hf") > 1.0, "{name}: alternation must register");
    }
}

/// A small lamp (2·10⁴ cd/m²) moving over a dim, static night (2·10⁻³
/// cd/m²), so that its veil dominates the frame: 2 × 2 pixels panning one
/// pixel a frame at 160 × 90, and 3 × 3 pixels moving diagonally two across
/// and one down a frame at 320 × 180. With the veil cast from cell centres
/// and cell means, the lamp jumped a cell at each cell edge and its light
/// grew by a third in cells a pixel narrower than the rest: the first frame
/// pulsed by up to 2.8 L* (GBF_hf 0.82). The veil's source now follows the
/// lamp's light (`fovea::veil_source`).
#[test]
fn a_lamp_moving_past_moves_its_veil_smoothly() {
    for (w, h, size, (dx, dy)) in [(160usize, 90usize, 2usize, (1usize, 0usize)), (320, 180, 3, (2, 1))] {
        let dir = tempfile::tempdir().unwrap();
        for t in 0..40usize {
            let path = dir.path().join(format!("lamp.{:04}.exr", t + 1));
            let (x0, y0) = (20 + dx * t, 40 + dy * t);
            write_exr(&path, w, h, |x, y| {
                if (y0..y0 + size).contains(&y) && (x0..x0 + size).contains(&x) {
                    return (2e4, 2e4, 2e4);
                }
                // Static texture, so the frame holds still but for the lamp.
                let k = ((x * 7919 + y * 104_729) % 1000) as f32 / 1000.0;
                let v = 2e-3 * (0.5 + k);
                (v, v, v)
            });
        }
        let input = dir.path().to_str().unwrap().to_string() + "/lamp.%04d.exr";
        let (r, m) = map_and_measure_input(&input, &[], true);
        assert!(r["frames"].as_array().unwrap().iter().all(|f| f["glare"]["ran"] == true), "glare ran");
        let (hf, jump, m2) = (shot(&m, "gbf_hf"), shot(&m, "gbf_jump"), shot(&m, "m2"));
        assert!(hf <= 0.1 && jump <= 0.2, "{w}x{h}: the frame pulses: GBF_hf {hf}, GBF_jump {jump} L*");
        assert!(m2 <= 0.5, "{w}x{h}: M2 {m2}");
    }
}

/// The cut reel's third shot (frames 13–18): the night scene, whose lamp
/// the shot pans past, pulsed by 3.6 L* at frame 17 for the same reason.
#[test]
fn the_cut_reels_night_shot_holds_still() {
    let m = run("cut-reel", &[]);
    let s = &m["shots"][2];
    assert_eq!((s["first"].as_u64(), s["last"].as_u64()), (Some(13), Some(18)));
    let (hf, jump) = (s["gbf_hf"].as_f64().unwrap(), s["gbf_jump"].as_f64().unwrap());
    assert!(hf <= 0.1 && jump <= 0.2, "GBF_hf {hf}, GBF_jump {jump} L*");
    assert!(s["m2"].as_f64().unwrap() <= 0.5, "M2 {}", s["m2"]);
}
