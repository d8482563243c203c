//! The `eyetone` command line: parses arguments, builds a validated
//! configuration, calls one library entry point and maps errors to exit
//! codes (0 success, 1 bad input or failed check, 2 usage error).

use anyhow::Context;
use clap::{Args, Parser, Subcommand, ValueEnum};
use eyetone::adapt;
use eyetone::config::{Config, Cuts, EffectMode, Effects, OnCut, Operator};
use eyetone::curve::{ward97::Ceiling, Display};
use eyetone::input::{FrameRange, ReadOptions};
use eyetone::output::{BitDepth, Compression, EncodeOptions};
use eyetone::pipeline::{self, MapJob, Progress};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Tone maps HDR frame sequences the way a human eye sees them over time.
///
/// eyetone reads OpenEXR or Radiance HDR frames, measures each frame's
/// luminance statistics, follows the eye's adaptation through time and writes
/// numbered sRGB PNGs (Ward Larson, Rushmeier & Piatko 1997 histogram
/// adjustment with glare, colour loss and acuity loss).
///
/// Example: eyetone map sequences/lights-off/frame.%04d.exr -o out/lights-off/frame.%04d.png
#[derive(Parser, Debug)]
#[command(name = "eyetone", version, about, long_about, after_help = EXIT_CODES)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

const EXIT_CODES: &str = "Exit codes: 0 success, 1 bad input or a failed check (the message names the file and frame), 2 usage error.";

#[derive(Subcommand, Debug)]
enum Command {
    /// Tone map a sequence into numbered PNGs.
    Map(MapArgs),
    /// Measure flicker of a written PNG sequence (eyetone's or any tone mapper's).
    Flicker(FlickerArgs),
    /// Like flicker, but exit 1 naming the worst frame when a threshold is exceeded.
    Check(CheckArgs),
    /// Farm step 1: per-frame statistics of a sequence or any frame range of it.
    Analyze(AnalyzeArgs),
    /// Farm step 2: merge statistics pieces and run the eye over the whole shot.
    Plan(PlanArgs),
    /// Farm step 3: render any chunk with a state file; same bytes as `map`.
    Render(RenderArgs),
}

#[derive(Args, Debug)]
struct AnalyzeArgs {
    /// Input pattern, folder or file.
    input: String,
    /// Where to write the statistics (JSON).
    #[arg(long, value_name = "FILE")]
    stats: PathBuf,
    /// Frames to analyse, inclusive: 10-40, 10- or 25.
    #[arg(long, value_name = "A-B")]
    frames: Option<FrameRange>,
    #[command(flatten)]
    common: CommonArgs,
}

#[derive(Args, Debug)]
struct PlanArgs {
    /// Statistics files from any number of `analyze` runs, in any order.
    #[arg(required = true)]
    stats: Vec<PathBuf>,
    /// Where to write the state (JSON): per-frame plans for `render`.
    #[arg(long, value_name = "FILE")]
    state: PathBuf,
    #[command(flatten)]
    common: CommonArgs,
}

#[derive(Args, Debug)]
struct RenderArgs {
    /// Input pattern, folder or file (the one that was analysed).
    input: String,
    /// Output pattern, as for map.
    #[arg(short, long)]
    output: String,
    /// The state file written by `plan`.
    #[arg(long, value_name = "FILE")]
    state: PathBuf,
    /// Frames to render, inclusive.
    #[arg(long, value_name = "A-B")]
    frames: Option<FrameRange>,
    /// PNG sample depth.
    #[arg(long, default_value = "8", value_parser = ["8", "16"])]
    bit_depth: String,
    /// Deflate effort.
    #[arg(long, value_enum, default_value_t = PngCompression::Fast)]
    png_compression: PngCompression,
    /// No progress bar.
    #[arg(short, long)]
    quiet: bool,
    /// Worker threads, which decode and render (default: one per core).
    #[arg(long)]
    threads: Option<usize>,
}

fn encode_options(bit_depth: &str, c: PngCompression) -> EncodeOptions {
    EncodeOptions {
        bit_depth: if bit_depth == "16" { BitDepth::Sixteen } else { BitDepth::Eight },
        compression: match c {
            PngCompression::Fast => Compression::Fast,
            PngCompression::Balanced => Compression::Balanced,
            PngCompression::High => Compression::High,
        },
    }
}

