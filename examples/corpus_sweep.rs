//! Sweeps a folder of real EXR/HDR files (e.g. `../shared/corpus`) through the
//! whole per-frame path: decode, statistics, plan, render, PNG encode. Every
//! file must be mapped or rejected with an error naming it; a caught decoder
//! panic or a non-finite output counts as a failure (exit code 1).
//!
//! `cargo run --release --example corpus_sweep -- ../shared/corpus`

use eyetone::{encode_png, read_frame, render, Analyser, Config, EncodeOptions, Planner, ReadOptions};
use std::path::{Path, PathBuf};

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    let mut v: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    v.sort();
    for p in v {
        if p.is_dir() {
            files(&p, out);
        } else if let Some(ext) = p.extension().and_then(|e| e.to_str()) {
            if ["exr", "hdr", "pic"].contains(&ext.to_ascii_lowercase().as_str()) {
                out.push(p);
            }
        }
    }
}

fn main() {
    let root = std::env::args().nth(1).unwrap_or_else(|| "../shared/corpus".into());
    let mut list = Vec::new();
    files(Path::new(&root), &mut list);
    // Decoder panics are caught and reported as errors; keep the hook quiet.
    std::panic::set_hook(Box::new(|_| {}));
    let (mut mapped, mut rejected, mut failed) = (0, 0, 0);
    println!("| file | result |\n|---|---|");
    for p in &list {
        let name = p.strip_prefix(&root).unwrap_or(p).display().to_string();
        let t = std::time::Instant::now();
        match read_frame(p, None, &ReadOptions::default()) {
            Ok(frame) => {
                let config = Config::default();
                let an = Analyser::new(frame.width, frame.height, config.fov_deg);
                let stats = an.analyse(&frame);
                let plan = Planner::new(&config, an.view.clone()).plan(&stats, 1.0 / 24.0);
                let img = render(&frame, &plan);
                let finite = img.rgb.iter().all(|v| v.is_finite() && *v >= 0.0);
                let png = encode_png(&img, &EncodeOptions::default());
                if finite && png.is_ok() {
                    mapped += 1;
                    let bad = frame.bad;
                    println!(
                        "| {name} | mapped {}×{}, {}, NaN {} Inf {} neg {} ({:.0} ms) |",
                        frame.width,
                        frame.height,
                        plan.mode,
                        bad.nan,
                        bad.inf,
                        bad.negative,
                        t.elapsed().as_secs_f64() * 1e3
                    );
                } else {
                    failed += 1;
                    println!("| {name} | FAILED: non-finite output or PNG error |");
                }
            }
            Err(e) => {
                let msg = e.to_string();
                if msg.contains("decoder failed") {
                    failed += 1;
                    println!("| {name} | FAILED (panic caught): {msg} |");
                } else {
                    rejected += 1;
                    println!("| {name} | rejected: {} |", msg.replace(&*p.display().to_string(), "…"));
                }
            }
        }
    }
    println!("\n{} files: {mapped} mapped, {rejected} rejected with a reason, {failed} failed", list.len());
    if failed > 0 || list.is_empty() {
        std::process::exit(1);
    }
}
