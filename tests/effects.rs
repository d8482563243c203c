//! Veiling glare, scotopic colour loss and acuity loss, and their skip
//! rules, at library level on synthetic frames.

use eyetone::{
    render, Adaptation, AdaptationParams, Analyser, Chromaticities, Config, DisplayImage, EffectMode,
    Effects, Frame, FramePlan, Planner,
};

fn make(w: usize, h: usize, f: impl Fn(usize, usize) -> [f32; 3]) -> Frame {
    let mut rgb = [vec![0.0; w * h], vec![0.0; w * h], vec![0.0; w * h]];
    for y in 0..h {
        for x in 0..w {
            let p = f(x, y);
            for c in 0..3 {
                rgb[c][y * w + x] = p[c];
            }
        }
    }
    Frame::from_rgb(None, "synthetic".into(), w, h, rgb, &Chromaticities::REC709, 1.0)
}

fn fx(glare: EffectMode, scotopic: EffectMode, acuity: EffectMode) -> Effects {
    Effects { glare, scotopic, acuity }
}

fn map_one(frame: &Frame, effects: Effects) -> (FramePlan, DisplayImage, Analyser) {
    let config = Config {
        effects,
        adaptation: AdaptationParams { model: Adaptation::None, ..AdaptationParams::default() },
        ..Config::default()
    };
    let an = Analyser::new(frame.width, frame.height, 40.0);
    let stats = an.analyse(frame);
    let plan = Planner::new(&config, an.view.clone()).plan(&stats, 1.0 / 24.0);
    let img = render(frame, &plan);
    (plan, img, an)
}

use EffectMode::{Auto, Off, On};

#[test]
fn a_bright_source_raises_adaptation_and_casts_a_veil_that_falls_off() {
    let room = |x: usize, y: usize| {
        let v = 5.0 + 10.0 * ((x + y) % 7) as f32 / 7.0;
        [v, v, v]
    };
    let lit =
        make(
            320,
            180,
            |x, y| if (200..203).contains(&x) && (60..63).contains(&y) { [1e5; 3] } else { room(x, y) },
        );
    let (with, _, an) = map_one(&lit, fx(On, Off, Off));
    let (without, _, _) = map_one(&lit, fx(Off, Off, Off));
    assert!(with.glare.ran);
    assert!(
        with.target_cd_m2 > 1.03 * without.target_cd_m2,
        "{} vs {}",
        with.target_cd_m2,
        without.target_cd_m2
    );
    // The veil the plan carries falls off with angle from the source cell.
    let veil = with.veil_cd_m2.clone().expect("glare ran, so the plan carries its veil");
    assert!(without.veil_cd_m2.is_none());
    let nx = an.view.cells_x;
    let (sx, sy) = (200 * nx / 320, 60 * an.view.cells_y / 180);
    let at = |dx: usize| veil[sy * nx + sx - dx];
    assert!(at(1) > at(3) && at(3) > at(8) && at(8) > at(20), "{} {} {} {}", at(1), at(3), at(8), at(20));
    assert!(at(1) > 20.0, "a 1e5 cd/m² source veils its neighbour above the room: {}", at(1));
    // Removing the source removes its veil: what is left is k × the room.
    let dark = make(320, 180, room);
    let v2 = map_one(&dark, fx(On, Off, Off)).0.veil_cd_m2.expect("glare forced on");
    let max = v2.iter().cloned().fold(0.0f32, f32::max);
    assert!(max < 0.08 * 15.0 + 1e-3, "veil without the source: {max}");
}

fn chroma(img: &DisplayImage) -> f64 {
    // Mean of (max − min)/max over pixels that are not black.
    let mut s = 0.0;
    let mut n = 0;
    for p in img.rgb.chunks(3) {
        let (mx, mn) = (p[0].max(p[1]).max(p[2]), p[0].min(p[1]).min(p[2]));
        if mx > 1e-3 {
            s += ((mx - mn) / mx) as f64;
            n += 1;
        }
    }
    s / n.max(1) as f64
}

#[test]
fn scotopic_frames_go_grey_and_photopic_frames_keep_their_colours() {
    let scene = |k: f32| {
        make(320, 180, move |x, y| {
            let base = [[1.0, 0.2, 0.1], [0.1, 1.0, 0.2], [0.2, 0.3, 1.0]][(x / 40) % 3];
            let v = k * (1.0 + 4.0 * (y as f32 / 180.0));
            [base[0] * v, base[1] * v, base[2] * v]
        })
    };
    let dark = scene(1e-3);
    let (p, img, _) = map_one(&dark, fx(Off, Auto, Off));
    assert!(p.scotopic.ran, "{}", p.scotopic);
    let c = chroma(&img);
    assert!(c < 0.02, "scotopic output keeps chroma {c}");
    let bright = scene(100.0);
    let (p, img_auto, _) = map_one(&bright, fx(Off, Auto, Off));
    assert!(!p.scotopic.ran, "{}", p.scotopic);
    let (_, img_off, _) = map_one(&bright, fx(Off, Off, Off));
    assert_eq!(img_auto.rgb, img_off.rgb, "photopic colours are kept exactly");
    assert!(chroma(&img_auto) > 0.5);
}

