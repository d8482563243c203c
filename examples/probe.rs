use exr::prelude::*;
use std::time::Instant;
fn main() {
    let p = std::env::args().nth(1).unwrap();
    for _ in 0..3 {
        let t = Instant::now();
        let img = exr::prelude::read()
            .no_deep_data()
            .largest_resolution_level()
            .all_channels()
            .all_layers()
            .all_attributes()
            .non_parallel()
            .from_file(&p)
            .unwrap();
        let a = t.elapsed();
        drop(img);
        let t = Instant::now();
        let f = eyetone::input::read_frame(std::path::Path::new(&p), None, &Default::default()).unwrap();
        let b = t.elapsed();
        let t = Instant::now();
        let an = eyetone::stats::Analyser::new(f.width, f.height, 40.0, true);
        let c = t.elapsed();
        let t = Instant::now();
        let st = an.analyse(&f);
        let d = t.elapsed();
        let mut cfg = eyetone::config::Config::default();
        let m = |k: &str| {
            if std::env::var(k).is_ok() {
                eyetone::config::EffectMode::Off
            } else {
                eyetone::config::EffectMode::Auto
            }
        };
        cfg.effects =
            eyetone::config::Effects { glare: m("NOGLARE"), scotopic: m("NOSCOT"), acuity: m("NOACU") };
        let plan = eyetone::plan::Planner::new(&cfg, an.view.clone()).plan(&st, 0.04);
        let t = Instant::now();
        let img = eyetone::render::render(&f, &st, &plan, &an);
        let e = t.elapsed();
        let t = Instant::now();
        let png = eyetone::output::encode_png(&img, &Default::default()).unwrap();
        let g = t.elapsed();
        println!("exr {a:?} read_frame {b:?} analyser-new {c:?} analyse {d:?} render {e:?} ({} {} {}) encode {g:?} {} bytes", plan.glare.ran, plan.scotopic.ran, plan.acuity.ran, png.len());
    }
}
