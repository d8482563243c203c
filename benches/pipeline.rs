//! End-to-end benchmark: frames per second of `eyetone map` against the I/O
//! floor (EXR decode + PNG encode and nothing else) measured in the same run,
//! with the time per stage from the report. Prints a Markdown table.
//!
//! The runs are the `eyetone` binary itself, one process each (so with its
//! allocator settings, src/main.rs), timed from start to exit; so is the
//! floor (this bench re-run as a child process, allocator defaults), which
//! has the pipeline's I/O: the same decoder, recycled buffers.
//!
//! `cargo bench --bench pipeline` (set `EYETONE_BENCH_FRAMES`, default 24;
//! `EYETONE_BENCH_SIZES`, default `1920x1080`; `EYETONE_BENCH_NOISE`, the
//! frames' render noise, default 0.1 (`benches/decode.rs`'s sweep goes to
//! 2.0); `EYETONE_BENCH_ONLY=ZIP,Balanced`
//! keeps only the inputs and runs whose names contain one of the words, and
//! skips the error columns and the plot: for a quick look at one change;
//! `EYETONE_BENCH_ROUNDS`, default 3: rounds of the floor and every run,
//! interleaved, of which the medians are reported; `EYETONE_BENCH_KEEP=dir`
//! keeps a copy of the frames in `dir/WxH-ZIP` and `dir/WxH-PIZ`;
//! `EYETONE_BENCH_AB=path/to/eyetone` also runs that binary in every round,
//! interleaved, and prints the same-run A/B of frames per second: for a
//! change that must not cost speed).

mod common;
use common::median;

use exr::prelude::*;
use eyetone::internals::input::decode_frame_streamed;
use eyetone::internals::output::{encode_codes_into, quantise, write_atomic};
use eyetone::{
    read_frame, render, Analyser, BitDepth, Codes, Config, DisplayImage, EffectMode, Effects, Planner,
    Quality, ReadOptions, Sequence,
};
use rayon::prelude::*;
use std::path::Path;
use std::time::Instant;

/// The command-line word for a preset.
fn quality_arg(q: Quality) -> &'static str {
    match q {
        Quality::Exact => "exact",
        Quality::Balanced => "balanced",
        Quality::Fast => "fast",
    }
}

/// The command-line word for an effect setting.
fn mode_arg(m: EffectMode) -> &'static str {
    match m {
        EffectMode::Auto => "auto",
        EffectMode::On => "on",
        EffectMode::Off => "off",
    }
}

/// Runs `eyetone map` on `input` into the fresh folder `dir` (every run
/// creates its files, as the floor does); frames per second from start to
/// exit, and the run's report (stage times).
fn run_map(
    exe: &Path,
    input: &str,
    dir: &Path,
    (effects, quality): (Effects, Quality),
    n: usize,
) -> (f64, eyetone::Report) {
    let report_path = dir.with_extension("json");
    let t = Instant::now();
    let status = std::process::Command::new(exe)
        .arg("map")
        .arg(input)
        .arg("-o")
        .arg(dir.join("m.%04d.png"))
        .args(["--quality", quality_arg(quality), "--glare", mode_arg(effects.glare)])
        .args(["--scotopic", mode_arg(effects.scotopic), "--acuity", mode_arg(effects.acuity)])
        .arg("--report")
        .arg(&report_path)
        .stderr(std::process::Stdio::null())
        .status()
        .expect("run eyetone");
    let fps = n as f64 / t.elapsed().as_secs_f64();
    assert!(status.success(), "eyetone map failed on {input}");
    let report = serde_json::from_slice(&std::fs::read(&report_path).expect("report")).expect("report JSON");
    (fps, report)
}

/// `ffmpeg -i f.%04d.exr -pix_fmt rgb24 out.%04d.png` (decode and PNG, no
/// tone mapping) from start to exit, frames per second; `None` without ffmpeg.
fn ffmpeg_process(input: &str, out: &Path, n: usize) -> Option<f64> {
    std::fs::create_dir_all(out).ok()?;
    let t = Instant::now();
    let status = std::process::Command::new("ffmpeg")
        .args(["-y", "-loglevel", "error", "-i", input, "-pix_fmt", "rgb24"])
        .arg(out.join("out.%04d.png"))
        .status()
        .ok()?;
    status.success().then(|| n as f64 / t.elapsed().as_secs_f64())
}