#[derive(Args, Debug)]
struct FlickerArgs {
    /// The PNGs: a pattern (out/frame.%04d.png), a folder, or a file.
    output: String,
    /// The input sequence, for the input key (M1 jump, M3) and static pixels (M2).
    #[arg(long, value_name = "PATTERN")]
    input: Option<String>,
    /// The run's --report, for cuts, adaptation and tone curves (M4).
    #[arg(long, value_name = "FILE")]
    report: Option<PathBuf>,
    /// Frames per second (default: the report's, else 24).
    #[arg(long)]
    fps: Option<f64>,
    /// File of frame numbers that start a shot.
    #[arg(long, value_name = "FILE")]
    cuts: Option<PathBuf>,
    /// cd/m² per unit of the input (as for map).
    #[arg(long, value_name = "CD/M2")]
    nits_per_unit: Option<f64>,
    /// Write the metrics as JSON.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Draw mean output brightness, input log-mean and adaptation over time.
    #[arg(long, value_name = "FILE.svg")]
    plot: Option<PathBuf>,
}

#[derive(Args, Debug)]
struct CheckArgs {
    #[command(flatten)]
    flicker: FlickerArgs,
    /// Largest allowed GBF_hf (RMS of mean L* around its ±0.25 s average), L*.
    #[arg(long, default_value_t = 0.5)]
    max_gbf_hf: f64,
    /// Largest allowed mean-L* step while the input is static, L*.
    #[arg(long, default_value_t = 1.0)]
    max_gbf_jump: f64,
    /// Largest allowed fraction of frames with a brightness reversal.
    #[arg(long, default_value_t = 0.0)]
    max_reversals: f64,
    /// Largest allowed tone-curve step between frames, display JNDs (needs --report).
    #[arg(long, default_value_t = 1.0)]
    max_m4: f64,
    /// Largest allowed per-pixel flicker M2 over static pixels, L* (needs --input).
    #[arg(long, default_value_t = 0.5)]
    max_m2: f64,
}

#[derive(Args, Debug)]
struct MapArgs {
    /// Input: a pattern (shot/beauty.%04d.exr or shot/beauty.####.exr), a folder of numbered frames, or one file.
    input: String,
    /// Output: a pattern (out/frame.%04d.png or out/frame.####.png; input frame numbers are kept), a folder, or one file for a single frame.
    #[arg(short, long)]
    output: String,
    /// Frames to map, inclusive: 10-40, 10- or 25.
    #[arg(long, value_name = "A-B")]
    frames: Option<FrameRange>,
    #[command(flatten)]
    common: CommonArgs,
    /// PNG sample depth (8 or 16 bits, sRGB-encoded).
    #[arg(long, default_value = "8", value_parser = ["8", "16"])]
    bit_depth: String,
    /// Deflate effort: fast (~11 ms per 1080p frame), balanced (~600 ms, 4 % smaller), high.
    #[arg(long, value_enum, default_value_t = PngCompression::Fast)]
    png_compression: PngCompression,
    /// Write a JSON report of every frame (statistics, eye state, curve, effects, stage times).
    #[arg(long, value_name = "FILE")]
    report: Option<PathBuf>,
    /// No progress bar.
    #[arg(short, long)]
    quiet: bool,
    /// Worker threads, which decode and render (default: one per core).
    #[arg(long)]
    threads: Option<usize>,
    /// Continue a killed run: keep the PNGs already written, replay their statistics, write the rest (same bytes as one run).
    #[arg(long)]
    resume: bool,
}

