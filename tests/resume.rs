//! Resume: a run killed with SIGKILL and resumed leaves the PNGs it had
//! written untouched, decodes and renders only the missing frames and ends
//! byte-identical to an uninterrupted run, its report whole.

mod util;
use serde_json::Value;
use std::os::unix::fs::MetadataExt;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};
use util::*;

const FRAMES: usize = 96;

/// A 960 × 540 room whose light dims over the shot, in cd/m².
fn make_input(dir: &Path) {
    for t in 0..FRAMES {
        let k = 10f32.powf(-2.0 * t as f32 / FRAMES as f32);
        write_exr(&dir.join(format!("in.{:04}.exr", t + 1)), 960, 540, |x, y| {
            let v = (1.0 + ((x / 24 + y / 24) % 5) as f32) * 20.0 * k;
            if (x as i32 - 300).pow(2) + (y as i32 - 200).pow(2) < 400 {
                (3e4 * k, 2.5e4 * k, 2e4 * k)
            } else {
                (v, v * 0.9, v * 0.7)
            }
        });
    }
}

fn map(input: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["map", input.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q", "--threads", "1"];
    args.extend_from_slice(extra);
    eyetone(&args)
}

fn stamps(dir: &Path) -> Vec<(String, u64, i64, i64)> {
    pngs(dir)
        .iter()
        .map(|p| {
            let m = std::fs::metadata(p).unwrap();
            (p.file_name().unwrap().to_string_lossy().into(), m.ino(), m.mtime(), m.mtime_nsec())
        })
        .collect()
}

#[test]
fn a_killed_run_resumes_where_it_stopped() {
    let d = tempfile::tempdir().unwrap();
    make_input(d.path());
    let input = d.path().join("in.%04d.exr");
    // The uninterrupted run.
    let whole = d.path().join("whole");
    let whole_report = whole.join("r.json");
    assert!(map(&input, &whole.join("f.%04d.png"), &["--report", whole_report.to_str().unwrap()])
        .status
        .success());
    // The same, killed once a few frames are written.
    let part = d.path().join("part");
    std::fs::create_dir_all(&part).unwrap();
    let out = part.join("f.%04d.png");
    let mut child = Command::new(env!("CARGO_BIN_EXE_eyetone"))
        .args(["map", input.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q", "--threads", "1"])
        .spawn()
        .unwrap();
    let start = Instant::now();
    while pngs(&part).len() < 8 && start.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let before = stamps(&part);
    assert!(
        before.len() >= 8 && before.len() < FRAMES,
        "killed mid-sequence: {} of {FRAMES} frames",
        before.len()
    );
    std::thread::sleep(Duration::from_millis(20));
    let report = part.join("r.json");
    let o = map(&input, &out, &["--resume", "--report", report.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The frames written before the kill are untouched.
    let after = stamps(&part);
    assert_eq!(&after[..before.len()], &before[..], "PNGs written before the kill were touched");
    // Only the missing frames were decoded and rendered.
    let r: Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(r["resumed"]["on_disk"].as_u64().unwrap() as usize, before.len());
    assert_eq!(r["resumed"]["rendered"].as_u64().unwrap() as usize, FRAMES - before.len());
    // The report covers the whole run: the frames on disk from the journal
    // (with the times they took then), the rest as rendered now.
    let frames = r["frames"].as_array().unwrap();
    assert_eq!(frames.len(), FRAMES);
    for (k, f) in frames.iter().enumerate() {
        assert_eq!(f["frame"], k as u64 + 1);
    }
    assert!(frames[0]["times"]["decode_ms"].as_f64().unwrap() > 0.0, "frame 1's times are the first run's");
    let uninterrupted: Value = serde_json::from_slice(&std::fs::read(whole.join("r.json")).unwrap()).unwrap();
    for key in ["adaptation_cd_m2", "curve", "cut", "mode", "target_cd_m2"] {
        for (a, b) in frames.iter().zip(uninterrupted["frames"].as_array().unwrap()) {
            assert_eq!(a[key], b[key], "frame {}: {key}", a["frame"]);
        }
    }
    assert!(
        r["resumed"]["reanalysed"].as_u64().unwrap() <= 1,
        "the checkpoint lags a frame at most: {}",
        r["resumed"]
    );
    // Byte-identical to the uninterrupted run.
    let (a, b) = (pngs(&whole), pngs(&part));
    assert_eq!(a.len(), FRAMES);
    assert_eq!(b.len(), FRAMES);
    for (x, y) in a.iter().zip(&b) {
        assert!(std::fs::read(x).unwrap() == std::fs::read(y).unwrap(), "{} differs", y.display());
    }

    // Resuming the finished folder writes nothing, and decodes nothing.
    let o = map(&input, &out, &["--resume", "--report", report.to_str().unwrap()]);
    assert!(o.status.success());
    let r: Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(r["resumed"]["from_checkpoint"].as_u64().unwrap() as usize, FRAMES, "{}", r["resumed"]);
    assert_eq!(r["resumed"]["rendered"], 0);
    assert_eq!(stamps(&part), after);

    // A checkpoint made with other options is refused, naming them.
    let o = map(&input, &out, &["--resume", "--operator", "ward94"]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("checkpoint") && err.contains("operator"), "{err}");
    assert!(err.contains("run without --resume"), "the CLI names the way past it: {err}");
    // So is one made for another bit depth, by its flags.
    let o = map(&input, &out, &["--resume", "--bit-depth", "16"]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--bit-depth or --png-compression"), "{err}");

    // So is one whose frames another eyetone's output wrote (another
    // OUTPUT_VERSION, or one from before it was recorded).
    let ckpt = part.join(".f.####.png.eyetone-checkpoint.json");
    let kept = std::fs::read(&ckpt).unwrap();
    let mut v: Value = serde_json::from_slice(&kept).unwrap();
    assert_eq!(v["output_version"], eyetone::OUTPUT_VERSION, "the checkpoint records it");
    for other in [Some(eyetone::OUTPUT_VERSION + 1), None] {
        match other {
            Some(n) => v["output_version"] = n.into(),
            None => drop(v.as_object_mut().unwrap().remove("output_version")),
        }
        std::fs::write(&ckpt, serde_json::to_vec(&v).unwrap()).unwrap();
        let o = map(&input, &out, &["--resume"]);
        assert_eq!(o.status.code(), Some(1));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains(".f.####.png.eyetone-checkpoint.json") && err.contains("whose output differs"),
            "{err}"
        );
        assert_eq!(stamps(&part), after, "nothing written");
    }
    std::fs::write(&ckpt, kept).unwrap();

    // Without a checkpoint, the frames on disk are analysed, not rendered.
    std::fs::remove_file(&ckpt).unwrap();
    for p in &b[FRAMES / 2..] {
        std::fs::remove_file(p).unwrap();
    }
    let o = map(&input, &out, &["--resume", "--report", report.to_str().unwrap()]);
    assert!(o.status.success());
    let r: Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(r["resumed"]["reanalysed"].as_u64().unwrap() as usize, FRAMES / 2);
    assert_eq!(r["resumed"]["rendered"].as_u64().unwrap() as usize, FRAMES - FRAMES / 2);
    for (x, y) in a.iter().zip(&pngs(&part)) {
        assert!(std::fs::read(x).unwrap() == std::fs::read(y).unwrap(), "{} differs", y.display());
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
