//! Alpha: an RGBA EXR (premultiplied, as OpenEXR stores colour) gives an
//! RGBA PNG with straight alpha, the input's alpha quantised and the colour
//! un-premultiplied.

mod util;
use std::path::Path;
use util::*;

/// A 24 × 8 frame in cd/m² of three columns: alpha 1, 0.5 and 0, the same
/// straight colour in the first two (premultiplied, as OpenEXR stores it),
/// and light where alpha is 0 (an emitter, which has no straight colour).
fn write_rgba(path: &Path) {
    use exr::prelude::*;
    let mut attrs = LayerAttributes::named("");
    attrs.white_luminance = Some(1.0);
    let px = |p: Vec2<usize>| {
        let (a, k) = match p.x() / 8 {
            0 => (1.0f32, 1.0f32),
            1 => (0.5, 0.5),
            _ => (0.0, 1.0),
        };
        let c = [40.0 + p.y() as f32, 25.0, 10.0 + 2.0 * p.y() as f32];
        (c[0] * k, c[1] * k, c[2] * k, a)
    };
    let layer = Layer::new((24, 8), attrs, Encoding::SMALL_LOSSLESS, SpecificChannels::rgba(px));
    Image::from_layer(layer).write().to_file(path).unwrap();
}

#[test]
fn rgba_in_gives_straight_rgba_out_and_drop_gives_rgb() {
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("in.exr");
    write_rgba(&input);
    for depth in ["8", "16"] {
        let out = d.path().join(format!("out{depth}.png"));
        eyetone_ok(&[
            "map",
            input.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "-q",
            "--bit-depth",
            depth,
        ]);
        let p = read_png(&out);
        assert_eq!(p.channels, 4, "an input with alpha writes RGBA");
        let at = |x: usize, y: usize| &p.data[(y * 24 + x) * 4..(y * 24 + x) * 4 + 4];
        let max = if depth == "8" { 255.0 } else { 65535.0 };
        for y in 0..8 {
            for x in 0..8 {
                let (opaque, half, clear) = (at(x, y), at(x + 8, y), at(x + 16, y));
                assert_eq!((opaque[3], half[3], clear[3]), (1.0, (0.5f64 * max).round() / max, 0.0));
                // Un-premultiplied: half-covered pixels carry the opaque ones' colour.
                assert_eq!(&half[..3], &opaque[..3], "pixel ({}, {y})", x + 8);
                assert!(opaque[..3].iter().all(|&v| v > 0.1), "{opaque:?}");
                assert_eq!(&clear[..3], &[0.0, 0.0, 0.0], "fully transparent is 0");
            }
        }
    }
    let out = d.path().join("drop.png");
    eyetone_ok(&["map", input.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q", "--alpha", "drop"]);
    let p = read_png(&out);
    assert_eq!(p.channels, 3, "--alpha drop writes RGB");
    // Dropped, the premultiplied colour shows as over black: darker where alpha was 0.5.
    let lum = png_luminance(&p);
    assert!(lum[8] < 0.8 * lum[0], "{} vs {}", lum[8], lum[0]);
}

#[test]
fn an_alpha_of_zeros_over_a_picture_is_left_out() {
    // The corpus' Carrots photograph has an alpha channel of zeros.
    use exr::prelude::*;
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("zero-alpha.exr");
    let layer = Layer::new(
        (8, 4),
        LayerAttributes::named(""),
        Encoding::SMALL_LOSSLESS,
        SpecificChannels::rgba(|p: Vec2<usize>| (0.2 + p.x() as f32 * 0.1, 0.3f32, 0.1f32, 0.0f32)),
    );
    Image::from_layer(layer).write().to_file(&input).unwrap();
    let out = d.path().join("out.png");
    let o = eyetone_ok(&["map", input.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q"]);
    let p = read_png(&out);
    assert_eq!(p.channels, 3, "written opaque");
    assert!(p.data.iter().any(|&v| v > 0.1), "the picture is there");
    assert!(String::from_utf8_lossy(&o.stderr).contains("alpha channel is all zero"));
}
