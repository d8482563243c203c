//! What a frame may cost in memory: acuity's tables are bounded by the
//! frame's pixels, not by its height (a tall, thin frame).

mod util;
use util::*;

#[test]
fn acuity_on_a_tall_thin_frame_costs_about_the_frame() {
    // 1 × 2,000,000: 24 MB of planes. Acuity's per-level row taps, a level
    // of them a frame tall, took 572 MB here before they were made per row.
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("thin.exr");
    write_exr(&input, 1, 2_000_000, |_, y| {
        let v = 1.0 + 0.5 * (y as f32 / 50.0).sin();
        (v, v, v)
    });
    let out = d.path().join("thin.png");
    eyetone_ok(&["map", input.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q", "--acuity", "on"]);
    let peak = children_peak_rss();
    eprintln!("peak resident memory: {} MB", peak >> 20);
    assert!(peak < 200 << 20, "peak {} MB for a 24 MB frame", peak >> 20);
}