/// Decode every frame and encode a PNG of its clipped values (a plain
/// `v/100 · 255` to 8 bits, no transfer curve), in parallel over frames,
/// with the I/O that `map` has: file bytes, planes, codes and PNG buffers
/// recycled, and no luminance plane kept. (Without recycling, the floor
/// spent about a quarter of its time faulting fresh pages in, and `map`
/// beat it at PIZ.)
fn io_floor(input: &str, out: &Path) -> f64 {
    use eyetone::internals::buffers::Recycler;
    use std::io::Read as _;
    let seq = Sequence::discover(input, None, false).unwrap();
    let (files, planes, codes, pngs) =
        (Recycler::new(8), Recycler::new(32), Recycler::new(8), Recycler::new(8));
    let t = Instant::now();
    seq.frames.par_iter().for_each(|f| {
        let mut bytes = files.take();
        std::fs::File::open(&f.path).unwrap().read_to_end(&mut bytes).unwrap();
        let opts = ReadOptions::default();
        let fr = decode_frame_streamed(&bytes, &f.path, f.number, &opts, &planes, &mut |_, _, _| {}).unwrap();
        files.give(bytes);
        let mut data = codes.take_overwritten(fr.width * fr.height * 3, 0);
        for (i, px) in data.chunks_exact_mut(3).enumerate() {
            for (o, plane) in px.iter_mut().zip(&fr.rgb) {
                *o = (plane[i] * 2.55).clamp(0.0, 255.0) as u8;
            }
        }
        let (width, height) = (fr.width, fr.height);
        for p in fr.rgb {
            planes.give(p);
        }
        let c = Codes {
            width,
            height,
            bit_depth: BitDepth::Eight,
            data,
            channels: 3,
            colour: Default::default(),
            gamut_mapped_px: 0,
        };
        let png = encode_codes_into(&c, eyetone::Compression::Fast, pngs.take()).unwrap();
        codes.give(c.data);
        write_atomic(&out.join(format!("io.{:04}.png", f.number.unwrap_or(0))), &png, f.number).unwrap();
        pngs.give(png);
    });
    seq.frames.len() as f64 / t.elapsed().as_secs_f64()
}

/// Error of each preset against `exact` on frames 1, n/2 and n of a
/// sequence, per effects setting: max and mean ΔL* of the display-linear
/// output (before quantisation) and the share of identical 8-bit values.
fn errors(input: &str, n: usize, effects: Effects) -> Vec<(Quality, f64, f64, f64)> {
    let seq = Sequence::discover(input, None, false).unwrap();
    let picks = [0, n / 2, n - 1];
    let mut analyser = None;
    let mut frames = Vec::new();
    let mut stats = Vec::new();
    for (i, f) in seq.frames.iter().enumerate() {
        let frame = read_frame(&f.path, f.number, &ReadOptions::default()).unwrap();
        let an = analyser.get_or_insert_with(|| Analyser::new(frame.width, frame.height, 40.0));
        stats.push(an.analyse(&frame));
        frames.push(picks.contains(&i).then_some(frame));
    }
    let analyser = analyser.expect("frames");
    let render_all = |quality: Quality| -> Vec<DisplayImage> {
        let config = Config { effects, quality, ..Config::default() };
        let mut planner = Planner::new(&config, analyser.view.clone());
        let plans: Vec<_> = stats.iter().map(|s| planner.plan(s, 1.0 / 24.0)).collect();
        picks.iter().map(|&i| render(frames[i].as_ref().unwrap(), &plans[i])).collect()
    };
    let lstar = |img: &DisplayImage| -> Vec<f64> {
        img.rgb
            .chunks_exact(3)
            .map(|p| {
                let c = |v: f32| (v as f64).clamp(0.0, 1.0);
                eyetone::internals::colour::lstar(0.2126 * c(p[0]) + 0.7152 * c(p[1]) + 0.0722 * c(p[2]))
            })
            .collect()
    };
    let exact = render_all(Quality::Exact);
    [Quality::Exact, Quality::Balanced, Quality::Fast]
        .into_iter()
        .map(|q| {
            let imgs = render_all(q);
            let (mut max, mut sum, mut count, mut same, mut total) = (0.0f64, 0.0, 0usize, 0usize, 0usize);
            for (a, b) in exact.iter().zip(&imgs) {
                for (x, y) in lstar(a).iter().zip(&lstar(b)) {
                    max = max.max((x - y).abs());
                    sum += (x - y).abs();
                    count += 1;
                }
                let (ca, cb) = (quantise(a, BitDepth::Eight), quantise(b, BitDepth::Eight));
                same += ca.data.iter().zip(&cb.data).filter(|(x, y)| x == y).count();
                total += ca.data.len();
            }
            (q, max, sum / count as f64, same as f64 / total as f64)
        })
        .collect()
}

