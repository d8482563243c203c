//! Any bytes through the whole per-frame path: decode (EXR or Radiance),
//! statistics, plan with every effect on, render and quantise. A panic
//! anywhere (even one `read_frame` would catch and report), a sanitizer
//! error, or an output of the wrong size is a finding.
#![no_main]

use eyetone::{Analyser, BitDepth, Config, EffectMode, Effects, Planner, ReadOptions, render_codes};
use eyetone::internals::input::decode_frame;
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let opts = ReadOptions { memory_limit_bytes: Some(256 << 20), ..ReadOptions::default() };
    let Ok(frame) = decode_frame(data, Path::new("fuzz-case"), Some(1), &opts) else {
        return;
    };
    let on = Effects { glare: EffectMode::On, scotopic: EffectMode::On, acuity: EffectMode::On };
    let config = Config { effects: on, ..Config::default() };
    let an = Analyser::new(frame.width, frame.height, config.fov_deg);
    let stats = an.analyse(&frame);
    let plan = Planner::new(&config, an.view.clone()).plan(&stats, 1.0 / 24.0);
    let codes = render_codes(&frame, &plan, BitDepth::Eight);
    assert_eq!(codes.data.len(), frame.width * frame.height * codes.channels);
});
