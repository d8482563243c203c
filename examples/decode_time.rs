//! The decode stage alone, one thread: each EXR of a folder (the first
//! eight, by name) decoded by `decode_frame_streamed` (blocks to f32
//! planes, calibration and luminance rows) from memory, `ROUNDS` times;
//! prints the least and the median ms a frame. For comparing two builds
//! of the decoder: build this example on each and run them in turn.
//!
//! `cargo run --release --example decode_time -- FOLDER [ROUNDS]`
//! (`EYETONE_BENCH_KEEP=folder cargo bench --bench pipeline` leaves the 24
//! noisy 1080p frames in `folder/1920x1080-ZIP` and `folder/1920x1080-PIZ`).

use eyetone::internals::buffers::Recycler;
use eyetone::internals::input::decode_frame_streamed;
use eyetone::ReadOptions;
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let Some(dir) = args.next() else {
        eprintln!("usage: decode_time FOLDER [ROUNDS]");
        std::process::exit(2);
    };
    let rounds: usize = args.next().and_then(|v| v.parse().ok()).unwrap_or(5).max(1);
    // One thread: the decoders' own speed, not the machine's cores.
    rayon::ThreadPoolBuilder::new().num_threads(1).build_global().ok();
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{dir}: {e}"))
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "exr"))
        .collect();
    files.sort();
    files.truncate(8);
    assert!(!files.is_empty(), "{dir}: no .exr files");
    let bytes: Vec<Vec<u8>> = files.iter().map(|f| std::fs::read(f).unwrap()).collect();
    let planes = Recycler::new(8);
    let mut ms = Vec::new();
    for _ in 0..rounds {
        for (f, b) in files.iter().zip(&bytes) {
            let t = Instant::now();
            let frame =
                decode_frame_streamed(b, f, None, &ReadOptions::default(), &planes, &mut |_, _, _| {})
                    .unwrap_or_else(|e| panic!("{e}"));
            ms.push(t.elapsed().as_secs_f64() * 1e3);
            for p in frame.rgb {
                planes.give(p);
            }
        }
    }
    ms.sort_by(f64::total_cmp);
    println!(
        "{} frames x {rounds}: least {:.2} ms, median {:.2} ms a frame",
        files.len(),
        ms[0],
        ms[ms.len() / 2]
    );
}
