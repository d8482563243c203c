//! Adaptation through time at library level, on synthetic frames: frame
//! rate invariance, finite state on black and NaN frames, the target the eye
//! settles on.

use eyetone::{
    Adaptation, AdaptationParams, Analyser, Chromaticities, Config, EffectMode, Effects, Frame, Planner,
};

fn frame(level: f32) -> Frame {
    let (w, h) = (96, 54);
    let mut rgb = [vec![0.0; w * h], vec![0.0; w * h], vec![0.0; w * h]];
    for y in 0..h {
        for x in 0..w {
            // Textured room, 0.2 … 60 relative, with a bright lamp.
            let fx = x as f32 / w as f32;
            let mut v = 0.2 + 60.0 * fx * fx * (0.8 + 0.2 * ((x * 7 + y * 3) % 11) as f32 / 11.0);
            if (40..43).contains(&x) && (20..23).contains(&y) {
                v = 2e4;
            }
            for p in rgb.iter_mut() {
                p[y * w + x] = v * level;
            }
        }
    }
    Frame::from_rgb(None, "synthetic".into(), w, h, rgb, &Chromaticities::REC709, 1.0)
}

fn config(model: Adaptation) -> Config {
    Config {
        adaptation: AdaptationParams { model, ..AdaptationParams::default() },
        effects: Effects { glare: EffectMode::Off, scotopic: EffectMode::Off, acuity: EffectMode::Off },
        ..Config::default()
    }
}

#[test]
fn tone_curves_agree_across_frame_rates() {
    // 0.5 s lit, then 1000× darker; compare at 0.5 + {1/6, 1/3, 1/2, 5/6} s.
    let (bright, dark) = (frame(1.0), frame(1e-3));
    for model in [Adaptation::Pattanaik00, Adaptation::Krawczyk05, Adaptation::EvSpeed] {
        type At = (f64, f64, Vec<f64>);
        let mut all: Vec<Vec<At>> = Vec::new();
        for fps in [24usize, 30, 60, 120] {
            let an = Analyser::new(bright.width, bright.height, 40.0);
            let (sb, sd) = (an.analyse(&bright), an.analyse(&dark));
            let mut p = Planner::new(&config(model), an.view.clone());
            let mut got = Vec::new();
            let n = fps * 3 / 2;
            for k in 0..=n {
                // Frame k shows the light held over the frame interval before it
                // (the planner's convention), so the light goes off at t = 0.5 s
                // exactly at every frame rate: frames with t ≤ 0.5 s are lit.
                let s = if k <= fps / 2 { &sb } else { &sd };
                let plan = p.plan(s, 1.0 / fps as f64);
                let t6 = (k * 6) as f64 / fps as f64; // time in units of 1/6 s
                if k > fps / 2 && (t6 - t6.round()).abs() < 1e-9 {
                    let probe: Vec<f64> = (0..40)
                        .map(|i| plan.curve.display_value(10f64.powf(-4.0 + i as f64 * 0.15)))
                        .collect();
                    got.push((plan.eye.adaptation_cd_m2, plan.adaptation_ratio, probe));
                }
            }
            all.push(got);
        }
        let (mut compared, mut largest) = (0, 0.0f64);
        for other in &all[1..] {
            assert_eq!(other.len(), all[0].len());
            for (a, b) in other.iter().zip(&all[0]) {
                // The eye's state agrees to 1e-6 (relative) at every common instant.
                assert!((a.0 / b.0 - 1.0).abs() <= 1e-6, "{model:?}: adaptation {} vs {}", a.0, b.0);
                assert!((a.1 / b.1 - 1.0).abs() <= 1e-6, "{model:?}: ratio {} vs {}", a.1, b.1);
                // The curves agree to rounding: 6e-14 of the display range
                // at most, measured (printed below; no instant here is in a histogram/linear
                // blend, whose fade could start a frame apart). 1e-9 leaves
                // room for another platform's libm.
                compared += 1;
                for (x, y) in a.2.iter().zip(&b.2) {
                    assert!((x - y).abs() <= 1e-9, "{model:?}: {x} vs {y}");
                    largest = largest.max((x - y).abs());
                }
            }
        }
        assert!(compared >= 6, "{model:?}: only {compared} instants compared");
        eprintln!("{model:?}: curves across frame rates differ by {largest:e} at most");
    }
}

