//! A mutation fuzzer for the input path that needs nothing but stable Rust
//! (the coverage-guided one is `fuzz/`, cargo-fuzz). Seeds are real files;
//! each iteration flips, overwrites, inserts or truncates bytes
//! (deterministic xorshift) and runs the whole per-frame path on them, with
//! every effect forced on. A panic or a non-finite output is a finding (exit
//! code 1). Each input is written to `eyetone-fuzz-current.bin` in the temp
//! folder *before* it runs, so an abort (which no `catch_unwind` catches)
//! leaves the input behind.
//! `cargo run --release --example fuzz_input -- SECONDS [SEED_DIR...]`

use eyetone::internals::input::decode_frame;
use eyetone::{render, Analyser, Config, EffectMode, Effects, Planner, ReadOptions};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn seeds(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else { return };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            seeds(&p, out);
        } else if p.extension().is_some_and(|x| x == "exr" || x == "hdr")
            && p.metadata().map(|m| m.len() < 400_000).unwrap_or(false)
        {
            out.push(p);
        }
    }
}

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

fn mutate(data: &mut Vec<u8>, rng: &mut Rng) {
    for _ in 0..1 + rng.below(4) {
        if data.is_empty() {
            return;
        }
        // Headers sit at the start: favour the first 512 bytes.
        let span = if rng.below(3) == 0 { data.len() } else { data.len().min(512) };
        let i = rng.below(span);
        match rng.below(5) {
            0 => data[i] ^= 1 << rng.below(8),
            1 => data[i] = [0, 0xff, 0x7f, 0x80, 1][rng.below(5)],
            2 => data.truncate(i.max(1)),
            3 => {
                let b = rng.next() as u8;
                data.insert(i, b);
            }
            _ => {
                let v = (rng.next() as u32).to_le_bytes();
                for (k, b) in v.iter().enumerate() {
                    if i + k < data.len() {
                        data[i + k] = *b;
                    }
                }
            }
        }
    }
}

fn main() {
    let mut args = std::env::args().skip(1);
    let secs: f64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(10.0);
    let mut dirs: Vec<PathBuf> = args.map(PathBuf::from).collect();
    if dirs.is_empty() {
        dirs.push(PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data")));
        dirs.push(PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/sequences/blink")));
    }
    let mut list = Vec::new();
    for d in &dirs {
        seeds(d, &mut list);
    }
    list.sort();
    list.dedup();
    assert!(!list.is_empty(), "no seed files");
    std::panic::set_hook(Box::new(|_| {}));
    let path = PathBuf::from("case.bin");
    let current = std::env::temp_dir().join("eyetone-fuzz-current.bin");
    // A frame budget as `map` sets one from physical memory (--memory-limit):
    // without one, a header may legally ask for gigabytes.
    let opts = ReadOptions { memory_limit_bytes: Some(256 << 20), ..ReadOptions::default() };
    let on = EffectMode::On;
    let config = Config { effects: Effects { glare: on, scotopic: on, acuity: on }, ..Config::default() };
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let (mut runs, mut decoded, mut findings) = (0u64, 0u64, 0u64);
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs_f64(secs) {
        let seed = &list[rng.below(list.len())];
        let mut data = std::fs::read(seed).expect("read seed");
        mutate(&mut data, &mut rng);
        std::fs::write(&current, &data).expect("write the current input");
        runs += 1;
        let result = std::panic::catch_unwind(|| -> Result<bool, String> {
            let frame = match decode_frame(&data, &path, Some(1), &opts) {
                Ok(f) => f,
                Err(e) => {
                    let m = e.to_string();
                    return if m.contains("decoder failed") { Err(m) } else { Ok(false) };
                }
            };
            let an = Analyser::new(frame.width, frame.height, 40.0);
            let stats = an.analyse(&frame);
            let plan = Planner::new(&config, an.view.clone()).plan(&stats, 1.0 / 24.0);
            let img = render(&frame, &plan);
            if img.rgb.iter().any(|v| !v.is_finite()) {
                return Err("non-finite output".into());
            }
            Ok(true)
        });
        match result {
            Ok(Ok(ok)) => decoded += ok as u64,
            Ok(Err(m)) => {
                findings += 1;
                let keep = std::env::temp_dir().join(format!("eyetone-finding-{findings}.bin"));
                let _ = std::fs::write(&keep, &data);
                println!("finding {findings} from {}: {m} (saved {})", seed.display(), keep.display());
            }
            Err(_) => {
                findings += 1;
                let keep = std::env::temp_dir().join(format!("eyetone-finding-{findings}.bin"));
                let _ = std::fs::write(&keep, &data);
                println!(
                    "finding {findings} from {}: panic outside the decoder (saved {})",
                    seed.display(),
                    keep.display()
                );
            }
        }
    }
    println!(
        "{runs} executions in {:.0} s from {} seeds: {decoded} decoded, {} rejected, {findings} findings",
        start.elapsed().as_secs_f64(),
        list.len(),
        runs - decoded - findings
    );
    if findings > 0 {
        std::process::exit(1);
    }
}
