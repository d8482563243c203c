//! Ward 97 and its effects against Radiance `pcond`, the 1997 paper's
//! authors' program (reference data and their README copied into tests/data/pcond/).
//! Metric: |ΔL*| of display luminance relative to Ldmax, over all pixels.

use eyetone::internals::colour::lstar;
use eyetone::{
    read_frame, render, Adaptation, AdaptationParams, Analyser, Ceiling, Config, EffectMode, Effects,
    Planner, ReadOptions,
};
use std::path::PathBuf;

fn data() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/pcond")
}

struct Outcome {
    mean: f64,
    p99: f64,
    mode: eyetone::internals::plan::CurveMode,
    applied: Vec<&'static str>,
}

fn compare(scene: &str, variant: &str, ceiling: Ceiling, effects: Effects) -> Outcome {
    let opts = ReadOptions { nits_per_unit: Some(1.0), ..Default::default() };
    let input = read_frame(&data().join(scene).join("input.exr"), None, &opts).unwrap();
    let reference = read_frame(&data().join(scene).join(format!("{variant}.exr")), None, &opts).unwrap();
    let config = Config {
        ceiling,
        effects,
        adaptation: AdaptationParams { model: Adaptation::None, ..AdaptationParams::default() },
        ..Config::default()
    };
    let analyser = Analyser::new(input.width, input.height, config.fov_deg);
    let stats = analyser.analyse(&input);
    let mut planner = Planner::new(&config, analyser.view.clone());
    let plan = planner.plan(&stats, 1.0 / 24.0);
    let img = render(&input, &plan);
    let mut d: Vec<f64> = (0..input.width * input.height)
        .map(|i| {
            let p = &img.rgb[i * 3..i * 3 + 3];
            let y = 0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64;
            // What a display shows: pcond's floats clipped at its peak, as
            // our output is gamut mapped into it.
            (lstar(y) - lstar((reference.lum_cd_m2[i] as f64).min(1.0))).abs()
        })
        .collect();
    d.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let mut applied = Vec::new();
    for (name, dec) in [("glare", &plan.glare), ("scotopic", &plan.scotopic), ("acuity", &plan.acuity)] {
        if dec.ran {
            applied.push(name);
        }
    }
    Outcome {
        mean: d.iter().sum::<f64>() / d.len() as f64,
        p99: d[(d.len() as f64 * 0.99) as usize],
        mode: plan.mode,
        applied,
    }
}

fn effects(g: EffectMode, s: EffectMode, a: EffectMode) -> Effects {
    Effects { glare: g, scotopic: s, acuity: a }
}

const OFF: EffectMode = EffectMode::Off;
const AUTO: EffectMode = EffectMode::Auto;

#[test]
fn pcond_all_variants() {
    // (variant, ceiling, effects, mean bound, p99 bound). Effects pcond applied
    // are requested `auto`, so pcond's own skip rules are checked too.
    let variants = [
        ("plain", Ceiling::Linear, effects(OFF, OFF, OFF), 1.0, 3.0),
        ("human-ceiling", Ceiling::Human, effects(OFF, OFF, OFF), 1.0, 3.0),
        ("colour-loss", Ceiling::Linear, effects(OFF, AUTO, OFF), 1.0, 3.0),
        ("acuity", Ceiling::Linear, effects(OFF, OFF, AUTO), 1.0, 3.0),
        ("glare", Ceiling::Linear, effects(AUTO, OFF, OFF), 2.5, 4.0),
        ("all", Ceiling::Human, effects(AUTO, AUTO, AUTO), 2.5, 4.0),
    ];
    let scenes: serde_json::Value =
        serde_json::from_slice(&std::fs::read(data().join("scenes.json")).unwrap()).unwrap();
    let mut failures = Vec::new();
    for scene in ["day", "night", "colour"] {
        for (variant, ceiling, fx, max_mean, max_p99) in variants {
            let o = compare(scene, variant, ceiling, fx);
            let meta = &scenes[scene]["variants"][variant];
            let want_mode = meta["mode"].as_str().unwrap();
            let want_applied: Vec<&str> =
                meta["effects_applied"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
            let mode_ok = (want_mode == "histogram") == o.mode.is_histogram();
            // Colour loss leaves grey scenes unchanged, so pcond's "applied" there is moot.
            let grey = scene != "colour";
            let applied_ok =
                want_applied.iter().filter(|e| !(grey && **e == "scotopic")).all(|e| o.applied.contains(e))
                    && o.applied
                        .iter()
                        .filter(|e| !(grey && **e == "scotopic"))
                        .all(|e| want_applied.contains(e));
            eprintln!(
                "{scene:7} {variant:14} mean {:.2} p99 {:.2}  mode {} (pcond {want_mode})  effects {:?} (pcond {:?})",
                o.mean, o.p99, o.mode, o.applied, want_applied
            );
            // Regression guard below the bounds: with pcond's cell
            // edges every variant is within 0.65 mean (measured worst:
            // colour/all 0.62 / 2.76, the XYZ scotopic formula and the veil
            // source that follows the light; the pcond README gives 0.51 /
            // 2.10 for the formula, 0.51 / 3.10 with pcond's veil source).
            let max_mean = f64::min(max_mean, 0.65);
            if o.mean > max_mean || o.p99 > max_p99 || !mode_ok || !applied_ok {
                failures.push(format!(
                    "{scene}/{variant}: mean {:.2} p99 {:.2} mode {} effects {:?}",
                    o.mean, o.p99, o.mode, o.applied
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
