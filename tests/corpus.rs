//! Real files from the shared corpus (`../shared/corpus`), which a fresh
//! clone does not have: `cargo test --features corpus --test corpus`, run by
//! `.ci/run`. A missing corpus fails here; it is never skipped.

mod util;
use std::path::PathBuf;
use util::*;

/// A file of the corpus; fails when the corpus is not beside the checkout.
fn corpus(rel: &str) -> PathBuf {
    let p = root().join("../shared/corpus").join(rel);
    assert!(p.exists(), "{} is not here: the corpus tests need ../shared/corpus", p.display());
    p
}

/// The frames `map` (default options) starts a shot at, from its report.
fn cuts_of(input: &str) -> Vec<i64> {
    let (r, _) = map_report(input, &[]);
    r["cuts"].as_array().unwrap().iter().map(|c| c.as_i64().unwrap()).collect()
}

#[test]
fn a_ball_moving_over_black_is_no_cut() {
    // OpenEXR's Beachball: a ball rolling across black, its data window
    // moving with it, single-part and multi-part.
    for name in ["singlepart", "multipart"] {
        let pattern = corpus("openexr-images/Beachball").join(format!("{name}.%04d.exr"));
        assert_eq!(cuts_of(pattern.to_str().unwrap()), Vec::<i64>::new(), "{name}");
    }
}

#[test]
fn fogs_default_view_is_its_left_one_by_name() {
    // Fog.exr: channels Y and right.Y, multiView [left, right].
    let fog = corpus("openexr-images/MultiView/Fog.exr");
    let read = |layer: Option<&str>| {
        let opts = eyetone::ReadOptions { layer: layer.map(String::from), ..Default::default() };
        eyetone::read_frame(&fog, None, &opts).unwrap_or_else(|e| panic!("{layer:?}: {e}")).rgb[1].clone()
    };
    let (default, left, right) = (read(None), read(Some("left")), read(Some("right")));
    assert!(default == left, "left is the default view");
    assert!(left != right, "the right view is another picture");
}

#[test]
fn the_evalglare_fisheye_is_not_a_forty_degree_picture() {
    // VIEW= -vta -vv 182 -vh 182: pcond's cell grid of a 182° angle.
    let pic = corpus("radiance/resources/evalglare/testimage.hdr");
    let (r, _) = map_report(pic.to_str().unwrap(), &[]);
    assert_eq!(r["view"]["source"], "file");
    assert!((r["view"]["fov_deg"].as_f64().unwrap() - 115.6).abs() < 0.1, "{}", r["view"]);
}
