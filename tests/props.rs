//! Property tests of the per-frame path (statistics, plan, render) on
//! hostile inputs: every output finite and in range.

use eyetone::internals::curve::tvi::tvi_cd_m2;
use eyetone::internals::curve::ward97;
use eyetone::internals::stats::histogram::LogHistogram;
use eyetone::{
    render, Adaptation, AdaptationParams, Analyser, Chromaticities, Config, Display, EffectMode, Effects,
    Frame, Planner,
};
use proptest::prelude::*;

/// Hostile channel values: NaN, ±Inf, negatives, subnormals, zeros, 1e-10 … 1e10.
fn hostile() -> impl Strategy<Value = f32> {
    prop_oneof![
        Just(f32::NAN),
        Just(f32::INFINITY),
        Just(f32::NEG_INFINITY),
        Just(0.0f32),
        Just(-0.0f32),
        Just(f32::MIN_POSITIVE / 8.0),
        (-1e6f32..0.0),
        (-10.0f32..10.0).prop_map(|e| 10f32.powf(e)),
    ]
}

fn frame_strategy() -> impl Strategy<Value = (usize, usize, Vec<f32>)> {
    (1usize..24, 1usize..16)
        .prop_flat_map(|(w, h)| (Just(w), Just(h), prop::collection::vec(hostile(), w * h * 3)))
}

fn make(w: usize, h: usize, v: &[f32]) -> Frame {
    let n = w * h;
    let rgb = [v[..n].to_vec(), v[n..2 * n].to_vec(), v[2 * n..].to_vec()];
    Frame::from_rgb(None, "prop".into(), w, h, rgb, &Chromaticities::REC709, 1.0)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn the_whole_frame_path_stays_finite_and_in_range((w, h, v) in frame_strategy(), model in 0usize..3, human in any::<bool>()) {
        let model = [Adaptation::Pattanaik00, Adaptation::Krawczyk05, Adaptation::None][model];
        let effects = if human { Effects::default() } else { Effects { glare: EffectMode::On, scotopic: EffectMode::On, acuity: EffectMode::On } };
        let config = Config { effects, adaptation: AdaptationParams { model, ..AdaptationParams::default() }, ..Config::default() };
        let frame = make(w, h, &v);
        let an = Analyser::new(w, h, 40.0);
        let mut planner = Planner::new(&config, an.view.clone());
        for _ in 0..3 {
            let stats = an.analyse(&frame);
            let plan = planner.plan(&stats, 1.0 / 24.0);
            prop_assert!(plan.eye.adaptation_cd_m2.is_finite() && plan.eye.adaptation_cd_m2 > 0.0);
            let img = render(&frame, &plan);
            for &x in &img.rgb {
                prop_assert!(x.is_finite() && x >= 0.0, "output {}", x);
            }
            // The curve is monotone and finite over the visible range.
            let mut prev = -1.0;
            for i in 0..=140 {
                let d = plan.curve.display_value(10f64.powf(-7.0 + i as f64 * 0.1));
                prop_assert!(d.is_finite() && d >= prev - 1e-12, "curve {} after {}", d, prev);
                prev = d;
            }
        }
    }

    #[test]
    fn statistics_ignore_what_sanitising_removes((w, h, v) in frame_strategy()) {
        let dirty = make(w, h, &v);
        let clean_values: Vec<f32> = v.iter().map(|&x| if x.is_finite() && x > 0.0 { x } else { 0.0 }).collect();
        let clean = make(w, h, &clean_values);
        let an = Analyser::new(w, h, 40.0);
        let (mut a, b) = (an.analyse(&dirty), an.analyse(&clean));
        a.bad = b.bad;
        prop_assert!(a == b);
    }

    #[test]
    fn the_ceiling_loop_terminates_with_a_monotone_curve(points in prop::collection::vec((-16.0f64..16.0, 0.0f64..1e4), 1..400), human in any::<bool>()) {
        let mut h = LogHistogram::default();
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &(l, wt) in &points {
            h.add(l, wt);
            if wt > 0.0 { lo = lo.min(l); hi = hi.max(l); }
        }
        let r = ward97::build(&ward97::Ward97Input {
            global: &h.bins, ln_min: lo, ln_max: hi, lwa_cd_m2: 1.0,
            ceiling: if human { ward97::Ceiling::Human } else { ward97::Ceiling::Linear },
            display: Display::default(), world_threshold: &tvi_cd_m2, stop_fraction: ward97::TOLERANCE, may_give_up: true,
        });
        prop_assert!(r.iterations <= ward97::MAX_ITERATIONS);
        let mut prev = -1.0;
        for i in 0..=320 {
            let d = r.curve.display_value((-16.0 + i as f64 * 0.1).exp());
            prop_assert!(d.is_finite() && d >= prev - 1e-12);
            prev = d;
        }
    }
}
