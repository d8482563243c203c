//! A light change made from one real picture, for trying eyetone on
//! content it was not tuned on: `frames` frames at 24 fps in which, from
//! frame `at` on, the picture (or its left half, with `half`) is `factor`
//! times brighter. The picture is read as eyetone reads a relative file
//! (1.0 = 100 cd/m²) and written in cd/m² (`whiteLuminance` 1) to
//! `OUT/frame.NNNN.exr`. Options: `ramp=N` reaches `factor` over N frames,
//! exponentially (a sunrise, a dimmer); `from=X` scales every frame by X
//! first (start a sunrise in the dark).
//!
//! `cargo run --release --example animate -- IN.exr OUT 48 24 0.001 [half] [ramp=N] [from=X]`

use exr::prelude::*;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 6 {
        eprintln!("usage: animate IN OUT FRAMES AT FACTOR [half] [ramp=N] [from=X]");
        std::process::exit(2);
    }
    let opts = eyetone::ReadOptions { nits_per_unit: Some(100.0), ..Default::default() };
    let f = eyetone::read_frame(std::path::Path::new(&a[1]), None, &opts).unwrap_or_else(|e| panic!("{e}"));
    let (frames, at, factor): (usize, usize, f32) =
        (a[3].parse().unwrap(), a[4].parse().unwrap(), a[5].parse().unwrap());
    let opt = |key: &str| a[6..].iter().find_map(|v| v.strip_prefix(key)?.parse::<f32>().ok());
    let half = a[6..].iter().any(|v| v == "half");
    let (ramp, from) = (opt("ramp=").unwrap_or(0.0), opt("from=").unwrap_or(1.0));
    std::fs::create_dir_all(&a[2]).unwrap();
    for t in 0..frames {
        let px = |p: Vec2<usize>| {
            let i = p.y() * f.width + p.x();
            let done = if ramp > 0.0 { ((t as f32 - at as f32 + 1.0) / ramp).clamp(0.0, 1.0) } else { 1.0 };
            let k = if t >= at && (!half || p.x() < f.width / 2) { factor.powf(done) } else { 1.0 };
            let k = k * from;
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