#[test]
fn state_stays_finite_on_black_constant_and_nan_frames() {
    let black = Frame::from_rgb(
        None,
        "b".into(),
        16,
        9,
        [vec![0.0; 144], vec![0.0; 144], vec![0.0; 144]],
        &Chromaticities::REC709,
        1.0,
    );
    let nan = Frame::from_rgb(
        None,
        "n".into(),
        16,
        9,
        [vec![f32::NAN; 144], vec![f32::INFINITY; 144], vec![-1.0; 144]],
        &Chromaticities::REC709,
        1.0,
    );
    let constant = Frame::from_rgb(
        None,
        "c".into(),
        16,
        9,
        [vec![5.0; 144], vec![5.0; 144], vec![5.0; 144]],
        &Chromaticities::REC709,
        1.0,
    );
    for model in [Adaptation::Pattanaik00, Adaptation::Krawczyk05, Adaptation::EvSpeed, Adaptation::None] {
        let an = Analyser::new(16, 9, 40.0);
        let mut p = Planner::new(
            &Config {
                adaptation: AdaptationParams { model, ..AdaptationParams::default() },
                ..Config::default()
            },
            an.view.clone(),
        );
        for f in [&constant, &black, &nan, &constant, &nan, &black] {
            let s = an.analyse(f);
            let plan = p.plan(&s, 1.0 / 24.0);
            assert!(plan.eye.adaptation_cd_m2.is_finite() && plan.eye.adaptation_cd_m2 > 0.0);
            assert!(plan.adaptation_ratio.is_finite());
            for l in [0.0, 1e-9, 1.0, 5.0, 1e9] {
                let v = plan.curve.display_value(l);
                assert!(v.is_finite() && v >= 0.0, "{model:?} {l} {v}");
            }
        }
        let mut s = an.analyse(&nan);
        assert_eq!((s.bad.nan, s.bad.inf, s.bad.negative), (144, 144, 144));
        s.bad = Default::default();
        // Compared by hand: a failing assert_eq would print 4000 histogram bins.
        assert!(s == an.analyse(&black), "NaN/Inf/negative frames have the statistics of the black frame");
    }
}

#[test]
fn the_reported_target_is_what_the_eye_settles_on() {
    // The room with its 2e4 lamp: the lamp pulls the plain log-mean up, the
    // trimmed target leaves it out. Held for 30 s, the eye settles on the
    // target the plan reports, not on the frame's log-mean.
    let an = Analyser::new(96, 54, 40.0);
    let s = an.analyse(&frame(1.0));
    for model in [Adaptation::Pattanaik00, Adaptation::Krawczyk05, Adaptation::EvSpeed] {
        let mut p = Planner::new(&config(model), an.view.clone());
        let mut last = None;
        for _ in 0..30 * 24 {
            last = Some(p.plan(&s, 1.0 / 24.0));
        }
        let plan = last.unwrap();
        let (a, g) = (plan.eye.adaptation_cd_m2, plan.target_cd_m2);
        assert!((a / g - 1.0).abs() < 1e-3, "{model:?}: the eye at {a}, the reported target {g}");
        assert!((plan.display_adaptation_cd_m2 / (plan.adaptation_ratio * g) - 1.0).abs() < 1e-12);
        // The untrimmed log-mean of the frame is elsewhere, so a report
        // of it would fail the first assertion.
        let untrimmed = s.fovea_log_mean_cd_m2;
        assert!((untrimmed / g - 1.0).abs() > 0.02, "{model:?}: trimmed {g} vs log-mean {untrimmed}");
    }
}
