//! A frame rendered for an observer in the model's state: the state is
//! plain data, and taken after frame k − 1 (here, or in another process) it
//! plans and renders frame k alone to the bytes `map` wrote.

mod util;
use eyetone::internals::plan::plan_for_state;
use eyetone::{
    encode_codes, read_frame, render_codes, Analyser, Compression, PlanState, Planner, ReadOptions, Report,
};
use util::*;

#[test]
fn frame_k_alone_from_the_state_gives_the_bytes_of_map() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("f.%04d.png");
    let report = d.path().join("r.json");
    let name = "partial-lights-off";
    eyetone_ok(&["map", &seq(name), "-o", out.to_str().unwrap(), "-q", "--report", report.to_str().unwrap()]);
    let r: Report = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let config = r.config.clone();
    let dt = 1.0 / r.fps;
    let path = |n: usize| root().join("sequences").join(name).join(format!("frame.{n:04}.exr"));
    let read = |n: usize| read_frame(&path(n), Some(n as i64), &ReadOptions::default()).unwrap();
    let first = read(1);
    let an = Analyser::new(first.width, first.height, config.fov_deg);
    // Frames 26 (just after the drop) and 40 (recovering), 1-based.
    for k in [26usize, 40] {
        let mut p = Planner::new(&config, an.view.clone());
        for n in 1..k {
            p.plan(&an.analyse(&read(n)), dt);
        }
        // The state crosses a process boundary as JSON.
        let json = serde_json::to_string(p.state()).unwrap();
        let state: PlanState = serde_json::from_str(&json).unwrap();
        // It holds the eye the report recorded for frame k − 1.
        assert_eq!(state.eye(), r.frames[k - 2].eye_state.as_ref(), "frame {}", k - 1);
        let frame = read(k);
        let stats = an.analyse(&frame);
        let (plan, _) = plan_for_state(&config, an.view.clone(), state, &stats, dt);
        assert_eq!(plan.eye.adaptation_cd_m2, r.frames[k - 1].adaptation_cd_m2);
        let codes = render_codes(&frame, &plan, eyetone::BitDepth::Eight);
        let png = encode_codes(&codes, Compression::Fast).unwrap();
        let written = std::fs::read(d.path().join(format!("f.{k:04}.png"))).unwrap();
        assert!(png == written, "frame {k}: rendered alone differs from map's");
        // Without the state, frame k is the frame's own steady state: the eye
        // adapted to the dark room, which map did not show.
        let fresh = Planner::new(&config, an.view.clone()).plan(&stats, dt);
        let alone = encode_codes(&render_codes(&frame, &fresh, eyetone::BitDepth::Eight), Compression::Fast);
        assert!(alone.unwrap() != written, "frame {k}: the state made no difference");
    }
}