/// Options shared by every command that computes frames.
#[derive(Args, Debug)]
struct CommonArgs {
    /// Tone-mapping operator.
    #[arg(long, value_enum, default_value_t = OperatorArg::Ward97)]
    operator: OperatorArg,
    /// Ward 97 ceiling: human (never more visible than in the world) or linear (never exaggerate contrast).
    #[arg(long, value_enum, default_value_t = CeilingArg::Human)]
    ceiling: CeilingArg,
    /// Eye adaptation model through time.
    #[arg(long, value_enum, default_value_t = AdaptationArg::Pattanaik00)]
    adaptation: AdaptationArg,
    /// Physiology speed-up for artistic use (2 = adapt twice as fast).
    #[arg(long, default_value_t = 1.0, value_name = "FACTOR")]
    time_scale: f64,
    /// ev-speed: brightening speed, EV per second.
    #[arg(long, default_value_t = 3.0, value_name = "EV/S")]
    ev_up: f64,
    /// ev-speed: darkening speed, EV per second.
    #[arg(long, default_value_t = 1.0, value_name = "EV/S")]
    ev_down: f64,
    /// Time constant of the histogram-shape smoothing, seconds (noise and small flicker are averaged over it).
    #[arg(long, default_value_t = 1.0, value_name = "S")]
    histogram_tau: f64,
    /// Artistic limit: the displayed adaptation moves at most this many EV per second. Off by default, so the display follows the adaptation model; a limit departs from the model (a lights-off then shows no recovery).
    #[arg(long, value_name = "EV/S")]
    max_speed: Option<f64>,
    /// Veiling glare: auto runs it only where a bright source needs it.
    #[arg(long, value_enum, default_value_t = Mode::Auto)]
    glare: Mode,
    /// Scotopic colour loss: auto runs it only in mesopic and scotopic frames.
    #[arg(long, value_enum, default_value_t = Mode::Auto)]
    scotopic: Mode,
    /// Acuity loss: auto runs it only where the eye resolves less than the display shows.
    #[arg(long, value_enum, default_value_t = Mode::Auto)]
    acuity: Mode,
    /// Shortcut for --glare auto --scotopic auto --acuity auto (overrides them).
    #[arg(long)]
    human: bool,
    /// Horizontal field of view of the frames, degrees.
    #[arg(long, default_value_t = 40.0, value_name = "DEG")]
    fov: f64,
    /// Display peak luminance, cd/m².
    #[arg(long, default_value_t = 100.0, value_name = "CD/M2")]
    ld_max: f64,
    /// Display dynamic range Ldmax/Ldmin.
    #[arg(long, default_value_t = 100.0, value_name = "RATIO")]
    ld_range: f64,
    /// cd/m² per unit of input. Default: the file's own (an EXR's whiteLuminance, 179 for Radiance .hdr); an EXR without one is taken as relative, 1.0 = 100 cd/m² (SDR reference white), and the run says so.
    #[arg(long, value_name = "CD/M2")]
    nits_per_unit: Option<f64>,
    /// Frames per second (default: the file's framesPerSecond attribute, else 24).
    #[arg(long)]
    fps: Option<f64>,
    /// EXR layer to read (part name, view or channel prefix; default: the first RGB layer).
    #[arg(long)]
    layer: Option<String>,
    /// Memory for frames, MB: a frame needing more than an eighth of it (20 bytes a pixel) is refused from its header, before anything is allocated. Default: half of the machine's memory.
    #[arg(long, value_name = "MB")]
    memory_limit: Option<u64>,
    /// An input's alpha: keep writes RGBA PNGs with straight alpha (the colour un-premultiplied); drop writes the premultiplied colour, as over black, in RGB.
    #[arg(long, value_enum, default_value_t = AlphaArg::Keep)]
    alpha: AlphaArg,
    /// File of frame numbers that start a new shot (one per line).
    #[arg(long, value_name = "FILE")]
    cuts: Option<PathBuf>,
    /// Do not detect hard cuts from the input.
    #[arg(long)]
    no_cut_detection: bool,
    /// At a cut: reset the eye to the new shot's steady state, or adapt through it.
    #[arg(long, value_enum, default_value_t = OnCutArg::Reset)]
    on_cut: OnCutArg,
    /// Start adapted to the first N frames pooled instead of the first frame.
    #[arg(long, default_value_t = 0, value_name = "N")]
    preroll: usize,
    /// Treat missing frame numbers as elapsed time instead of an error.
    #[arg(long)]
    allow_gaps: bool,
    /// exact (the curve's formula per pixel, the yardstick), balanced (4096-entry table) or fast (1024 entries, bit-trick log).
    #[arg(long, value_enum, default_value_t = QualityArg::Balanced)]
    quality: QualityArg,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
enum QualityArg {
    Exact,
    Balanced,
    Fast,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
enum OperatorArg {
    Ward97,
    Ward94,
    Tumblin99,
    Linear,
}
#[derive(ValueEnum, Clone, Copy, Debug)]
enum CeilingArg {
    Human,
    Linear,
}
#[derive(ValueEnum, Clone, Copy, Debug)]
enum AdaptationArg {
    Pattanaik00,
    Krawczyk05,
    EvSpeed,
    Shot,
    None,
}
#[derive(ValueEnum, Clone, Copy, Debug)]
enum Mode {
    Auto,
    On,
    Off,
}
#[derive(ValueEnum, Clone, Copy, Debug)]
enum AlphaArg {
    Keep,
    Drop,
}
#[derive(ValueEnum, Clone, Copy, Debug)]
enum OnCutArg {
    Reset,
    Adapt,
}
#[derive(ValueEnum, Clone, Copy, Debug)]
enum PngCompression {
    Fast,
    Balanced,
    High,
}

fn mode(m: Mode) -> EffectMode {
    match m {
        Mode::Auto => EffectMode::Auto,
        Mode::On => EffectMode::On,
        Mode::Off => EffectMode::Off,
    }
}

impl CommonArgs {
    fn config(&self) -> anyhow::Result<Config> {
        let cut_frames = match &self.cuts {
            Some(p) => read_cuts(p)?,
            None => Vec::new(),
        };
        let effects = if self.human {
            Effects::default()
        } else {
            Effects { glare: mode(self.glare), scotopic: mode(self.scotopic), acuity: mode(self.acuity) }
        };
        Ok(Config {
            read: ReadOptions {
                nits_per_unit: self.nits_per_unit,
                layer: self.layer.clone(),
                alpha: match self.alpha {
                    AlphaArg::Keep => eyetone::input::AlphaMode::Keep,
                    AlphaArg::Drop => eyetone::input::AlphaMode::Drop,
                },
                max_frame_bytes: Some(self.memory_limit.map_or_else(half_of_memory, |mb| mb << 20) / 8),
            },
            fov_deg: self.fov,
            display: Display { ld_max_cd_m2: self.ld_max, ld_range: self.ld_range },
            operator: match self.operator {
                OperatorArg::Ward97 => Operator::Ward97,
                OperatorArg::Ward94 => Operator::Ward94,
                OperatorArg::Tumblin99 => Operator::Tumblin99,
                OperatorArg::Linear => Operator::Linear,
            },
            ceiling: match self.ceiling {
                CeilingArg::Human => Ceiling::Human,
                CeilingArg::Linear => Ceiling::Linear,
            },
            adaptation: adapt::Params {
                model: match self.adaptation {
                    AdaptationArg::Pattanaik00 => adapt::Model::Pattanaik00,
                    AdaptationArg::Krawczyk05 => adapt::Model::Krawczyk05,
                    AdaptationArg::EvSpeed => adapt::Model::EvSpeed,
                    AdaptationArg::Shot => adapt::Model::Shot,
                    AdaptationArg::None => adapt::Model::None,
                },
                time_scale: self.time_scale,
                ev_up_per_s: self.ev_up,
                ev_down_per_s: self.ev_down,
                histogram_tau_s: self.histogram_tau,
                max_speed_ev_per_s: self.max_speed,
            },
            effects,
            cuts: Cuts {
                detect: !self.no_cut_detection,
                frames: cut_frames,
                on_cut: match self.on_cut {
                    OnCutArg::Reset => OnCut::Reset,
                    OnCutArg::Adapt => OnCut::Adapt,
                },
            },
            fps: self.fps,
            preroll_frames: self.preroll,
            quality: match self.quality {
                QualityArg::Exact => eyetone::config::Quality::Exact,
                QualityArg::Balanced => eyetone::config::Quality::Balanced,
                QualityArg::Fast => eyetone::config::Quality::Fast,
            },
        })
    }
}

fn read_cuts(path: &Path) -> anyhow::Result<Vec<i64>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read cut list {}", path.display()))?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let t = line.split('#').next().unwrap_or("").trim();
        if t.is_empty() {
            continue;
        }
        out.push(
            t.parse::<i64>()
                .with_context(|| format!("{}:{}: not a frame number: {t:?}", path.display(), i + 1))?,
        );
    }
    Ok(out)
}

