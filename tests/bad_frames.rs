//! A broken frame (every pixel NaN, infinite or negative: a failed render)
//! is missing data, not darkness: it is shown black, the eye holds its
//! state through it, and the run says so.

mod util;
use std::path::Path;
use util::*;

/// A steady lit room, 24 frames of 96 × 54 into `dir`, frame `bad` (if
/// any) filled with `value`.
fn shot(dir: &Path, bad: Option<(usize, f32)>) -> String {
    std::fs::create_dir_all(dir).unwrap();
    for n in 1..=24 {
        let broken = bad.filter(|(b, _)| *b == n).map(|(_, v)| v);
        write_exr(&dir.join(format!("in.{n:04}.exr")), 96, 54, |x, y| match broken {
            Some(v) => (v, v, v),
            None => {
                let wall = 20.0 + 60.0 * ((x / 12 + y / 9) % 3) as f32;
                if (40..48).contains(&x) && (10..16).contains(&y) {
                    (3000.0, 2800.0, 2500.0)
                } else {
                    (wall, wall * 0.9, wall * 0.8)
                }
            }
        });
    }
    dir.join("in.%04d.exr").to_string_lossy().into_owned()
}

fn map(input: &str, out: &Path) -> String {
    let o = eyetone_ok(&["map", input, "-o", out.join("f.%04d.png").to_str().unwrap(), "-q"]);
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn a_broken_frame_in_a_steady_shot_leaves_every_later_frame_as_it_was() {
    let d = tempfile::tempdir().unwrap();
    let clean = shot(&d.path().join("clean"), None);
    map(&clean, &d.path().join("clean-out"));
    let want = pngs(&d.path().join("clean-out"));
    for (name, v) in [("nan", f32::NAN), ("inf", f32::INFINITY), ("neg", -5.0)] {
        let input = shot(&d.path().join(name), Some((12, v)));
        let out = d.path().join(format!("{name}-out"));
        let err = map(&input, &out);
        let got = pngs(&out);
        for (k, (a, b)) in want.iter().zip(&got).enumerate() {
            let same = std::fs::read(a).unwrap() == std::fs::read(b).unwrap();
            assert_eq!(
                same,
                k != 11,
                "{name}: frame {} {}",
                k + 1,
                if same { "unchanged" } else { "changed" }
            );
        }
        assert!(read_png(&got[11]).data.iter().all(|&v| v == 0.0), "{name}: the broken frame is black");
        assert!(
            err.contains("1 frame(s) hold no valid pixel, only NaN, infinite or negative ones (12)")
                && err.contains("the eye held its state"),
            "{name}: {err}"
        );
    }
}

#[test]
fn a_broken_first_frame_starts_the_eye_on_the_next() {
    let d = tempfile::tempdir().unwrap();
    let input = shot(&d.path().join("a"), Some((1, f32::NAN)));
    map(&input, &d.path().join("out"));
    // The same shot from frame 2: the eye starts there either way.
    let rest = d.path().join("rest");
    eyetone_ok(&["map", &input, "-o", rest.join("f.%04d.png").to_str().unwrap(), "-q", "--frames", "2-24"]);
    for (a, b) in pngs(&d.path().join("out"))[1..].iter().zip(pngs(&rest)) {
        assert_eq!(std::fs::read(a).unwrap(), std::fs::read(&b).unwrap(), "{}", a.display());
    }
}

#[test]
fn a_frame_with_a_few_bad_pixels_is_mapped_and_said() {
    let d = tempfile::tempdir().unwrap();
    let err = map(&seq("noisy-static"), d.path());
    assert!(
        err.contains("frame(s) have bad pixels (") && err.contains("NaN") && err.contains("read as 0"),
        "{err}"
    );
}

#[test]
fn a_single_file_with_bad_pixels_is_named_as_one() {
    // One file has no frame numbers: the note says so instead of "frames ".
    let d = tempfile::tempdir().unwrap();
    let exr = d.path().join("still.exr");
    write_exr(&exr, 32, 16, |x, _| if x == 3 { (f32::NAN, 1.0, 1.0) } else { (50.0, 50.0, 50.0) });
    let o =
        eyetone_ok(&["map", exr.to_str().unwrap(), "-o", d.path().join("still.png").to_str().unwrap(), "-q"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("negative in all; a single file): read as 0"), "{err}");
}
