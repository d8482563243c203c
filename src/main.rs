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
    /// Worker threads per stage (default: one per core).
    #[arg(long)]
    threads: Option<usize>,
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
    /// cd/m² per unit of input (default 1 for EXR, 179 for Radiance .hdr).
    #[arg(long, value_name = "CD/M2")]
    nits_per_unit: Option<f64>,
    /// Frames per second (default: the file's framesPerSecond attribute, else 24).
    #[arg(long)]
    fps: Option<f64>,
    /// EXR layer to read (part name, view or channel prefix; default: the first RGB layer).
    #[arg(long)]
    layer: Option<String>,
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
            read: ReadOptions { nits_per_unit: self.nits_per_unit, layer: self.layer.clone() },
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
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Map(a) => {
            let config = a.common.config()?;
            let job = MapJob {
                input: a.input.clone(),
                output: a.output.clone(),
                range: a.frames,
                allow_gaps: a.common.allow_gaps,
                config,
                encode: EncodeOptions {
                    bit_depth: if a.bit_depth == "16" { BitDepth::Sixteen } else { BitDepth::Eight },
                    compression: match a.png_compression {
                        PngCompression::Fast => Compression::Fast,
                        PngCompression::Balanced => Compression::Balanced,
                        PngCompression::High => Compression::High,
                    },
                },
                threads: a.threads,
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
            if !a.quiet {
                let secs = started.elapsed().as_secs_f64();
                let n = report.frames.len();
                let fallback = report.frames.iter().filter(|f| f.fallback).count();
                eprintln!(
                    "wrote {n} frames to {} in {secs:.2} s ({:.1} frames/s); {fallback} linear fallback(s), {} cut(s)",
                    a.output,
                    n as f64 / secs.max(1e-9),
                    report.cuts.len()
                );
            }
            Ok(())
        }
    }
}

fn main() -> ExitCode {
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
            for cause in e.chain().skip(1) {
                eprintln!("  caused by: {cause}");
            }
            let usage = e.downcast_ref::<eyetone::Error>().is_some_and(|e| e.is_usage());
            ExitCode::from(if usage { 2 } else { 1 })
        }
    }
}
