//! Helpers shared by the integration tests (ripgrep's tests/util.rs style).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A shipped sequence's input pattern.
pub fn seq(name: &str) -> String {
    root().join("sequences").join(name).join("frame.%04d.exr").to_string_lossy().to_string()
}

/// Whether `name` is one of the files `map` keeps beside its output for
/// `--resume` (its checkpoint and its journal of frame reports).
pub fn is_resume_file(name: &str) -> bool {
    name.starts_with('.')
        && (name.ends_with(".eyetone-checkpoint.json") || name.ends_with(".eyetone-frames.jsonl"))
}

/// Peak resident memory of the children waited for so far, bytes (the
/// largest child's: tests in one binary share it, so a binary holds tests
/// of one scale).
pub fn children_peak_rss() -> u64 {
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: getrusage writes one rusage into the struct we own.
    unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut u) };
    u.ru_maxrss as u64 * 1024
}

/// Runs `eyetone` with `args`: its exit code, its stderr and its peak
/// resident set in bytes (from `wait4`: this run's own). A child's peak
/// starts at what it was forked with, so the test process first gives the
/// heap it freed (written frames) back to the system.
pub fn eyetone_rss(args: &[&str]) -> (Option<i32>, String, u64) {
    use std::io::Read as _;
    // SAFETY: malloc_trim only releases free heap pages.
    unsafe { libc::malloc_trim(0) };
    // Reaped by wait4 below, which also gives its resource usage.
    #[allow(clippy::zombie_processes)]
    let mut child = Command::new(env!("CARGO_BIN_EXE_eyetone"))
        .args(args)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("start eyetone");
    let mut err = String::new();
    child.stderr.take().expect("stderr").read_to_string(&mut err).expect("read stderr");
    let mut status = 0i32;
    // SAFETY: a zeroed rusage is valid; wait4 fills it for our own child.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let pid = unsafe { libc::wait4(child.id() as i32, &mut status, 0, &mut usage) };
    assert!(pid > 0, "wait4");
    let code = libc::WIFEXITED(status).then(|| libc::WEXITSTATUS(status));
    (code, err, usage.ru_maxrss as u64 * 1024)
}

/// The peak resident set of one successful `eyetone` run with `args`, bytes.
pub fn eyetone_peak_rss(args: &[&str]) -> u64 {
    let (code, err, peak) = eyetone_rss(args);
    assert_eq!(code, Some(0), "eyetone {args:?}: {err}");
    peak
}

/// The memory eyetone estimates a run with `args` needs, bytes: what it
/// says when it refuses it under `--memory-limit 1`.
pub fn eyetone_estimate(args: &[&str]) -> u64 {
    let mut args = args.to_vec();
    args.extend(["--memory-limit", "1"]);
    let out = eyetone(&args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    let at =
        err.find("needs about ").unwrap_or_else(|| panic!("no estimate in {err}")) + "needs about ".len();
    let words: Vec<&str> = err[at..].split_whitespace().take(2).collect();
    let n: f64 = words[0].parse().unwrap_or_else(|_| panic!("{err}"));
    let unit = match words[1] {
        "KB" => 1u64 << 10,
        "MB" => 1 << 20,
        "GB" => 1 << 30,
        u => panic!("unit {u} in {err}"),
    };
    (n * unit as f64) as u64
}

/// Runs the `eyetone` binary with `args`.
pub fn eyetone(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_eyetone")).args(args).output().expect("run eyetone")
}

/// Runs `eyetone` and panics with its stderr unless it succeeds.
pub fn eyetone_ok(args: &[&str]) -> Output {
    let out = eyetone(args);
    assert!(out.status.success(), "eyetone {args:?} failed: {}", String::from_utf8_lossy(&out.stderr));
    out
}

/// Maps `input` with `extra` options into a fresh folder (frames as
/// `f.%04d.png`); gives the run's `--report` and its stderr.
pub fn map_report(input: &str, extra: &[&str]) -> (serde_json::Value, String) {
    let d = tempfile::tempdir().unwrap();
    let (out, report) = (d.path().join("f.%04d.png"), d.path().join("r.json"));
    let mut args =
        vec!["map", input, "-o", out.to_str().unwrap(), "-q", "--report", report.to_str().unwrap()];
    args.extend_from_slice(extra);
    let o = eyetone_ok(&args);
    let r = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    (r, String::from_utf8_lossy(&o.stderr).into_owned())
}

/// A decoded PNG: width, height, channels, samples scaled to [0, 1].
pub struct Png {
    pub width: usize,
    pub height: usize,
    pub channels: usize,
    pub data: Vec<f64>,
}

pub fn read_png(path: &Path) -> Png {
    let dec =
        png::Decoder::new(std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())));
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).unwrap();
    let channels = info.color_type.samples();
    let data = match info.bit_depth {
        png::BitDepth::Eight => buf[..info.buffer_size()].iter().map(|&v| v as f64 / 255.0).collect(),
        png::BitDepth::Sixteen => buf[..info.buffer_size()]
            .chunks(2)
            .map(|c| u16::from_be_bytes([c[0], c[1]]) as f64 / 65535.0)
            .collect(),
        d => panic!("unexpected depth {d:?}"),
    };
    Png { width: info.width as usize, height: info.height as usize, channels, data }
}

/// Display luminance (relative, 1 = Ldmax) of each pixel of a PNG.
pub fn png_luminance(p: &Png) -> Vec<f64> {
    p.data
        .chunks(p.channels)
        .map(|c| {
            let lin = |v: f64| eyetone::internals::colour::srgb_eotf(v);
            0.2126 * lin(c[0]) + 0.7152 * lin(c[1]) + 0.0722 * lin(c[2])
        })
        .collect()
}