/// A progress bar on a terminal; nothing otherwise.
struct Bar(Option<indicatif::ProgressBar>);

impl Bar {
    fn new(quiet: bool) -> Bar {
        if quiet || !std::io::stderr().is_terminal() {
            return Bar(None);
        }
        Bar(Some(indicatif::ProgressBar::new(0)))
    }
}

impl Progress for Bar {
    fn begin(&self, frames: usize) {
        if let Some(b) = &self.0 {
            b.set_length(frames as u64);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} frames  {per_sec}  ETA {eta}  {msg}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
        }
    }
    fn frame_written(&self, number: Option<i64>, _path: &Path) {
        if let Some(b) = &self.0 {
            b.inc(1);
            if let Some(n) = number {
                b.set_message(format!("frame {n}"));
            }
        }
    }

    fn calibration(&self, first: &Path, c: &eyetone::input::Calibration) {
        if c.source == eyetone::input::CalibrationSource::Assumed {
            let note = format!(
                "eyetone: note: {} has no calibration (no whiteLuminance attribute): taking 1.0 as {} cd/m², \
                 the SDR reference white. If the file is in cd/m², give --nits-per-unit 1 (or the right scale).",
                first.display(),
                c.nits_per_unit
            );
            match &self.0 {
                Some(b) => b.println(note),
                None => eprintln!("{note}"),
            }
        }
    }
}

