//! How `eyetone map` scales with worker threads, measured at 1 and 2 and
//! projected to 8, 16 and 64 cores: noisy 1080p and 4K frames, ZIP and
//! PIZ, the default options. Prints two Markdown tables: the measured frames
//! per second with each stage's CPU time a frame (from the run's report),
//! and the projection.
//!
//! The projection shares the workers' CPU time a frame (decode, analyse,
//! render, encode and the PNG's write, measured with a worker per core)
//! among N cores, and bounds it by the pipeline's serial threads: the
//! planner and the writer (renames in order, the resume journal) each take
//! their stage's time a frame, and the run can go no faster than
//! the slower of them (Amdahl with the serial part pipelined). Memory
//! bandwidth and contention, which grow the per-stage times with the
//! workers (2 against 1 here), are not in it. It also gives the
//! memory traffic that frame rate needs (`BYTES_A_PIXEL` touched a pixel,
//! plus the file), to set against a workstation's 50–100 GB/s.
//!
//! `cargo bench --bench scaling` (`EYETONE_BENCH_FRAMES`, default 24 at
//! 1080p and a quarter of that at 4K; `EYETONE_BENCH_NOISE`, default 0.5).

mod common;
use common::median;

use exr::prelude::Compression;
use std::process::Command;
use std::time::Instant;

/// Bytes of memory a pixel's way through touches, about: the f32 planes
/// written by decoding and read by rendering (24), the luminance and the
/// statistics (8), the codes written and read by the encoder (6), the PNG.
const BYTES_A_PIXEL: f64 = 40.0;

/// Each stage's median ms a frame in a run's report.
fn stage_ms(report: &std::path::Path) -> [f64; 7] {
    let text = std::fs::read_to_string(report).expect("report");
    let json: serde_json::Value = serde_json::from_str(&text).expect("report JSON");
    let frames = json["frames"].as_array().expect("frames");
    let names = ["decode_ms", "analyse_ms", "plan_ms", "render_ms", "encode_ms", "write_ms", "commit_ms"];
    names.map(|name| {
        let mut v: Vec<f64> = frames.iter().filter_map(|f| f["times"][name].as_f64()).collect();
        if v.is_empty() {
            0.0
        } else {
            median(&mut v)
        }
    })
}

fn main() {
    let n: usize = std::env::var("EYETONE_BENCH_FRAMES").ok().and_then(|v| v.parse().ok()).unwrap_or(24);
    let noise: f32 = std::env::var("EYETONE_BENCH_NOISE").ok().and_then(|v| v.parse().ok()).unwrap_or(0.5);
    let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
    let mut measured = Vec::new();
    let mut projected = Vec::new();
    for (w, h, frames) in [(1920, 1080, n), (3840, 2160, (n / 4).max(6))] {
        for (cname, comp) in [("ZIP", Compression::ZIP16), ("PIZ", Compression::PIZ)] {
            let dir = tempfile::tempdir().expect("tempdir");
            common::make_frames_with_noise(dir.path(), w, h, frames, comp, noise);
            let input = dir.path().join("f.%04d.exr").to_string_lossy().to_string();
            let file_bytes = std::fs::metadata(dir.path().join("f.0001.exr")).map_or(0, |m| m.len()) as f64;
            let mut ms_a_frame = Vec::new();
            for threads in [1, 2].into_iter().filter(|&t| t <= cores) {
                let out = tempfile::tempdir().expect("tempdir");
                let output = out.path().join("m.%04d.png").to_string_lossy().to_string();
                let report = out.path().join("report.json");
                let t_arg = threads.to_string();
                let rep = report.to_string_lossy().to_string();
                let args = ["map", &input, "-o", &output, "-q", "--threads", &t_arg, "--report", &rep];
                // The best of three: the machine is shared.
                let wall = (0..3)
                    .map(|_| {
                        let t = Instant::now();
                        let ok =
                            Command::new(env!("CARGO_BIN_EXE_eyetone")).args(args).status().expect("run");
                        assert!(ok.success(), "eyetone {args:?}");
                        t.elapsed().as_secs_f64()
                    })
                    .fold(f64::INFINITY, f64::min);
                let ms = 1e3 * wall / frames as f64;
                let s = stage_ms(&report);
                measured.push(format!(
                    "| {w}x{h} | {cname} | {threads} | {:.1} | {:.1} | {:.1} | {:.2} | {:.2} | {:.1} | {:.1} | {:.2} | {:.2} |",
                    1e3 / ms,
                    ms,
                    s[0],
                    s[1],
                    s[2],
                    s[3],
                    s[4],
                    s[5],
                    s[6]
                ));
                ms_a_frame.push((ms, s));
            }
            // The projection from the run with a worker per core, whose
            // stage times are each worker's own (with fewer workers than
            // cores a frame's rows are shared out, so its stage times are
            // wall times of several cores).
            let Some(&(_, s)) = ms_a_frame.last().filter(|_| ms_a_frame.len() == 2) else {
                eprintln!("{w}x{h} {cname}: one core, no projection");
                continue;
            };
            // The workers' CPU time a frame: decode, analyse, render,
            // encode, and writing the PNG beside its place.
            let work = s[0] + s[1] + s[3] + s[4] + (s[5] - s[6]).max(0.0);
            // The planner and the writer (the renames in order, the resume
            // journal) are threads of their own: a frame cannot leave
            // faster than the slower of them takes it.
            let (cap, by) = if s[2] >= s[6] { (s[2], "planner") } else { (s[6], "writer") };
            let bytes = BYTES_A_PIXEL * (w * h) as f64 + file_bytes;
            let mut row = format!("| {w}x{h} | {cname} | {work:.1} | {cap:.2} ({by}) |");
            for cores in [8.0, 16.0, 64.0] {
                let t = (work / cores).max(cap);
                let fps = 1e3 / t;
                let capped = if work / cores < cap { ", capped" } else { "" };
                row += &format!(" {fps:.0}{capped} ({:.1} GB/s) |", fps * bytes / 1e9);
            }
            projected.push(row);
        }
    }
    println!("| size | codec | threads | frames/s | ms a frame | decode | analyse | plan | render | encode | write | of it, the writer's |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for row in &measured {
        println!("{row}");
    }
    println!("\nProjected (the workers' CPU time shared by N cores, bounded by the slower serial thread):\n");
    println!("| size | codec | workers' ms a frame | serial thread ms | 8 cores fps (memory traffic) | 16 cores | 64 cores |");
    println!("|---|---|---|---|---|---|---|");
    for row in &projected {
        println!("{row}");
    }
}
