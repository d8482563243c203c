//! What a frame may cost in memory: acuity's tables are bounded by the
//! frame's pixels, not by its height (a tall, thin frame); on a wide strip
//! its column taps are counted in the estimate, which refuses the frame
//! under a tight limit before anything is allocated and bounds its peak.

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

    // 2,000,000 × 1: the same pixels, in a row. Acuity's taps, 12 bytes a
    // column for each of 22 levels, make the estimate 542 MB: over a
    // 250 MB frame limit (--memory-limit 2000), refused from the header.
    let input = d.path().join("wide.exr");
    write_exr(&input, 2_000_000, 1, |x, _| {
        let v = 1.0 + 0.5 * (x as f32 / 50.0).sin();
        (v, v, v)
    });
    let out = d.path().join("wide.png");
    let (i, o) = (input.to_str().unwrap(), out.to_str().unwrap());
    let refused = eyetone(&["map", i, "-o", o, "-q", "--acuity", "on", "--memory-limit", "2000"]);
    assert_eq!(refused.status.code(), Some(1));
    let e = String::from_utf8_lossy(&refused.stderr);
    assert!(e.contains("needs about 542") && e.contains("2000000 x 1"), "{e}");
    assert!(children_peak_rss() < 200 << 20, "refused before its planes were allocated");
    // With room, it maps, and its peak stays under the estimate.
    eyetone_ok(&["map", i, "-o", o, "-q", "--acuity", "on", "--memory-limit", "8000"]);
    let peak = children_peak_rss();
    eprintln!("wide strip: peak resident memory {} MB, estimate 542 MB", peak >> 20);
    assert!(peak < 542 << 20, "peak {} MB over the 542 MB estimate", peak >> 20);
}
