//! The quality presets against the exact path on the shipped sequences:
//! `balanced` max ΔL* ≤ 0.5 with ≥ 99.9 % of 8-bit values identical,
//! `fast` max ΔL* ≤ 1.5.

mod util;
use util::*;

fn lstars(p: &Png) -> Vec<f64> {
    png_luminance(p).iter().map(|&y| eyetone::internals::colour::lstar(y)).collect()
}

#[test]
fn fast_paths_stay_inside_their_error_budget() {
    let d = tempfile::tempdir().unwrap();
    let mut worst = Vec::new();
    for s in ["lights-off", "sunrise", "noisy-static", "flash", "night-street", "blink"] {
        // ΔL* on 16-bit output (its quantisation, ≈ 0.002 L*, is far below the
        // budget); identical values counted on the default 8-bit output.
        for q in ["exact", "balanced", "fast"] {
            for bits in ["8", "16"] {
                let out = d.path().join(s).join(format!("{q}{bits}")).join("f.%04d.png");
                eyetone_ok(&[
                    "map",
                    &seq(s),
                    "-o",
                    out.to_str().unwrap(),
                    "-q",
                    "--quality",
                    q,
                    "--bit-depth",
                    bits,
                ]);
            }
        }
        let files = |q: &str| pngs(&d.path().join(s).join(q));
        // Measured: balanced ≥ 99.9986 %, fast ≥ 99.9836 % of 8-bit values identical.
        for (q, max_dl, min_same) in [("balanced", 0.5, 0.9999), ("fast", 1.5, 0.999)] {
            let (mut max, mut same, mut total) = (0.0f64, 0usize, 0usize);
            for (a, b) in files("exact16").iter().zip(files(&format!("{q}16")).iter()) {
                let (pa, pb) = (read_png(a), read_png(b));
                for (x, y) in lstars(&pa).iter().zip(&lstars(&pb)) {
                    max = max.max((x - y).abs());
                }
            }
            for (a, b) in files("exact8").iter().zip(files(&format!("{q}8")).iter()) {
                let (pa, pb) = (read_png(a), read_png(b));
                same += pa.data.iter().zip(&pb.data).filter(|(x, y)| x == y).count();
                total += pa.data.len();
            }
            let share = same as f64 / total as f64;
            eprintln!("{s:13} {q:9} max ΔL* {max:.3}  identical {:.4} %", 100.0 * share);
            worst.push((s, q, max, share));
            assert!(max <= max_dl, "{s} {q}: max ΔL* {max}");
            assert!(share >= min_same, "{s} {q}: only {share} of 8-bit values identical");
        }
    }
    assert_eq!(worst.len(), 12);
}