fn flicker(a: &FlickerArgs) -> anyhow::Result<eyetone::metrics::FlickerReport> {
    let report: Option<eyetone::report::Report> = match &a.report {
        Some(p) => Some(pipeline::read_json(p)?),
        None => None,
    };
    let opts = eyetone::metrics::FlickerOptions {
        input: a.input.clone(),
        read: ReadOptions { nits_per_unit: a.nits_per_unit, ..Default::default() },
        report,
        fps: a.fps,
        cuts: match &a.cuts {
            Some(p) => read_cuts(p)?,
            None => vec![],
        },
    };
    let r = eyetone::metrics::measure(&a.output, &opts)?;
    let fmt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.3}"));
    println!("| shot | frames | GBF_hf (L*) | GBF_jump (L*) | M2 p95 (L*) | M3 reversals | M4 (JND) |");
    println!("|---|---|---|---|---|---|---|");
    for (i, s) in r.shots.iter().enumerate() {
        println!(
            "| {} | {}-{} | {:.3} | {:.3}{} | {} | {:.3} | {}{} |",
            i + 1,
            s.first.unwrap_or(0),
            s.last.unwrap_or(0),
            s.gbf_hf,
            s.gbf_jump,
            s.gbf_jump_frame.map_or(String::new(), |f| format!(" @{f}")),
            fmt(s.m2),
            s.m3,
            fmt(s.m4),
            s.m4_frame.filter(|_| s.m4.is_some_and(|m| m > 0.0)).map_or(String::new(), |f| format!(" @{f}")),
        );
    }
    if !r.gated {
        eprintln!(
            "note: the input's light level is unknown (give --input or --report), so light changes count as flicker"
        );
    }
    if r.shots.iter().any(|s| s.m2.is_some() && s.m2_scope == eyetone::metrics::M2Scope::AllPixels) {
        eprintln!("note: M2 is over all pixels: without --input, static pixels cannot be told");
    }
    if let Some(p) = &a.json {
        pipeline::write_json(p, &r)?;
    }
    if let Some(p) = &a.plot {
        use eyetone::metrics::svg::{panels, Panel, Series};
        let t = |i: usize| i as f64 / r.fps;
        let log10 = |ev: f64| ev * std::f64::consts::LN_2 / std::f64::consts::LN_10;
        let series = |name, colour, f: &dyn Fn(&eyetone::metrics::FrameMeasure) -> Option<f64>| Series {
            name,
            colour,
            points: r.frames.iter().enumerate().filter_map(|(i, m)| f(m).map(|v| (t(i), v))).collect(),
        };
        let mut level = vec![series("input log-mean", "#1f77b4", &|m| m.input_key_ev.map(log10))];
        if r.frames.iter().any(|f| f.adaptation_ev.is_some()) {
            level.push(series("eye's adaptation", "#2ca02c", &|m| m.adaptation_ev.map(log10)));
        }
        if r.frames.iter().any(|f| f.cone_ev.is_some()) {
            level.push(series("cones", "#9467bd", &|m| m.cone_ev.map(log10)));
            level.push(series("rods", "#8c564b", &|m| m.rod_ev.map(log10)));
        }
        let mut list = Vec::new();
        if level.iter().any(|s| !s.points.is_empty()) {
            level.retain(|s| !s.points.is_empty());
            list.push(Panel { y_label: "log10 cd/m²", y_range: None, series: level });
        }
        list.push(Panel {
            y_label: "output mean L*",
            y_range: Some((0.0, 100.0)),
            series: vec![series("output mean L*", "#d62728", &|m| Some(m.mean_lstar))],
        });
        let cuts: Vec<f64> = r.frames.iter().enumerate().filter(|(_, f)| f.cut).map(|(i, _)| t(i)).collect();
        let title =
            p.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_else(|| a.output.clone());
        let svg = panels(&title, "time (s)", &list, &cuts);
        std::fs::write(p, svg).with_context(|| format!("cannot write {}", p.display()))?;
    }
    Ok(r)
}

