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
    let d = tempfile::tempdir().unwrap();
    let report = d.path().join("r.json");
    let out = d.path().join("f.%04d.png");
    eyetone_ok(&["map", input, "-o", out.to_str().unwrap(), "--report", report.to_str().unwrap(), "-q"]);
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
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