/// The floor timed as `map` is: a process of its own (this bench run again
/// with `EYETONE_BENCH_FLOOR=input|folder`), from start to exit.
fn floor_process(input: &str, out: &Path, n: usize) -> f64 {
    let t = Instant::now();
    let status = std::process::Command::new(std::env::current_exe().expect("bench executable"))
        .env("EYETONE_BENCH_FLOOR", format!("{input}|{}", out.display()))
        .stdout(std::process::Stdio::null())
        .status()
        .expect("run the floor");
    assert!(status.success(), "the floor failed on {input}");
    n as f64 / t.elapsed().as_secs_f64()
}

fn main() {
    if let Ok(job) = std::env::var("EYETONE_BENCH_FLOOR") {
        let (input, out) = job.split_once('|').expect("EYETONE_BENCH_FLOOR is input|folder");
        io_floor(input, Path::new(out));
        return;
    }
    let n: usize = std::env::var("EYETONE_BENCH_FRAMES").ok().and_then(|v| v.parse().ok()).unwrap_or(24);
    let noise: f32 = std::env::var("EYETONE_BENCH_NOISE").ok().and_then(|v| v.parse().ok()).unwrap_or(0.1);
    let rounds: usize =
        std::env::var("EYETONE_BENCH_ROUNDS").ok().and_then(|v| v.parse().ok()).unwrap_or(3).max(1);
    let sizes = std::env::var("EYETONE_BENCH_SIZES").unwrap_or_else(|_| "1920x1080".into());
    let only: Vec<String> = std::env::var("EYETONE_BENCH_ONLY")
        .map(|v| v.split(',').map(str::to_owned).collect())
        .unwrap_or_default();
    let keep = |name: &str| only.is_empty() || only.iter().any(|w| name.contains(w.as_str()));
    let this = Path::new(env!("CARGO_BIN_EXE_eyetone"));
    let other = std::env::var_os("EYETONE_BENCH_AB").map(std::path::PathBuf::from);
    let mut ab_rows: Vec<String> = Vec::new();
    // (size and codec, ffmpeg's frames per second), then map's default run against it.
    let mut ffmpeg_rows: Vec<(String, f64)> = Vec::new();
    let mut default_fps: Vec<(String, f64)> = Vec::new();
    println!("| size | input | run | frames/s | vs I/O floor | max ΔL* | mean ΔL* | 8-bit identical | decode | analyse | plan | render | encode | write (ms/frame, one core) |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    // (label, ms per frame, max ΔL*) of each preset for the plot.
    let mut plot_points: Vec<(String, f64, f64)> = Vec::new();
    for size in sizes.split(',') {
        let (w, h) = size.split_once('x').map(|(a, b)| (a.parse().unwrap(), b.parse().unwrap())).unwrap();
        let mut err: Vec<(String, (f64, f64, f64))> = Vec::new();
        for (cname, comp) in [("ZIP", Compression::ZIP16), ("PIZ", Compression::PIZ)] {
            if !keep(cname) && only.iter().any(|w| w == "ZIP" || w == "PIZ") {
                continue;
            }
            let dir = tempfile::tempdir().unwrap();
            common::make_frames_with_noise(dir.path(), w, h, n, comp, noise);
            let input = dir.path().join("f.%04d.exr").to_string_lossy().to_string();
            if let Some(keep) = std::env::var_os("EYETONE_BENCH_KEEP") {
                // A copy of the frames for other tools (scripts/count-instructions.sh).
                let to = Path::new(&keep).join(format!("{w}x{h}-{cname}"));
                std::fs::create_dir_all(&to).unwrap();
                for f in std::fs::read_dir(dir.path()).unwrap() {
                    let f = f.unwrap().path();
                    std::fs::copy(&f, to.join(f.file_name().unwrap())).unwrap();
                }
            }
            let off = Effects { glare: EffectMode::Off, scotopic: EffectMode::Off, acuity: EffectMode::Off };
            if err.is_empty() && only.is_empty() {
                for (ename, e) in [("off", off), ("auto", Effects::default())] {
                    for (q, max, mean, same) in errors(&input, n, e) {
                        err.push((format!("{q:?}, effects {ename}"), (max, mean, same)));
                    }
                }
            }
            let out = tempfile::tempdir().unwrap();
            let on = Effects { glare: EffectMode::On, scotopic: EffectMode::On, acuity: EffectMode::On };
            let mut runs: Vec<(String, Effects, Quality)> = Vec::new();
            for q in [Quality::Exact, Quality::Balanced, Quality::Fast] {
                runs.push((format!("{q:?}, effects off"), off, q));
                runs.push((format!("{q:?}, effects auto"), Effects::default(), q));
            }
            // Each effect forced on alone (balanced): what it costs when it runs.
            for (name, e) in [
                ("glare", Effects { glare: EffectMode::On, ..off }),
                ("scotopic", Effects { scotopic: EffectMode::On, ..off }),
                ("acuity", Effects { acuity: EffectMode::On, ..off }),
                ("all three", on),
            ] {
                runs.push((format!("Balanced, {name} on"), e, Quality::Balanced));
            }
            runs.retain(|(name, _, _)| keep(name));
            // Rounds of the floor and every run, interleaved, so a slow spell
            // of this shared machine hits all of them; medians are reported.
            let mut floor_fps = Vec::new();
            let mut ffmpeg_fps = Vec::new();
            let mut run_fps = vec![Vec::new(); runs.len()];
            let mut other_fps = vec![Vec::new(); runs.len()];
            let mut reports = vec![None; runs.len()];
            // Each run's PNGs are removed once it is timed, so that every
            // run writes into the page cache's recycled pages: this VM backs
            // memory never touched lazily, which made writing a PNG into
            // fresh pages several times slower (docs/bench.md).
            let done = |dir: &Path| drop(std::fs::remove_dir_all(dir));
            for round in 0..rounds {
                let dir = out.path().join(format!("floor{round}"));
                floor_fps.push(floor_process(&input, &dir, n));
                done(&dir);
                let dir = out.path().join(format!("ffmpeg{round}"));
                ffmpeg_fps.extend(ffmpeg_process(&input, &dir, n));
                done(&dir);
                for (k, (_, effects, quality)) in runs.iter().enumerate() {
                    let dir = out.path().join(format!("run{round}.{k}"));
                    let (fps, report) = run_map(this, &input, &dir, (*effects, *quality), n);
                    done(&dir);
                    run_fps[k].push(fps);
                    reports[k] = Some(report);
                    if let Some(b) = &other {
                        let dir = out.path().join(format!("other{round}.{k}"));
                        other_fps[k].push(run_map(b, &input, &dir, (*effects, *quality), n).0);
                        done(&dir);
                    }
                }
            }
            if other.is_some() {
                for (k, (name, _, _)) in runs.iter().enumerate() {
                    let (a, b) = (median(&mut run_fps[k].clone()), median(&mut other_fps[k]));
                    ab_rows.push(format!("| {size} | {cname} | {name} | {a:.1} | {b:.1} | {:.3} |", a / b));
                }
            }
            let floor = median(&mut floor_fps);
            println!("| {size} | {cname} | I/O floor | {floor:.1} | 100 % | | | | | | | | | |");
            if ffmpeg_fps.is_empty() {
                eprintln!("ffmpeg skipped: not installed (apt-get install ffmpeg)");
            } else {
                let f = median(&mut ffmpeg_fps);
                println!(
                    "| {size} | {cname} | ffmpeg, decode + PNG only | {f:.1} | {:.0} % | | | | | | | | | |",
                    100.0 * f / floor
                );
                ffmpeg_rows.push((format!("{size} {cname}"), f));
            }
            for (k, (name, _, _)) in runs.iter().enumerate() {
                let fps = median(&mut run_fps[k]);
                if name == "Balanced, effects auto" {
                    default_fps.push((format!("{size} {cname}"), fps));
                }
                let report = reports[k].take().expect("at least one round");
                let avg = |f: &dyn Fn(&eyetone::internals::report::StageTimes) -> f64| {
                    report.frames.iter().map(|r| f(&r.times)).sum::<f64>() / n as f64
                };
                let e = err.iter().find(|(k, _)| k == name).map(|(_, e)| *e);
                let cell = |f: &dyn Fn((f64, f64, f64)) -> String| e.map(f).unwrap_or_default();
                if let (Some((max, _, _)), "ZIP") = (e, cname) {
                    plot_points.push((format!("{size} {name}"), 1e3 / fps, max));
                }
                println!(
                    "| {size} | {cname} | {name} | {fps:.1} | {:.0} % | {} | {} | {} | {:.1} | {:.1} | {:.2} | {:.1} | {:.1} | {:.1} |",
                    100.0 * fps / floor,
                    cell(&|e| format!("{:.3}", e.0)),
                    cell(&|e| format!("{:.4}", e.1)),
                    cell(&|e| format!("{:.3} %", 100.0 * e.2)),
                    avg(&|t| t.decode_ms),
                    avg(&|t| t.analyse_ms),
                    avg(&|t| t.plan_ms),
                    avg(&|t| t.render_ms),
                    avg(&|t| t.encode_ms),
                    avg(&|t| t.write_ms),
                );
            }
        }
    }
    if !ffmpeg_rows.is_empty() {
        println!("\nThe default `map` (balanced, effects auto) against ffmpeg, same run:\n");
        println!("| input | map, frames/s | ffmpeg, frames/s | map / ffmpeg |\n|---|---|---|---|");
        for (key, f) in &ffmpeg_rows {
            if let Some((_, m)) = default_fps.iter().find(|(k, _)| k == key) {
                println!("| {key} | {m:.1} | {f:.1} | {:.2} |", m / f);
            }
        }
    }
    if let Some(b) = &other {
        println!("\nSame-run A/B against {} (medians of {rounds} interleaved rounds):\n", b.display());
        println!("| size | input | run | this, frames/s | other, frames/s | this / other |\n|---|---|---|---|---|---|");
        for r in &ab_rows {
            println!("{r}");
        }
    }
    // Time against error: one labelled point per preset, one colour per size
    // and effects setting.
    let colours = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e"];
    let mut groups: Vec<String> = Vec::new();
    let labelled: Vec<(String, String, f64, f64)> = plot_points
        .iter()
        .map(|(label, ms, max)| {
            let (size, run) = label.split_once(' ').unwrap_or((label, ""));
            let (preset, effects) = run.split_once(", ").unwrap_or((run, ""));
            let group = format!("{size}, {effects}");
            if !groups.contains(&group) {
                groups.push(group.clone());
            }
            (preset.to_lowercase(), group, *ms, *max)
        })
        .collect();
    let points: Vec<eyetone::internals::metrics::svg::LabelledPoint> = labelled
        .iter()
        .map(|(preset, group, ms, max)| eyetone::internals::metrics::svg::LabelledPoint {
            label: preset,
            group,
            colour: colours[groups.iter().position(|g| g == group).unwrap_or(0) % colours.len()],
            x: *ms,
            y: *max,
        })
        .collect();
    let svg = eyetone::internals::metrics::svg::labelled_points(
        "eyetone presets: time against error (ZIP input, 2 cores)",
        "wall time per frame, ms",
        "max ΔL* against exact",
        &points,
    );
    if !only.is_empty() {
        return;
    }
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/plots/time-vs-error.svg");
    std::fs::write(&path, svg).unwrap();
    eprintln!("wrote {}", path.display());
}
