//! Issue 7: a killed run leaves only complete PNGs and resumes to the same
//! bytes; gaps, size changes and unwritable outputs end with clear errors.

mod util;
use std::time::{Duration, Instant};
use util::*;

#[test]
fn a_killed_run_resumes_to_the_bytes_of_an_uninterrupted_one() {
    let d = tempfile::tempdir().unwrap();
    let input = seq("noisy-static");
    let whole = d.path().join("whole/f.%04d.png");
    eyetone_ok(&["map", &input, "-o", whole.to_str().unwrap(), "-q"]);
    let part_dir = d.path().join("part");
    let part = part_dir.join("f.%04d.png");
    // Slow the run down (one thread, best compression) and kill it after frame 10.
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_eyetone"))
        .env("RAYON_NUM_THREADS", "1")
        .args([
            "map",
            &input,
            "-o",
            part.to_str().unwrap(),
            "-q",
            "--threads",
            "1",
            "--png-compression",
            "high",
        ])
        .spawn()
        .unwrap();
    let t = Instant::now();
    while t.elapsed() < Duration::from_secs(60) {
        if part_dir.exists() && pngs(&part_dir).len() >= 10 {
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let _ = child.kill();
    let _ = child.wait();
    let written = pngs(&part_dir);
    eprintln!("killed after {} frames", written.len());
    // Only complete PNGs: every file there decodes.
    for p in &written {
        let _ = read_png(p);
    }
    // Resume with the default settings (the encoder choice does not enter the
    // eye's state; the rest is written with fast deflate), then compare pixels
    // of the killed part and bytes of the resumed part.
    let killed = written.len();
    eyetone_ok(&["map", &input, "-o", part.to_str().unwrap(), "-q", "--resume", "--png-compression", "high"]);
    let (a, b) = (pngs(&part_dir), pngs(&d.path().join("whole")));
    assert_eq!(a.len(), 48);
    for (i, (x, y)) in a.iter().zip(&b).enumerate() {
        let (px, py) = (read_png(x), read_png(y));
        assert!(px.data == py.data, "frame {} differs after resume (killed at {killed})", i + 1);
    }
    // Byte-identical when both runs use the same encoder.
    let again = d.path().join("again/f.%04d.png");
    eyetone_ok(&["map", &input, "-o", again.to_str().unwrap(), "-q", "--png-compression", "high"]);
    for (x, y) in pngs(&part_dir).iter().zip(pngs(&d.path().join("again")).iter()) {
        assert!(std::fs::read(x).unwrap() == std::fs::read(y).unwrap(), "{} differs", x.display());
    }
}

#[test]
fn resume_after_deleting_the_tail_is_byte_identical() {
    let d = tempfile::tempdir().unwrap();
    let input = seq("lights-off");
    let a = d.path().join("a/f.%04d.png");
    eyetone_ok(&["map", &input, "-o", a.to_str().unwrap(), "-q"]);
    let full: Vec<Vec<u8>> = pngs(&d.path().join("a")).iter().map(|p| std::fs::read(p).unwrap()).collect();
    for p in pngs(&d.path().join("a")).iter().skip(30) {
        std::fs::remove_file(p).unwrap();
    }
    eyetone_ok(&["map", &input, "-o", a.to_str().unwrap(), "-q", "--resume"]);
    let after: Vec<Vec<u8>> = pngs(&d.path().join("a")).iter().map(|p| std::fs::read(p).unwrap()).collect();
    assert!(full == after, "resumed frames differ");
}

#[test]
fn gaps_size_changes_and_unwritable_outputs_are_clear_errors() {
    let d = tempfile::tempdir().unwrap();
    for n in [1, 2, 4, 5] {
        write_exr(&d.path().join(format!("g.{n:04}.exr")), 16, 8, |x, _| (1.0 + x as f32, 1.0, 1.0));
    }
    let pat = d.path().join("g.%04d.exr");
    let out = d.path().join("o/f.%04d.png");
    let r = eyetone(&["map", pat.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q"]);
    assert_eq!(r.status.code(), Some(1));
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(e.contains("frame 3 is missing") && e.contains("pass --allow-gaps"), "{e}");
    eyetone_ok(&["map", pat.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q", "--allow-gaps"]);
    assert_eq!(pngs(&d.path().join("o")).len(), 4);
    // A frame of another size.
    write_exr(&d.path().join("g.0003.exr"), 8, 8, |_, _| (1.0, 1.0, 1.0));
    let r =
        eyetone(&["map", pat.to_str().unwrap(), "-o", d.path().join("p/f.%04d.png").to_str().unwrap(), "-q"]);
    assert_eq!(r.status.code(), Some(1));
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(e.contains("g.0003.exr") && e.contains("8 x 8"), "{e}");
    // An output folder that cannot exist (under a regular file).
    std::fs::write(d.path().join("file"), b"x").unwrap();
    let r = eyetone(&[
        "map",
        pat.to_str().unwrap(),
        "-o",
        d.path().join("file/f.%04d.png").to_str().unwrap(),
        "-q",
        "--allow-gaps",
    ]);
    assert_eq!(r.status.code(), Some(1));
    assert!(!String::from_utf8_lossy(&r.stderr).contains("panicked"));
}

#[test]
fn a_frame_that_fails_to_decode_ends_the_run_at_either_end_and_with_any_worker_count() {
    // Eight frames; one whose header is sound (it passes the probe) but whose
    // pixel data is cut off, first or last, so the workers fail on it while
    // others decode, render or wait. The run must end (no hang), exit 1
    // naming the file and frame, and leave only whole PNGs.
    let d = tempfile::tempdir().unwrap();
    for n in 1..=8 {
        write_exr(&d.path().join(format!("c.{n:04}.exr")), 64, 48, |x, y| {
            (1.0 + x as f32, 1.0 + y as f32, 2.0)
        });
    }
    let pat = d.path().join("c.%04d.exr");
    let whole = std::fs::read(d.path().join("c.0001.exr")).unwrap();
    for bad in [1, 8] {
        for threads in ["1", "2", "5"] {
            for n in 1..=8 {
                std::fs::write(d.path().join(format!("c.{n:04}.exr")), &whole).unwrap();
            }
            let cut = &whole[..whole.len() * 2 / 3];
            std::fs::write(d.path().join(format!("c.{bad:04}.exr")), cut).unwrap();
            let out_dir = d.path().join(format!("o{bad}-{threads}"));
            let out = out_dir.join("f.%04d.png");
            let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_eyetone"))
                .args(["map", pat.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q", "--threads", threads])
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap();
            let status = wait_at_most(&mut child, Duration::from_secs(60))
                .unwrap_or_else(|| panic!("frame {bad} bad, {threads} threads: the run did not end"));
            let mut err = String::new();
            std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
            assert_eq!(status.code(), Some(1), "frame {bad}, {threads} threads: {err}");
            assert!(
                err.contains(&format!("c.{bad:04}.exr")) && err.contains(&format!("frame {bad}")),
                "{err}"
            );
            assert!(!err.contains("panicked"), "{err}");
            // Whatever was written is whole: no temporary files, every PNG
            // decodes (the resume checkpoint stays, on purpose).
            for f in std::fs::read_dir(&out_dir).into_iter().flatten().flatten() {
                let name = f.file_name().to_string_lossy().to_string();
                if is_resume_file(&name) {
                    continue;
                }
                assert!(name.ends_with(".png") && !name.starts_with('.'), "left behind: {name}");
                assert_eq!(read_png(&f.path()).width, 64, "{name}");
            }
        }
    }
}
