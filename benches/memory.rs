//! Peak memory and run time of `eyetone map` (the binary, one process per
//! run, default options) against sequence length and resolution. Peak memory
//! is the child's maximum resident set from `wait4`. Prints a Markdown table.
//! Then noisy 4K PIZ frames (render noise 2.0, about 82 % of raw): three
//! runs of 24 frames and one of 240 (the 24 ten times over); exits 1 unless
//! the long run peaks within 10 % of the short runs' median.
//!
//! `cargo bench --bench memory` (`EYETONE_BENCH_LONG`, default 500 frames).

mod common;

use exr::prelude::Compression;
use std::process::Command;
use std::time::Instant;

/// Runs the binary and returns (wall seconds, peak resident set in MiB).
fn run(args: &[&str]) -> (f64, f64) {
    let t = Instant::now();
    // Reaped by wait4 below, which also gives its resource usage.
    #[allow(clippy::zombie_processes)]
    let child = Command::new(env!("CARGO_BIN_EXE_eyetone")).args(args).spawn().expect("start eyetone");
    let mut status = 0i32;
    // SAFETY: a zeroed rusage is valid; wait4 fills it for our own child.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let pid = unsafe { libc::wait4(child.id() as i32, &mut status, 0, &mut usage) };
    assert!(pid > 0 && libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0, "eyetone {args:?} failed");
    (t.elapsed().as_secs_f64(), usage.ru_maxrss as f64 / 1024.0)
}

fn main() {
    let long: usize = std::env::var("EYETONE_BENCH_LONG").ok().and_then(|v| v.parse().ok()).unwrap_or(500);
    println!("| size | frames | wall s | ms/frame | frames/s | peak RSS MiB |");
    println!("|---|---|---|---|---|---|");
    for (w, h, lengths) in [(960, 540, vec![50, 200, long]), (1920, 1080, vec![50]), (3840, 2160, vec![20])] {
        let n = *lengths.iter().max().expect("a length");
        let dir = tempfile::tempdir().expect("tempdir");
        common::make_frames(dir.path(), w, h, n, Compression::ZIP16);
        let input = dir.path().join("f.%04d.exr").to_string_lossy().to_string();
        if w == 960 {
            if let Ok(keep) = std::env::var("EYETONE_BENCH_KEEP") {
                // Leave a copy of the long sequence for profiling by hand.
                std::fs::create_dir_all(&keep).expect("keep folder");
                for i in 1..=n {
                    let name = format!("f.{i:04}.exr");
                    std::fs::copy(dir.path().join(&name), std::path::Path::new(&keep).join(&name))
                        .expect("copy");
                }
            }
        }
        for len in lengths {
            let out = tempfile::tempdir().expect("tempdir");
            let output = out.path().join("m.%04d.png").to_string_lossy().to_string();
            let frames = format!("1-{len}");
            let (s, rss) = run(&["map", &input, "-o", &output, "--frames", &frames, "-q"]);
            println!(
                "| {w}x{h} | {len} | {s:.1} | {:.1} | {:.1} | {rss:.0} |",
                1e3 * s / len as f64,
                len as f64 / s
            );
        }
    }
    flat_over_length();
}

/// The 4K noisy PIZ check: a run of 240 frames peaks within 10 % of a run of 24.
fn flat_over_length() {
    let dir = tempfile::tempdir().expect("tempdir");
    common::make_frames_with_noise(dir.path(), 3840, 2160, 24, Compression::PIZ, 2.0);
    // 240 frames: the 24 in order, ten times (consecutive frames differ, so
    // none is a repeat).
    let long = dir.path().join("long");
    std::fs::create_dir(&long).expect("folder");
    for i in 0..240 {
        let from = dir.path().join(format!("f.{:04}.exr", i % 24 + 1));
        std::os::unix::fs::symlink(from, long.join(format!("f.{:04}.exr", i + 1))).expect("link");
    }
    let map = |input: &std::path::Path| {
        let out = tempfile::tempdir().expect("tempdir");
        let output = out.path().join("m.%04d.png").to_string_lossy().to_string();
        run(&["map", &input.join("f.%04d.exr").to_string_lossy(), "-o", &output, "-q"])
    };
    let mut short: Vec<f64> = (0..3).map(|_| map(dir.path()).1).collect();
    let (s, long_rss) = map(&long);
    let median = common::median(&mut short);
    println!("\n| 3840x2160 noisy PIZ | frames | peak RSS MiB |");
    println!("|---|---|---|");
    println!(
        "| three runs | 24 | {} (median {median:.0}) |",
        short.iter().map(|r| format!("{r:.0}")).collect::<Vec<_>>().join(", ")
    );
    println!("| one run, {s:.0} s | 240 | {long_rss:.0} ({:+.1} %) |", 100.0 * (long_rss / median - 1.0));
    if long_rss > 1.10 * median {
        eprintln!(
            "the 240-frame run peaks {:.0} % over the 24-frame runs' median",
            100.0 * (long_rss / median - 1.0)
        );
        std::process::exit(1);
    }
}