/// Writes a float RGB EXR frame of `w × h` with pixels from `f`, in cd/m²
/// (`whiteLuminance` 1).
pub fn write_exr(path: &Path, w: usize, h: usize, f: impl Fn(usize, usize) -> (f32, f32, f32) + Sync) {
    write_exr_in(path, (w, h), None, f)
}

/// The numbered PNGs in a folder, sorted.
pub fn pngs(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
        .collect();
    v.sort();
    v
}

/// Mean CIE L* and mean CIELAB chroma C* (D65) of an sRGB PNG.
pub fn lstar_chroma(path: &Path) -> (f64, f64) {
    let p = read_png(path);
    let f = |t: f64| {
        if t > (6.0f64 / 29.0).powi(3) {
            t.cbrt()
        } else {
            t / (3.0 * (6.0f64 / 29.0).powi(2)) + 4.0 / 29.0
        }
    };
    let (mut l, mut c) = (0.0, 0.0);
    for px in p.data.chunks(p.channels) {
        let [r, g, b] = [px[0], px[1], px[2]].map(eyetone::internals::colour::srgb_eotf);
        let x = (0.4124 * r + 0.3576 * g + 0.1805 * b) / 0.9505;
        let y = 0.2126 * r + 0.7152 * g + 0.0722 * b;
        let z = (0.0193 * r + 0.1192 * g + 0.9505 * b) / 1.089;
        l += 116.0 * f(y) - 16.0;
        c += (500.0 * (f(x) - f(y))).hypot(200.0 * (f(y) - f(z)));
    }
    let n = (p.data.len() / p.channels) as f64;
    (l / n, c / n)
}

/// Waits for `child` at most `limit`; `None` (and the child killed) if it
/// is still running then.
pub fn wait_at_most(
    child: &mut std::process::Child,
    limit: std::time::Duration,
) -> Option<std::process::ExitStatus> {
    let start = std::time::Instant::now();
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return Some(s);
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            return None;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
}

/// Maps the shipped sequence `name` with `extra` options and measures what
/// it wrote (against the input too, with `with_input`): the report and the
/// flicker JSON.
pub fn map_and_measure(
    name: &str,
    extra: &[&str],
    with_input: bool,
) -> (serde_json::Value, serde_json::Value) {
    map_and_measure_input(&seq(name), extra, with_input)
}

/// [`map_and_measure`] of any input sequence (a pattern or a folder).
pub fn map_and_measure_input(
    input: &str,
    extra: &[&str],
    with_input: bool,
) -> (serde_json::Value, serde_json::Value) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("f.%04d.png");
    let report = dir.path().join("r.json");
    let json = dir.path().join("m.json");
    let mut args =
        vec!["map", input, "-o", out.to_str().unwrap(), "-q", "--report", report.to_str().unwrap()];
    args.extend_from_slice(extra);
    eyetone_ok(&args);
    let mut flicker = vec!["flicker", out.to_str().unwrap(), "--report", report.to_str().unwrap()];
    if with_input {
        flicker.extend_from_slice(&["--input", input]);
    }
    flicker.extend_from_slice(&["--json", json.to_str().unwrap()]);
    eyetone_ok(&flicker);
    let read = |p: &Path| serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap();
    (read(&report), read(&json))
}

/// [`write_exr`] with a `chromaticities` attribute (rx ry gx gy bx by wx wy),
/// or none.
pub fn write_exr_in(
    path: &Path,
    (w, h): (usize, usize),
    chroma: Option<[f32; 8]>,
    f: impl Fn(usize, usize) -> (f32, f32, f32) + Sync,
) {
    use exr::prelude::*;
    let mut attrs = LayerAttributes::named("");
    attrs.white_luminance = Some(1.0);
    let layer = Layer::new(
        (w, h),
        attrs,
        Encoding::SMALL_LOSSLESS,
        SpecificChannels::rgb(|p: Vec2<usize>| f(p.x(), p.y())),
    );
    let mut image = Image::from_layer(layer);
    image.attributes.chromaticities = chroma.map(|c| exr::meta::attribute::Chromaticities {
        red: Vec2(c[0], c[1]),
        green: Vec2(c[2], c[3]),
        blue: Vec2(c[4], c[5]),
        white: Vec2(c[6], c[7]),
    });
    image.write().non_parallel().to_file(path).unwrap();
}

/// Writes a flat (not run-length coded) Radiance RGBE picture of `w × h`,
/// with extra header lines (`PRIMARIES= …`).
pub fn write_hdr(path: &Path, (w, h): (usize, usize), header: &str, f: impl Fn(usize, usize) -> [f32; 3]) {
    let sep = if header.is_empty() { "" } else { "\n" };
    let mut out = format!("#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n{header}{sep}\n-Y {h} +X {w}\n").into_bytes();
    for y in 0..h {
        for x in 0..w {
            let p = f(x, y);
            let m = p.iter().cloned().fold(0.0f32, f32::max);
            if m < 1e-32 {
                out.extend_from_slice(&[0, 0, 0, 0]);
                continue;
            }
            let e = m.log2().floor() as i32 + 1;
            let s = 256.0 / 2f32.powi(e);
            out.extend_from_slice(&[(p[0] * s) as u8, (p[1] * s) as u8, (p[2] * s) as u8, (e + 128) as u8]);
        }
    }
    std::fs::write(path, out).unwrap();
}
