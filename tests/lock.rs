//! One run at a time writes a frame: a second run into frames a live run
//! holds is refused, naming it; a killed run's lock and temporaries are
//! taken over; farm chunks of other ranges render side by side.

mod util;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use util::*;

/// 12 frames of 64 × 36 into `dir/in.%04d.exr`.
fn input(dir: &Path) -> PathBuf {
    for n in 1..=12 {
        write_exr(&dir.join(format!("in.{n:04}.exr")), 64, 36, |x, y| (1.0 + (x + y) as f32, 2.0, n as f32));
    }
    dir.join("in.%04d.exr")
}

/// `eyetone ARGS`, held two seconds at frame `hold`'s write (test builds).
fn spawn(args: &[&str], hold: Option<i64>) -> Child {
    let mut c = Command::new(env!("CARGO_BIN_EXE_eyetone"));
    c.args(args).stdout(Stdio::null()).stderr(Stdio::piped());
    if let Some(n) = hold {
        c.env("EYETONE_FAULT", format!("write:{n}:sleep"));
    }
    c.spawn().unwrap()
}

/// Whether this build has the fault hook that holds a run (debug
/// assertions, as `cargo test` builds); says so when it has not.
fn held_runs_possible() -> bool {
    if !cfg!(debug_assertions) {
        eprintln!("not run: a build without debug assertions has no hook to hold a run");
    }
    cfg!(debug_assertions)
}

fn finish(c: Child) -> (Option<i32>, String) {
    let o = c.wait_with_output().unwrap();
    (o.status.code(), String::from_utf8_lossy(&o.stderr).into_owned())
}

fn locks(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".eyetone-lock"))
        .collect()
}

fn wait_for(what: &str, f: impl Fn() -> bool) {
    let t = Instant::now();
    while !f() {
        assert!(t.elapsed() < Duration::from_secs(30), "waited too long for {what}");
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn a_second_run_into_a_live_runs_frames_is_refused_naming_it() {
    if !held_runs_possible() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let input = input(d.path());
    let out = d.path().join("out");
    let pattern = out.join("f.%04d.png");
    let (i, o) = (input.to_str().unwrap(), pattern.to_str().unwrap());
    let first = spawn(&["map", i, "-o", o, "-q"], Some(3));
    wait_for("the first run's lock", || locks(&out) == vec![".f.####.png.1-12.eyetone-lock".to_string()]);
    let (code, err) = finish(spawn(&["map", i, "-o", o, "-q", "--operator", "linear"], None));
    assert_eq!(code, Some(1), "{err}");
    let pid = first.id().to_string();
    assert!(
        err.contains(&format!("another eyetone run (process {pid} on ")) && err.contains(" UTC)"),
        "{err}"
    );
    assert!(err.contains(".f.####.png.1-12.eyetone-lock"), "names the lock: {err}");
    let (code, err) = finish(first);
    assert_eq!(code, Some(0), "{err}");
    assert!(locks(&out).is_empty(), "the lock goes with its run");
    // Only the first run's frames, all of them: no mix.
    let alone = d.path().join("alone/f.%04d.png");
    eyetone_ok(&["map", i, "-o", alone.to_str().unwrap(), "-q"]);
    for (a, b) in pngs(&out).iter().zip(pngs(&d.path().join("alone"))) {
        assert_eq!(std::fs::read(a).unwrap(), std::fs::read(b).unwrap(), "{}", a.display());
    }
}

#[test]
fn two_runs_started_together_one_writes() {
    if !held_runs_possible() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let input = input(d.path());
    let pattern = d.path().join("out/f.%04d.png");
    let (i, o) = (input.to_str().unwrap(), pattern.to_str().unwrap());
    // Both held at their first write, so they overlap whoever starts first.
    let a = spawn(&["map", i, "-o", o, "-q"], Some(1));
    let b = spawn(&["map", i, "-o", o, "-q", "--operator", "linear"], Some(1));
    let (ra, rb) = (finish(a), finish(b));
    let codes = [ra.0, rb.0];
    assert!(
        codes.contains(&Some(0)) && codes.contains(&Some(1)),
        "one writes, one is refused: {ra:?} {rb:?}"
    );
    let refused = if ra.0 == Some(1) { &ra.1 } else { &rb.1 };
    assert!(refused.contains("another eyetone run"), "{refused}");
}

#[test]
fn a_killed_runs_lock_and_temporaries_are_taken_over() {
    let d = tempfile::tempdir().unwrap();
    let input = input(d.path());
    let out = d.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    let pattern = out.join("f.%04d.png");
    let (i, o) = (input.to_str().unwrap(), pattern.to_str().unwrap());
    // What a run killed with -9 leaves: its lock, a truncated temporary PNG
    // and a checkpoint's temporary (pid 4194304 is beyond Linux's pid_max).
    let dead = r#"{"pid":4194304,"host":"HOST","started_unix_s":1798059845,"frames":[1,12]}"#;
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap_or_default().trim().to_string();
    std::fs::write(out.join(".f.####.png.1-12.eyetone-lock"), dead.replace("HOST", &host)).unwrap();
    std::fs::write(out.join(".f.0007.png.4194304.tmp"), b"\x89PNG trunc").unwrap();
    std::fs::write(out.join("..f.####.png.eyetone-checkpoint.json.4194304.tmp"), b"{").unwrap();
    // Someone else's temporary of another pattern is left alone.
    std::fs::write(out.join(".other.0007.png.4194304.tmp"), b"x").unwrap();
    let (code, err) = finish(spawn(&["map", i, "-o", o, "-q", "--resume"], None));
    assert_eq!(code, Some(0), "the stale lock is taken over: {err}");
    let left: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.') && !is_resume_file(n))
        .collect();
    assert_eq!(left, vec![".other.0007.png.4194304.tmp".to_string()]);
    // A live lock from another machine cannot be checked: it is refused.
    let far = dead.replace("HOST", "render-node-7").replace("4194304", "1");
    std::fs::write(out.join(".f.####.png.1-12.eyetone-lock"), far).unwrap();
    let (code, err) = finish(spawn(&["map", i, "-o", o, "-q"], None));
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("process 1 on render-node-7, started 2026-12-23 21:04:05 UTC"), "{err}");
}

#[test]
fn farm_chunks_of_other_ranges_render_side_by_side() {
    if !held_runs_possible() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let input = input(d.path());
    let i = input.to_str().unwrap();
    let (stats, state) = (d.path().join("s.json"), d.path().join("state.json"));
    eyetone_ok(&["analyze", i, "--stats", stats.to_str().unwrap()]);
    eyetone_ok(&["plan", stats.to_str().unwrap(), "--state", state.to_str().unwrap()]);
    let o = d.path().join("farm/f.%04d.png");
    let chunk = |frames: &str, hold| {
        spawn(
            &[
                "render",
                i,
                "-o",
                o.to_str().unwrap(),
                "--state",
                state.to_str().unwrap(),
                "--frames",
                frames,
                "-q",
            ],
            hold,
        )
    };
    let (a, b) = (chunk("1-6", Some(2)), chunk("7-12", Some(8)));
    let (ra, rb) = (finish(a), finish(b));
    assert_eq!((ra.0, rb.0), (Some(0), Some(0)), "{ra:?} {rb:?}");
    assert_eq!(pngs(&d.path().join("farm")).len(), 12);
    // Overlapping chunks are not.
    let (a, b) = (chunk("1-6", Some(2)), chunk("5-12", Some(8)));
    let codes = [finish(a).0, finish(b).0];
    assert!(codes.contains(&Some(1)), "{codes:?}");
}