/// Half of the machine's physical memory, bytes (4 GiB if it cannot be read).
fn half_of_memory() -> u64 {
    // SAFETY: sysconf takes no pointers and only reads a system value.
    let (pages, size) = unsafe { (libc::sysconf(libc::_SC_PHYS_PAGES), libc::sysconf(libc::_SC_PAGESIZE)) };
    if pages > 0 && size > 0 {
        (pages as u64).saturating_mul(size as u64) / 2
    } else {
        8 << 30
    }
}

/// `1, 2, 3, … 40` for a long list of frame numbers.
fn frame_list(frames: &[i64]) -> String {
    let shown: Vec<String> = frames.iter().take(5).map(|f| f.to_string()).collect();
    if frames.len() > 5 {
        format!("{}, … {}", shown.join(", "), frames[frames.len() - 1])
    } else {
        shown.join(", ")
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Flicker(a) => flicker(&a).map(|_| ()),
        Command::Analyze(a) => {
            let config = a.common.config()?;
            let stats = eyetone::farm::analyze(&a.input, a.frames, a.common.allow_gaps, &config)?;
            pipeline::write_json(&a.stats, &stats)?;
            eprintln!("analysed {} frames into {}", stats.frames.len(), a.stats.display());
            Ok(())
        }
        Command::Plan(a) => {
            let config = a.common.config()?;
            let t = std::time::Instant::now();
            let mut pieces = Vec::new();
            for p in &a.stats {
                let s: eyetone::farm::StatsFile = pipeline::read_json(p)?;
                pieces.push((p.display().to_string(), s));
            }
            let state = eyetone::farm::plan(&pieces, &config, a.common.allow_gaps)?;
            pipeline::write_json(&a.state, &state)?;
            eprintln!(
                "planned {} frames into {} in {:.3} s",
                state.frames.len(),
                a.state.display(),
                t.elapsed().as_secs_f64()
            );
            Ok(())
        }
        Command::Render(a) => {
            let state: eyetone::farm::StateFile = pipeline::read_json(&a.state)?;
            let bar = Bar::new(a.quiet);
            let reports = eyetone::farm::render(
                &a.input,
                &a.output,
                &state,
                &a.state,
                a.frames,
                encode_options(&a.bit_depth, a.png_compression),
                a.threads,
                &bar,
            )?;
            if let Some(b) = &bar.0 {
                b.finish_and_clear();
            }
            if !a.quiet {
                eprintln!("rendered {} frames to {}", reports.len(), a.output);
            }
            Ok(())
        }
        Command::Check(c) => {
            let r = flicker(&c.flicker)?;
            let w = r.worst();
            let mut failed = Vec::new();
            let at = |f: Option<i64>| f.map_or(String::new(), |f| format!(" (worst at frame {f})"));
            if w.gbf_hf > c.max_gbf_hf {
                failed.push(format!("GBF_hf {:.3} L* > {}", w.gbf_hf, c.max_gbf_hf));
            }
            if w.gbf_jump > c.max_gbf_jump {
                failed.push(format!(
                    "GBF_jump {:.3} L* > {}{}",
                    w.gbf_jump,
                    c.max_gbf_jump,
                    at(w.gbf_jump_frame)
                ));
            }
            if w.m3 > c.max_reversals {
                failed
                    .push(format!("reversals {:.3} > {} (frames {:?})", w.m3, c.max_reversals, w.m3_frames));
            }
            if let Some(m4) = w.m4.filter(|m| *m > c.max_m4) {
                failed.push(format!("M4 {m4:.3} JND > {}{}", c.max_m4, at(w.m4_frame)));
            }
            if let Some(m2) = w.m2.filter(|m| *m > c.max_m2) {
                failed.push(format!("M2 {m2:.3} L* > {}", c.max_m2));
            }
            if failed.is_empty() {
                eprintln!("check passed: {}", c.flicker.output);
                Ok(())
            } else {
                Err(eyetone::Error::CheckFailed(format!("{}: {}", c.flicker.output, failed.join("; ")))
                    .into())
            }
        }
        Command::Map(a) => {
            let config = a.common.config()?;
            let job = MapJob {
                input: a.input.clone(),
                output: a.output.clone(),
                range: a.frames,
                allow_gaps: a.common.allow_gaps,
                config,
                encode: encode_options(&a.bit_depth, a.png_compression),
                threads: a.threads,
                resume: a.resume,
            };
            let bar = Bar::new(a.quiet);
            let started = std::time::Instant::now();
            let report = pipeline::map(&job, &bar)?;
            if let Some(b) = &bar.0 {
                b.finish_and_clear();
            }
            if let Some(p) = &a.report {
                pipeline::write_json(p, &report)?;
            }
            let ignored: Vec<i64> =
                report.frames.iter().filter(|f| f.alpha_ignored).filter_map(|f| f.frame).collect();
            if report.frames.iter().any(|f| f.alpha_ignored) {
                eprintln!(
                    "eyetone: note: the alpha channel is all zero over an image with light in it{}: written opaque",
                    if ignored.is_empty() { String::new() } else { format!(" (frames {})", frame_list(&ignored)) }
                );
            }
            if let Some(c) = report.calibration.as_ref().filter(|c| !c.disagreeing_frames.is_empty()) {
                eprintln!(
                    "eyetone: note: {} frame(s) carry another calibration than the first ({}): all were read at {} cd/m² per unit",
                    c.disagreeing_frames.len(),
                    frame_list(&c.disagreeing_frames),
                    c.nits_per_unit
                );
            }
            if !a.quiet {
                let secs = started.elapsed().as_secs_f64();
                let n = report.frames.len();
                let count = |f: &dyn Fn(&eyetone::report::FrameReport) -> bool| {
                    report.frames.iter().filter(|r| f(r)).count()
                };
                let fallback = count(&|f| f.fallback);
                let held = count(&|f| f.times.repeat);
                eprintln!(
                    "wrote {n} frames to {} in {secs:.2} s ({:.1} frames/s); {fallback} linear fallback(s), {} cut(s), \
                     {held} held frame(s) not decoded again; glare ran on {}, colour loss on {}, acuity on {} frame(s)",
                    a.output,
                    n as f64 / secs.max(1e-9),
                    report.cuts.len(),
                    count(&|f| f.glare.ran),
                    count(&|f| f.scotopic.ran),
                    count(&|f| f.acuity.ran),
                );
            }
            Ok(())
        }
    }
}

