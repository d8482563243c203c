//! What a run may cost in memory: acuity's working memory is bounded by the
//! frame's pixels on tall and wide strips alike, and the estimate a frame is
//! refused by (`--memory-limit`) bounds the run's measured peak, refuses a
//! run under it before anything is allocated, and admits it at exactly it.
//! (`benches/memory_estimate.rs` holds the estimate within 1.5 × the peak
//! over every option set.)

mod util;
use util::*;

/// A 24 MB strip of `w × h` pixels, written by a child process (this test
/// binary, running [`write_strip`]): a child's peak resident set starts at
/// its parent's high-water mark, which writing the strip here would raise
/// past what is measured.
fn strip(d: &std::path::Path, name: &str, w: usize, h: usize) -> String {
    let input = d.join(name);
    let status = std::process::Command::new(std::env::current_exe().unwrap())
        .args(["--ignored", "--exact", "write_strip", "--quiet"])
        .env("EYETONE_TEST_STRIP", format!("{}:{w}:{h}", input.display()))
        .status()
        .unwrap();
    assert!(status.success() && input.exists(), "writing {name}");
    input.to_string_lossy().into_owned()
}

/// Writes the strip `EYETONE_TEST_STRIP` (`path:w:h`) names; run by [`strip`].
#[test]
#[ignore = "run by the memory tests in a child process"]
fn write_strip() {
    let spec = std::env::var("EYETONE_TEST_STRIP").expect("EYETONE_TEST_STRIP");
    let mut parts = spec.rsplitn(3, ':');
    let (h, w, path) = (parts.next().unwrap(), parts.next().unwrap(), parts.next().unwrap());
    write_exr(std::path::Path::new(path), w.parse().unwrap(), h.parse().unwrap(), |x, y| {
        let v = 1.0 + 0.5 * ((x + y) as f32 / 50.0).sin();
        (v, v, v)
    });
}

/// One test, not two: a child's peak starts at the test process's resident
/// set, which another test's thread writing a strip would raise.
#[test]
fn strips_cost_about_their_pixels_and_the_estimate_bounds_their_peak() {
    acuity_on_a_strip_costs_about_the_frame();
    the_estimate_bounds_the_peak_and_refuses_before_allocating();
}

fn acuity_on_a_strip_costs_about_the_frame() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o.png");
    let o = out.to_str().unwrap();
    for (name, w, h) in [("tall.exr", 1, 2_000_000), ("wide.exr", 2_000_000, 1)] {
        let input = strip(d.path(), name, w, h);
        let run = |acuity: &str| {
            let args = [
                "map",
                &input,
                "-o",
                o,
                "-q",
                "--threads",
                "2",
                "--acuity",
                acuity,
                "--memory-limit",
                "8000",
            ];
            eyetone_peak_rss(&args)
        };
        let (on, off) = (run("on"), run("off"));
        eprintln!("{w} x {h}: peak {} MB with acuity, {} MB without", on >> 20, off >> 20);
        // Before, a level of taps a frame tall (tall: 572 MB) or a frame
        // wide (wide: 443 MB) for each pyramid level: 4-10 × the peak
        // without acuity. The pyramid, a frame's planes at most, and the
        // rows' working space remain.
        assert!(on < off * 8 / 5, "{w} x {h}: {} MB with acuity, {} MB without", on >> 20, off >> 20);
    }
}

fn the_estimate_bounds_the_peak_and_refuses_before_allocating() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o.png");
    let o = out.to_str().unwrap();
    for (name, w, h) in [("tall.exr", 1, 2_000_000), ("wide.exr", 2_000_000, 1), ("square.exr", 1414, 1414)] {
        let input = strip(d.path(), name, w, h);
        for acuity in ["on", "off"] {
            let args = ["map", &input, "-o", o, "-q", "--threads", "2", "--acuity", acuity];
            let estimate = eyetone_estimate(&args);
            // Refused from its header under a limit just below the estimate:
            // its planes (24 MB) are never allocated. The file is read (the
            // tall strip's chunk table is past the first MiB a probe reads).
            let below = ((estimate >> 20) - 1).to_string();
            let mut tight = args.to_vec();
            tight.extend(["--memory-limit", &below]);
            let (code, e, refused_peak) = eyetone_rss(&tight);
            assert_eq!(code, Some(1), "{e}");
            assert!(e.contains(name) && e.contains(&format!("a run of {w} x {h} frames needs about")), "{e}");
            assert!(refused_peak < 40 << 20, "refused at a peak of {} MB", refused_peak >> 20);
            // Admitted at the estimate (as said, rounded to the MB), and its
            // peak stays under it.
            let at = ((estimate >> 20) + 1).to_string();
            let mut room = args.to_vec();
            room.extend(["--memory-limit", &at]);
            let peak = eyetone_peak_rss(&room);
            eprintln!(
                "{w} x {h}, acuity {acuity}: peak {} MB, estimate {} MB, refused at a peak of {} MB",
                peak >> 20,
                estimate >> 20,
                refused_peak >> 20
            );
            assert!(
                peak <= estimate,
                "{w} x {h}, acuity {acuity}: peak {} MB over {} MB",
                peak >> 20,
                estimate >> 20
            );
        }
    }
}
