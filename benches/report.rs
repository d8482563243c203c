//! The shot page of a long shot: size and time of `eyetone report` on a
//! 10,000-frame run (the 72 frames of lights-off, hard-linked over and over;
//! `EYETONE_BENCH_FRAMES` sets the count). The targets: under 5 MB,
//! under 30 s on a 2-core machine. Prints a Markdown table.
//!
//! `cargo bench --bench report`

use std::path::Path;
use std::process::Command;
use std::time::Instant;

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    let n: usize = std::env::var("EYETONE_BENCH_FRAMES").ok().and_then(|v| v.parse().ok()).unwrap_or(10_000);
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let bin = root.join("target/release/eyetone");
    assert!(Command::new("cargo")
        .args(["build", "--release", "-q"])
        .current_dir(root)
        .status()
        .unwrap()
        .success());
    let work = tempfile::tempdir().unwrap();
    let input = work.path().join("in");
    std::fs::create_dir(&input).unwrap();
    for i in 0..n {
        let src = root.join(format!("sequences/lights-off/frame.{:04}.exr", i % 72 + 1));
        let dst = input.join(format!("frame.{:05}.exr", i + 1));
        std::fs::hard_link(&src, &dst).or_else(|_| std::fs::copy(&src, &dst).map(|_| ())).unwrap();
    }
    let run = work.path().join("run.json");
    let pattern = input.join("frame.%05d.exr");
    let out = work.path().join("out/f.%05d.png");
    let t = Instant::now();
    let ok = Command::new(&bin)
        .args(["map", pattern.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q", "--no-cut-detection"])
        .args(["--report", run.to_str().unwrap()])
        .status()
        .unwrap()
        .success();
    assert!(ok, "map failed");
    let map_s = t.elapsed().as_secs_f64();
    let page = work.path().join("page.html");
    let t = Instant::now();
    let ok = Command::new(&bin)
        .args(["report", run.to_str().unwrap(), "-o", page.to_str().unwrap(), "-q"])
        .status()
        .unwrap()
        .success();
    assert!(ok, "report failed");
    let report_s = t.elapsed().as_secs_f64();
    let bytes = std::fs::metadata(&page).unwrap().len();
    println!("| frames | map (s) | report (s) | page size (MB) | run report (MB) |");
    println!("|---|---|---|---|---|");
    println!(
        "| {n} | {map_s:.1} | {report_s:.1} | {:.2} | {:.1} |",
        bytes as f64 / 1e6,
        std::fs::metadata(&run).unwrap().len() as f64 / 1e6
    );
    assert!(bytes < 5_000_000, "the page is {bytes} bytes");
}