fn hf_energy(img: &DisplayImage) -> f64 {
    let w = img.width;
    let lum: Vec<f64> = img.rgb.chunks(3).map(|p| p[1] as f64).collect();
    let mut d = 0.0;
    let mut m = 0.0;
    for y in 10..img.height - 10 {
        for x in 10..w - 10 {
            d += (lum[y * w + x] - lum[y * w + x + 1]).abs();
            m += lum[y * w + x];
        }
    }
    d / m
}

#[test]
fn a_fine_grating_blurs_in_the_dark_and_stays_sharp_in_the_light() {
    let grating = |k: f32| make(320, 180, move |x, _| if x % 2 == 0 { [2.0 * k; 3] } else { [0.5 * k; 3] });
    let (p, sharp_dark, _) = map_one(&grating(1e-3), fx(Off, Off, Off));
    assert!(!p.acuity.ran);
    let (p, blurred, _) = map_one(&grating(1e-3), fx(Off, Off, Auto));
    assert!(p.acuity.ran, "{}", p.acuity);
    let (e0, e1) = (hf_energy(&sharp_dark), hf_energy(&blurred));
    assert!(e1 < 0.1 * e0, "high frequencies survive in the dark: {e1} vs {e0}");
    let (p, light, _) = map_one(&grating(100.0), fx(Off, Off, Auto));
    assert!(!p.acuity.ran, "{}", p.acuity);
    let (_, light_off, _) = map_one(&grating(100.0), fx(Off, Off, Off));
    assert_eq!(light.rgb, light_off.rgb);
}

#[test]
fn daylight_runs_none_of_the_effects() {
    let day = make(320, 180, |x, y| {
        let v = 200.0 + 4800.0 * ((x * 3 + y * 5) % 97) as f32 / 97.0;
        [v, v * 0.95, v * 0.9]
    });
    let (p, _, _) = map_one(&day, Effects::default());
    assert!(
        !p.glare.ran && !p.scotopic.ran && !p.acuity.ran,
        "{:?} {:?} {:?}",
        p.glare,
        p.scotopic,
        p.acuity
    );
    assert!(
        matches!(
            p.glare.why,
            eyetone::internals::plan::Why::NotNeeded(eyetone::internals::plan::Rule::WorldRange { .. })
        ),
        "{}",
        p.glare
    );
}

#[test]
fn fused_render_and_quantise_equals_render_then_quantise() {
    use eyetone::internals::output::quantise;
    use eyetone::internals::render::{render_codes_into, CodesTarget, Rows};
    use eyetone::render_codes;
    use eyetone::BitDepth;
    // A dim, textured, colourful frame with a lamp: every effect runs.
    let frame = make(97, 61, |x, y| {
        let t = 0.02 * (1.0 + ((x * 7 + y * 3) % 5) as f32);
        if (x as i32 - 30).pow(2) + (y as i32 - 20).pow(2) < 4 {
            [3e4, 2e4, 1e4]
        } else {
            [t * 2.0, t, t * 0.5]
        }
    });
    // The same frame 300× brighter seen over 2°: acuity rates between 1 and
    // 2 (a row is one run of level 1, the fused blend) instead of above 2.
    let bright =
        Frame { rgb: frame.rgb.clone().map(|p| p.iter().map(|v| v * 300.0).collect()), ..frame.clone() };
    for (frame, fov_deg) in [(&frame, 40.0), (&bright, 2.0)] {
        for quality in [eyetone::Quality::Exact, eyetone::Quality::Balanced] {
            let config = Config {
                effects: fx(On, On, On),
                quality,
                adaptation: AdaptationParams { model: Adaptation::None, ..AdaptationParams::default() },
                ..Config::default()
            };
            let an = Analyser::new(frame.width, frame.height, fov_deg);
            let stats = an.analyse(frame);
            let plan = Planner::new(&config, an.view.clone()).plan(&stats, 1.0 / 24.0);
            assert!(plan.glare.ran && plan.scotopic.ran && plan.acuity.ran);
            for bits in [BitDepth::Eight, BitDepth::Sixteen] {
                let fused = render_codes(frame, &plan, bits);
                let apart = quantise(&render(frame, &plan), bits);
                assert_eq!(fused.data, apart.data, "{quality:?} {bits:?} at {fov_deg}°");
                assert_eq!(
                    (fused.width, fused.height, fused.colour),
                    (apart.width, apart.height, apart.colour)
                );
                assert!(fused.data.iter().any(|&b| b != 0));
                // Rows in order (as the pipeline renders), into a dirty buffer.
                let pyramid = eyetone::internals::buffers::Recycler::new(8);
                let target = CodesTarget::reusing(bits, vec![7; 99], &pyramid, Rows::Sequential);
                let in_order = render_codes_into(frame, &plan, target);
                assert_eq!(in_order, fused, "{quality:?} {bits:?} at {fov_deg}°, rows in order");
            }
        }
    }
}
