//! Time of the sequential `plan` step for a 10,000-frame shot, and the size
//! of its state file: statistics of the shipped `noisy-static` sequence are
//! repeated to 10,000 frames. `cargo bench --bench plan`

use eyetone::farm::{analyze, plan};
use eyetone::Config;
use std::time::Instant;

fn main() {
    let root = env!("CARGO_MANIFEST_DIR");
    let input = format!("{root}/sequences/noisy-static/frame.%04d.exr");
    let config = Config::default();
    let mut stats = analyze(&input, None, false, &config).expect("analyse");
    let base = stats.frames.clone();
    stats.frames = (0..std::env::var("N").ok().and_then(|v| v.parse().ok()).unwrap_or(10_000))
        .map(|i| {
            let mut f = base[i % base.len()].clone();
            f.number = Some(i as i64 + 1);
            f
        })
        .collect();
    let stats_json = serde_json::to_vec(&stats).unwrap();
    let pieces = vec![("repeated".to_string(), stats)];
    let t = Instant::now();
    let state = plan(&pieces, &config, false).expect("plan");
    let secs = t.elapsed().as_secs_f64();
    let json = serde_json::to_vec(&state).unwrap();
    println!("| frames | plan time | per frame | state file (compact JSON) | statistics file |");
    println!("|---|---|---|---|---|");
    println!(
        "| {} | {:.3} s | {:.1} µs | {:.1} MB | {:.1} MB |",
        state.frames.len(),
        secs,
        secs * 1e6 / state.frames.len() as f64,
        json.len() as f64 / 1e6,
        stats_json.len() as f64 / 1e6
    );
}
