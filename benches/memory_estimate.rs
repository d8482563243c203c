//! The memory estimate against the measured peak: `eyetone map` runs every
//! option set on small, square, tall, thin and wide frames, at one and two
//! threads, and each run's peak resident set (the most of three runs, from
//! `wait4`) must lie under the estimate eyetone refuses frames by
//! (`--memory-limit`, read from its own refusal) and the estimate within
//! 1.5 × the peak. Prints a Markdown table; exits 1 on a miss.
//!
//! `cargo bench --bench memory_estimate`. The frames are dim (0.001 cd/m² a
//! unit), so `--acuity auto` runs the blur the estimate counts, but where a
//! frame is too coarse for it to be needed at this light (a 1-pixel-wide
//! strip) and it ran on no frame: then the estimate still counts it (a
//! darker frame would need it), and the 1.5 × bound is held by the estimate
//! without it (`--acuity off`).

mod common;

use exr::prelude::Compression;
use std::process::Command;

/// Peak resident set of a successful `eyetone` run, MiB.
fn peak_mib(args: &[&str]) -> f64 {
    // Reaped by wait4 below, which also gives its resource usage.
    #[allow(clippy::zombie_processes)]
    let child = Command::new(env!("CARGO_BIN_EXE_eyetone"))
        .args(args)
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("start eyetone");
    let mut status = 0i32;
    // SAFETY: a zeroed rusage is valid; wait4 fills it for our own child.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let pid = unsafe { libc::wait4(child.id() as i32, &mut status, 0, &mut usage) };
    assert!(pid > 0 && libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0, "eyetone {args:?} failed");
    usage.ru_maxrss as f64 / 1024.0
}

/// The estimate eyetone gives when it refuses the run, MiB ("needs about N MB").
fn estimate_mib(args: &[&str]) -> f64 {
    let mut args = args.to_vec();
    args.extend(["--memory-limit", "1"]);
    let out = Command::new(env!("CARGO_BIN_EXE_eyetone")).args(&args).output().expect("run eyetone");
    let err = String::from_utf8_lossy(&out.stderr);
    let at =
        err.find("needs about ").unwrap_or_else(|| panic!("no estimate in {err}")) + "needs about ".len();
    let words: Vec<&str> = err[at..].split_whitespace().take(2).collect();
    let n: f64 = words[0].parse().expect("a number");
    match words[1] {
        "KB" => n / 1024.0,
        "MB" => n,
        "GB" => n * 1024.0,
        unit => panic!("unit {unit} in {err}"),
    }
}

fn main() {
    let shapes: [(&str, usize, usize, Compression); 7] = [
        ("small", 64, 64, Compression::ZIP16),
        ("1080p ZIP", 1920, 1080, Compression::ZIP16),
        ("1080p PIZ", 1920, 1080, Compression::PIZ),
        ("1080p raw", 1920, 1080, Compression::Uncompressed),
        ("tall 1 x 2M", 1, 2_000_000, Compression::ZIP16),
        ("thin 500k x 4", 500_000, 4, Compression::ZIP16),
        ("wide 2M x 1", 2_000_000, 1, Compression::ZIP16),
    ];
    let sets: [&[&str]; 5] = [
        &[],
        &["--acuity", "off"],
        &["--bit-depth", "16"],
        &["--glare", "on", "--scotopic", "on"],
        &["--acuity", "on", "--glare", "on", "--scotopic", "on", "--bit-depth", "16"],
    ];
    println!("| frames | options | threads | peak MiB | estimate MiB | estimate / peak |");
    println!("|---|---|---|---|---|---|");
    let mut misses = Vec::new();
    for (name, w, h, compression) in shapes {
        let dir = tempfile::tempdir().expect("tempdir");
        common::make_frames(dir.path(), w, h, 10, compression);
        let input = dir.path().join("f.%04d.exr").to_string_lossy().to_string();
        for set in sets {
            for threads in ["1", "2"] {
                let out = tempfile::tempdir().expect("tempdir");
                let output = out.path().join("m.%04d.png").to_string_lossy().to_string();
                let mut args = vec![
                    "map",
                    &input,
                    "-o",
                    &output,
                    "-q",
                    "--nits-per-unit",
                    "0.001",
                    "--threads",
                    threads,
                ];
                args.extend_from_slice(set);
                let estimate = estimate_mib(&args);
                // Without --acuity off or on, the estimate counts a blur
                // that may not have run (its summary line says).
                let unblurred = !set.contains(&"--acuity") && {
                    let mut loud = args.clone();
                    loud.retain(|a| *a != "-q");
                    let out = Command::new(env!("CARGO_BIN_EXE_eyetone")).args(&loud).output().expect("run");
                    String::from_utf8_lossy(&out.stderr).contains("acuity on 0 frame(s)")
                };
                let bound = if unblurred {
                    let mut off = args.clone();
                    off.extend(["--acuity", "off"]);
                    estimate_mib(&off)
                } else {
                    estimate
                };
                args.extend(["--memory-limit", "100000"]);
                let peak = (0..3).map(|_| peak_mib(&args)).fold(0.0, f64::max);
                let (ratio, bound_ratio) = (estimate / peak, bound / peak);
                let options = if set.is_empty() { "defaults".to_string() } else { set.join(" ") };
                let note = if unblurred {
                    format!(" (no blur ran: {bound_ratio:.2} without it)")
                } else {
                    String::new()
                };
                println!("| {name} | {options} | {threads} | {peak:.0} | {estimate:.0} | {ratio:.2}{note} |");
                if ratio < 1.0 || bound_ratio > 1.5 {
                    misses.push(format!("{name}, {options}, {threads} thread(s): {ratio:.2}{note}"));
                }
            }
        }
    }
    if !misses.is_empty() {
        eprintln!("estimate outside [peak, 1.5 x peak]:\n  {}", misses.join("\n  "));
        std::process::exit(1);
    }
}
