//! Peak live heap of `map`, counted by a wrapping global allocator, next to
//! the allocation sizes that churn per frame: tells allocator retention
//! (resident set above the live heap) from the program holding memory
//! (docs/bench.md, "Memory and length").
//!
//! `cargo run --release --example heap_peak -- 'in/f.%04d.exr' out-folder 200`
//! (`EYETONE_BENCH_KEEP=folder cargo bench --bench memory` leaves a 960×540
//! sequence to try it on).

use eyetone::{map, Config, EncodeOptions, FrameRange, MapJob, NoProgress};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};

/// The system allocator, counting live bytes and allocations of 64 KiB and up
/// by power-of-two size class.
struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);
static BIG: [AtomicUsize; 64] = [const { AtomicUsize::new(0) }; 64];

// SAFETY: forwards every call to the system allocator unchanged; the
// counters are atomics and never allocate.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let live = LIVE.fetch_add(l.size(), Relaxed) + l.size();
        PEAK.fetch_max(live, Relaxed);
        if l.size() >= 1 << 16 {
            BIG[l.size().ilog2() as usize].fetch_add(1, Relaxed);
        }
        // SAFETY: the caller's layout contract is passed on as is.
        unsafe { System.alloc(l) }
    }

    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        LIVE.fetch_sub(l.size(), Relaxed);
        // SAFETY: `p` came from `alloc` above with this layout.
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [input, out, frames] = &args[..] else {
        eprintln!("usage: heap_peak INPUT-PATTERN OUTPUT-FOLDER FRAMES");
        std::process::exit(2);
    };
    let n: i64 = frames.parse().unwrap_or_else(|_| {
        eprintln!("heap_peak: FRAMES must be a number, not {frames:?}");
        std::process::exit(2)
    });
    let job = MapJob {
        input: input.clone(),
        output: format!("{out}/m.%04d.png"),
        range: Some(FrameRange { first: 1, last: n }),
        allow_gaps: false,
        config: Config::default(),
        encode: EncodeOptions::default(),
        threads: None,
        resume: false,
    };
    if let Err(e) = map(&job, &NoProgress) {
        eprintln!("heap_peak: {e}");
        std::process::exit(1);
    }
    let mib = |b: usize| b as f64 / (1 << 20) as f64;
    println!(
        "{n} frames: peak live heap {:.1} MiB, live at the end {:.1} MiB",
        mib(PEAK.load(Relaxed)),
        mib(LIVE.load(Relaxed))
    );
    for (k, count) in BIG.iter().enumerate() {
        let c = count.load(Relaxed);
        if c > 0 {
            println!(
                "  allocations of [{}, {}) KiB: {c} ({:.1} a frame)",
                1usize << (k - 10),
                2usize << (k - 10),
                c as f64 / n as f64
            );
        }
    }
}