/// Fixes glibc's mmap threshold at 1 MiB. By default it rises to the largest
/// buffer ever freed (a frame's plane, 2–32 MB), after which frame-sized
/// buffers live in the heap, whose holes fragment: peak memory then crept
/// with sequence length (960×540: +10 % from 50 to 500 frames, and about
/// 10 MB more overall). Fixed, buffers of 1 MiB and more are mapped and
/// returned whole; the pipeline recycles its own (`eyetone::buffers`), so
/// they are rarely mapped at all and this costs no time (docs/bench.md).
///
/// Fixing it also freezes the trim threshold at 128 KiB, so each worker
/// thread's heap handed its free top back with `madvise` whenever a few
/// hundred KiB were freed there, and faulted the pages in again on the next
/// frame (at about 2 µs a page here: 1,200 page faults and ~6 % of the CPU
/// time a 1080p frame). A 64 MiB trim threshold keeps them; the working set
/// is bounded anyway, so peak memory does not grow.
fn fixed_mmap_threshold() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets allocator parameters; called before any thread starts.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 1 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 64 << 20);
    }
}

fn main() -> ExitCode {
    fixed_mmap_threshold();
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("eyetone: error: {e}");
            // A cause the message already quotes (an I/O error's text after
            // the file's name) is not said twice.
            let mut said = e.to_string();
            for cause in e.chain().skip(1) {
                let text = cause.to_string();
                if !said.contains(&text) {
                    eprintln!("  caused by: {text}");
                }
                said = text;
            }
            let usage = e.downcast_ref::<eyetone::Error>().is_some_and(|e| e.is_usage());
            ExitCode::from(if usage { 2 } else { 1 })
        }
    }
}
