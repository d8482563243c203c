//! Every failure ends the run: a panic or an error injected in any stage of
//! one frame (`EYETONE_FAULT`, compiled into test builds only), or a frame
//! that cannot be decoded, ends `map` with exit 1 naming the frame (and the
//! stage), in bounded time, with any worker count, leaving only whole PNGs.

mod util;
use std::process::{Command, Stdio};
use std::time::Duration;
use util::*;

#[test]
fn a_fault_in_any_stage_ends_the_run_naming_the_frame() {
    // The hook is compiled in with debug assertions only (`cargo test`).
    if !cfg!(debug_assertions) {
        eprintln!("skipped: a build without debug assertions has no fault hook");
        return;
    }
    let d = tempfile::tempdir().unwrap();
    // More frames than a run keeps in flight, so a lost permit would hang it.
    for n in 1..=16 {
        write_exr(&d.path().join(format!("in.{n:04}.exr")), 64, 36, |x, y| {
            (1.0 + (x * y % 7) as f32 + n as f32, 2.0, 3.0)
        });
    }
    let input = d.path().join("in.%04d.exr");
    for stage in ["decode", "statistics", "plan", "render", "encode", "write"] {
        for threads in ["1", "2"] {
            for how in ["panic", "error"] {
                let out = d.path().join(format!("{stage}-{threads}-{how}"));
                let pattern = out.join("f.%04d.png");
                let mut child = Command::new(env!("CARGO_BIN_EXE_eyetone"))
                    .args([
                        "map",
                        input.to_str().unwrap(),
                        "-o",
                        pattern.to_str().unwrap(),
                        "-q",
                        "--threads",
                        threads,
                    ])
                    .env("EYETONE_FAULT", format!("{stage}:5:{how}"))
                    .env("RUST_BACKTRACE", "0")
                    .stderr(Stdio::piped())
                    .spawn()
                    .unwrap();
                let status = wait_at_most(&mut child, Duration::from_secs(30))
                    .unwrap_or_else(|| panic!("{stage} {how} with {threads} thread(s): the run hung"));
                let mut err = String::new();
                std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
                assert_eq!(status.code(), Some(1), "{stage} {how} {threads}: {err}");
                assert!(err.contains("frame 5") && err.contains(stage), "{stage} {how} {threads}: {err}");
                // One clean line naming the file and frame, with the panic's
                // text: no panic report, no backtrace.
                assert_eq!(err.lines().filter(|l| !l.starts_with("eyetone: note")).count(), 1, "{err}");
                assert!(err.contains("in.0005.exr: frame 5"), "{err}");
                if how == "panic" {
                    assert!(err.contains(&format!("injected panic in {stage}")), "the panic's text: {err}");
                }
                assert!(!err.contains("panicked at") && !err.contains("backtrace"), "{err}");
                // Only whole frames, and none from the failed one on.
                for p in pngs(&out) {
                    let n: usize = p.file_stem().unwrap().to_string_lossy()[2..].parse().unwrap();
                    assert!(n < 5, "{stage} {how}: frame {n} written after the failure");
                    read_png(&p);
                }
                let stray = std::fs::read_dir(&out).map_or(0, |r| {
                    r.filter(|e| e.as_ref().unwrap().file_name().to_string_lossy().ends_with(".tmp")).count()
                });
                assert_eq!(stray, 0, "{stage} {how}: temporary files left");
            }
        }
    }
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
