//! Light transitions as the eye lives them, on the shipped sequences: the
//! display follows the adaptation model, a lights-off blinds then recovers,
//! a sunrise dazzles then adapts.

mod util;
use serde_json::Value;
use util::*;

/// Maps `name` with `extra` options; returns the report and the flicker JSON.
fn run(name: &str, extra: &[&str]) -> (Value, Value) {
    map_and_measure(name, extra, false)
}

fn mean_lstar(m: &Value) -> Vec<f64> {
    m["frames"].as_array().unwrap().iter().map(|f| f["mean_lstar"].as_f64().unwrap()).collect()
}

#[test]
fn the_displayed_level_is_the_models_state() {
    for model in ["pattanaik00", "krawczyk05", "ev-speed", "shot", "none"] {
        for name in ["lights-off", "sunrise", "fast-sunrise"] {
            let (r, _) = run(name, &["--adaptation", model]);
            for f in r["frames"].as_array().unwrap() {
                let (shown, eye) = (
                    f["display_adaptation_cd_m2"].as_f64().unwrap(),
                    f["adaptation_cd_m2"].as_f64().unwrap(),
                );
                assert!(
                    (shown / eye - 1.0).abs() <= 1e-6,
                    "{model} {name} frame {}: {shown} vs {eye}",
                    f["frame"]
                );
            }
        }
    }
}

#[test]
fn max_speed_is_an_opt_in_limit() {
    let (r, m) = run("lights-off", &["--max-speed", "1.5"]);
    let b = mean_lstar(&m);
    // Held to 1.5 EV/s the display cannot follow the eye after the drop.
    let f = &r["frames"][30];
    assert!(f["display_adaptation_cd_m2"].as_f64().unwrap() > 2.0 * f["adaptation_cd_m2"].as_f64().unwrap());
    let (_, free) = run("lights-off", &[]);
    assert!(mean_lstar(&free)[40] > b[40] + 0.5, "{} vs {}", mean_lstar(&free)[40], b[40]);
}

#[test]
fn partial_lights_off_blinds_then_recovers() {
    let (_, m) = run("partial-lights-off", &[]);
    let b = mean_lstar(&m);
    // Frame 25 (index 24) is the first dark frame; 24 fps.
    assert!(b[23] - b[24] >= 15.0, "drop {} → {}", b[23], b[24]);
    assert!(b[24 + 24] >= b[24] + 2.0, "recovery within 1 s: {} → {}", b[24], b[48]);
    // And it keeps rising: no dip of more than 0.3 L* below the best so far.
    let mut best = b[24];
    for (t, &v) in b.iter().enumerate().skip(25) {
        assert!(v >= best - 0.3, "dipped at frame {}: {v} after {best}", t + 1);
        best = best.max(v);
    }
    let (_, k) = run("partial-lights-off", &["--adaptation", "krawczyk05"]);
    let bk = mean_lstar(&k);
    assert!((bk[48] - b[48]).abs() >= 2.0, "models differ 1 s after the drop: {} vs {}", bk[48], b[48]);
}

#[test]
fn a_fast_sunrise_clips_little_to_white() {
    // From 0.5 s after the rise begins (frame 7), at most a quarter of the
    // pixels are clipped white (the sun disk and its veil are some).
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("f.%04d.png");
    eyetone_ok(&["map", &seq("fast-sunrise"), "-o", out.to_str().unwrap(), "-q"]);
    for n in 19..=48 {
        let p = read_png(&dir.path().join(format!("f.{n:04}.png")));
        let white = p.data.chunks(p.channels).filter(|c| c[..3].iter().all(|&v| v >= 1.0)).count();
        let share = white as f64 / (p.width * p.height) as f64;
        assert!(share <= 0.25, "frame {n}: {:.1} % clipped white", 100.0 * share);
    }
}

#[test]
fn a_fast_sunrise_and_lights_on_are_not_white() {
    // The rise starts at frame 7 (sunrise) and 25 (lights on): from 0.5 s on,
    // no frame is washed out.
    for (name, from) in [("fast-sunrise", 6 + 12), ("lights-on", 24 + 12)] {
        let (_, m) = run(name, &[]);
        let b = mean_lstar(&m);
        for (t, &v) in b.iter().enumerate().skip(from) {
            assert!(v <= 90.0, "{name} frame {}: mean L* {v}", t + 1);
        }
    }
}

#[test]
fn colour_returns_within_half_a_second_of_lights_on() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("f.%04d.png");
    eyetone_ok(&["map", &seq("lights-on"), "-o", out.to_str().unwrap(), "-q"]);
    let c = |n: usize| lstar_chroma(&dir.path().join(format!("f.{n:04}.png"))).1;
    // The lights come on at frame 25; the last frame is 2 s later.
    let (before, half, adapted) = (c(24), c(25 + 12), c(72));
    assert!(half >= 0.9 * adapted, "chroma {half} at 0.5 s against {adapted} adapted");
    // In the dark room before, colour loss had taken most of it.
    assert!(before < 0.5 * adapted, "chroma {before} in the dark against {adapted}");
    eprintln!("chroma: dark {before:.2}, 0.5 s after lights-on {half:.2}, adapted {adapted:.2}");
}
