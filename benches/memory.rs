//! Peak memory and run time of `eyetone map` (the binary, one process per
//! run, default options) against sequence length and resolution. Peak memory
//! is the child's maximum resident set from `wait4`. Prints a Markdown table.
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
}
