//! EXR decoding, one thread, the same files: OpenEXR's C++ library (through
//! the PyPI `OpenEXR` module, `scripts/openexr-decode.py`; skipped with a
//! message when Python or the module is missing), the `exr` crate's image
//! reader, and eyetone's decode stage (`decode_frame_streamed`: blocks to
//! f32 planes, luminance rows to a sink). ZIP and PIZ, 1080p half-float
//! frames from smooth to as noisy as 83 % of their raw size. Prints a
//! Markdown table of median ms per frame; exits 1 where eyetone is slower
//! than the C++ library.
//!
//! `cargo bench --bench decode` (`EYETONE_BENCH_FRAMES`, default 6 files a
//! case; `EYETONE_BENCH_ROUNDS`, default 5).

mod common;
use common::median;

use exr::prelude::*;
use eyetone::internals::buffers::Recycler;
use eyetone::internals::input::decode_frame_streamed;
use eyetone::ReadOptions;
use std::path::PathBuf;
use std::time::Instant;

/// OpenEXR C++'s median ms per file, or why it was skipped.
fn openexr_cpp(files: &[PathBuf], rounds: usize) -> std::result::Result<f64, String> {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/openexr-decode.py");
    let out = std::process::Command::new("python3")
        .arg(script)
        .arg(rounds.to_string())
        .args(files)
        .output()
        .map_err(|e| format!("no python3 ({e})"))?;
    match out.status.code() {
        Some(0) => String::from_utf8_lossy(&out.stdout).trim().parse().map_err(|e| format!("{e}")),
        Some(3) => Err("the OpenEXR Python module is not installed (pip install OpenEXR)".into()),
        _ => Err(String::from_utf8_lossy(&out.stderr).into_owned()),
    }
}

fn main() {
    let n: usize = std::env::var("EYETONE_BENCH_FRAMES").ok().and_then(|v| v.parse().ok()).unwrap_or(6);
    let rounds: usize = std::env::var("EYETONE_BENCH_ROUNDS").ok().and_then(|v| v.parse().ok()).unwrap_or(5);
    // One thread for every decoder.
    rayon::ThreadPoolBuilder::new().num_threads(1).build_global().ok();
    println!("| content | codec | size / raw | OpenEXR C++ | exr crate | eyetone | eyetone / C++ | eyetone / exr crate |");
    println!("|---|---|---|---|---|---|---|---|");
    let mut slower = Vec::new();
    // Render noise from none to as noisy as a path tracer's first samples
    // (relative, peak to peak): the noisier, the longer the Huffman codes.
    for (content, noise) in [("smooth", 0.0), ("noisy", 0.1), ("noisier", 0.5), ("noisiest", 2.0)] {
        for (cname, comp) in [("ZIP", Compression::ZIP16), ("PIZ", Compression::PIZ)] {
            let dir = tempfile::tempdir().unwrap();
            common::make_frames_with_noise(dir.path(), 1920, 1080, n, comp, noise);
            let files: Vec<PathBuf> = (1..=n).map(|i| dir.path().join(format!("f.{i:04}.exr"))).collect();
            let bytes: Vec<Vec<u8>> = files.iter().map(|f| std::fs::read(f).unwrap()).collect();
            let size = bytes.iter().map(Vec::len).sum::<usize>() as f64 / (n * 1920 * 1080 * 6) as f64;
            let planes = Recycler::new(8);
            let (mut ours, mut theirs) = (Vec::new(), Vec::new());
            for _ in 0..rounds {
                for (f, b) in files.iter().zip(&bytes) {
                    let t = Instant::now();
                    let frame = decode_frame_streamed(
                        b,
                        f,
                        None,
                        &ReadOptions::default(),
                        &planes,
                        &mut |_, _, _| {},
                    )
                    .unwrap();
                    ours.push(t.elapsed().as_secs_f64() * 1e3);
                    for p in frame.rgb {
                        planes.give(p);
                    }
                    let t = Instant::now();
                    let image = read()
                        .no_deep_data()
                        .largest_resolution_level()
                        .all_channels()
                        .first_valid_layer()
                        .all_attributes()
                        .non_parallel()
                        .from_buffered(std::io::Cursor::new(b))
                        .unwrap();
                    theirs.push(t.elapsed().as_secs_f64() * 1e3);
                    drop(image);
                }
            }
            let (ours, theirs) = (median(&mut ours), median(&mut theirs));
            let cpp = openexr_cpp(&files, rounds);
            let (cpp_cell, ratio) = match &cpp {
                Ok(ms) => {
                    if ours > *ms {
                        slower.push(format!("{content} {cname}: {:.2} x C++", ours / ms));
                    }
                    (format!("{ms:.1}"), format!("{:.2}", ours / ms))
                }
                Err(why) => {
                    eprintln!("OpenEXR C++ skipped: {why}");
                    ("skipped".into(), String::new())
                }
            };
            println!(
                "| {content} | {cname} | {:.0} % | {cpp_cell} | {theirs:.1} | {ours:.1} | {ratio} | {:.2} |",
                100.0 * size,
                ours / theirs
            );
        }
    }
    if !slower.is_empty() {
        eprintln!("eyetone decodes slower than OpenEXR's C++: {}", slower.join("; "));
        std::process::exit(1);
    }
}
