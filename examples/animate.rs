//! A light change made from one real picture, for trying eyetone on
//! content it was not tuned on: `frames` frames at 24 fps in which, from
//! frame `at` on, the picture (or its left half, with `half`) is `factor`
//! times brighter. The picture is read as eyetone reads a relative file
//! (1.0 = 100 cd/m²) and written in cd/m² (`whiteLuminance` 1) to
//! `OUT/frame.NNNN.exr`.
//!
//! `cargo run --release --example animate -- IN.exr OUT 48 24 0.001 [half]`

use exr::prelude::*;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 6 {
        eprintln!("usage: animate IN OUT FRAMES AT FACTOR [half]");
        std::process::exit(2);
    }
    let opts = eyetone::input::ReadOptions { nits_per_unit: Some(100.0), ..Default::default() };
    let f = eyetone::input::read_frame(std::path::Path::new(&a[1]), None, &opts)
        .unwrap_or_else(|e| panic!("{e}"));
    let (frames, at, factor): (usize, usize, f32) =
        (a[3].parse().unwrap(), a[4].parse().unwrap(), a[5].parse().unwrap());
    let half = a.get(6).is_some_and(|v| v == "half");
    std::fs::create_dir_all(&a[2]).unwrap();
    for t in 0..frames {
        let px = |p: Vec2<usize>| {
            let i = p.y() * f.width + p.x();
            let k = if t >= at && (!half || p.x() < f.width / 2) { factor } else { 1.0 };
            (f.rgb[0][i] * k, f.rgb[1][i] * k, f.rgb[2][i] * k)
        };
        let mut attrs = LayerAttributes::named("");
        attrs.white_luminance = Some(1.0);
        attrs.frames_per_second = Some((24, 1));
        let layer =
            Layer::new((f.width, f.height), attrs, Encoding::FAST_LOSSLESS, SpecificChannels::rgb(px));
        let path = std::path::Path::new(&a[2]).join(format!("frame.{:04}.exr", t + 1));
        Image::from_layer(layer).write().to_file(path).unwrap();
    }
}
