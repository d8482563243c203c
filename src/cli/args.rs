//! The command line's arguments: clap types over the library's own enums
//! (which derive `ValueEnum` behind the `cli` feature, so nothing is
//! mirrored here).

use clap::{Args, Parser, Subcommand};
use eyetone::{
    Adaptation, AdaptationParams, AlphaMode, BitDepth, Ceiling, Compression, Config, Cuts, Display,
    DisplaySpace, EffectMode, Effects, FrameRange, GamutMapping, InputSpace, OnCut, Operator, Quality,
    ReadOptions, WhiteBalance,
};
use std::path::PathBuf;

/// Tone maps HDR frame sequences the way a human eye sees them over time.
///
/// eyetone reads OpenEXR or Radiance HDR frames, measures each frame's
/// luminance statistics, follows the eye's adaptation through time and writes
/// numbered PNGs for an sRGB, Display P3 or Rec.2100 PQ/HLG display (Ward Larson, Rushmeier & Piatko 1997 histogram
/// adjustment with glare, colour loss and acuity loss).
///
/// Example: eyetone map sequences/lights-off/frame.%04d.exr -o out/lights-off/frame.%04d.png
#[derive(Parser, Debug)]
#[command(name = "eyetone", version, about, long_about, after_help = EXIT_CODES)]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub(crate) command: Command,
}

pub(crate) const EXIT_CODES: &str = "Exit codes: 0 success, 1 bad input or a failed check (the message names the file and frame), 2 usage error.";

#[derive(Subcommand, Debug)]
pub(crate) enum Command {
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
    /// One self-contained HTML page of a run (map --report): settings, flicker per shot with pass/fail, time plots, filmstrip.
    Report(ReportArgs),
}

#[derive(Args, Debug)]
pub(crate) struct ReportArgs {
    /// The run's report, as written by `map --report`; or a farm's reports, one per `render --report` chunk.
    #[arg(required = true, value_name = "REPORT.json")]
    pub(crate) reports: Vec<PathBuf>,
    /// Where to write the page (HTML).
    #[arg(short, long, value_name = "FILE.html")]
    pub(crate) output: PathBuf,
    /// The input sequence, for the input key and static pixels (default: the report's input, found from any folder).
    #[arg(long, value_name = "PATTERN")]
    pub(crate) input: Option<String>,
    /// No progress bar.
    #[arg(short, long)]
    pub(crate) quiet: bool,
}

#[derive(Args, Debug)]
pub(crate) struct AnalyzeArgs {
    /// Input pattern, folder or file.
    pub(crate) input: String,
    /// Where to write the statistics (JSON).
    #[arg(long, value_name = "FILE")]
    pub(crate) stats: PathBuf,
    /// Frames to analyse, inclusive: 10-40, 10- or 25.
    #[arg(long, value_name = "A-B")]
    pub(crate) frames: Option<FrameRange>,
    #[command(flatten)]
    pub(crate) common: CommonArgs,
}

#[derive(Args, Debug)]
pub(crate) struct PlanArgs {
    /// Statistics files from any number of `analyze` runs, in any order.
    #[arg(required = true)]
    pub(crate) stats: Vec<PathBuf>,
    /// Where to write the state (JSON): per-frame plans for `render`.
    #[arg(long, value_name = "FILE")]
    pub(crate) state: PathBuf,
    #[command(flatten)]
    pub(crate) common: CommonArgs,
}

#[derive(Args, Debug)]
pub(crate) struct RenderArgs {
    /// Input pattern, folder or file (the one that was analysed).
    pub(crate) input: String,
    /// Output pattern, as for map.
    #[arg(short, long)]
    pub(crate) output: String,
    /// The state file written by `plan`.
    #[arg(long, value_name = "FILE")]
    pub(crate) state: PathBuf,
    /// Frames to render, inclusive.
    #[arg(long, value_name = "A-B")]
    pub(crate) frames: Option<FrameRange>,
    /// Write a JSON report of the chunk's frames, as map --report does (`eyetone report` takes every chunk's).
    #[arg(long, value_name = "FILE")]
    pub(crate) report: Option<PathBuf>,
    /// PNG sample depth. Default: 8, or 16 for an HDR --display (the state file's).
    #[arg(long, value_enum)]
    pub(crate) bit_depth: Option<BitDepth>,
    /// Deflate effort.
    #[arg(long, value_enum, default_value_t = Compression::Fast)]
    pub(crate) png_compression: Compression,
    /// No progress bar.
    #[arg(short, long)]
    pub(crate) quiet: bool,
    /// Worker threads, which decode and render (default: one per core).
    #[arg(long)]
    pub(crate) threads: Option<usize>,
}

#[derive(Args, Debug)]
pub(crate) struct FlickerArgs {
    /// The PNGs: a pattern (out/frame.%04d.png), a folder, or a file.
    pub(crate) output: String,
    /// The input sequence, for the input key (M1 jump, M3) and static pixels (M2).
    #[arg(long, value_name = "PATTERN")]
    pub(crate) input: Option<String>,
    /// The run's --report, for cuts, adaptation and tone curves (M4).
    #[arg(long, value_name = "FILE")]
    pub(crate) report: Option<PathBuf>,
    /// Frames per second (default: the report's, else 24).
    #[arg(long)]
    pub(crate) fps: Option<f64>,
    /// File of frame numbers that start a shot.
    #[arg(long, value_name = "FILE")]
    pub(crate) cuts: Option<PathBuf>,
    /// cd/m² per unit of the input (as for map).
    #[arg(long, value_name = "CD/M2", allow_negative_numbers = true)]
    pub(crate) nits_per_unit: Option<f64>,
    /// Write the metrics as JSON.
    #[arg(long, value_name = "FILE")]
    pub(crate) json: Option<PathBuf>,
    /// Draw mean output brightness, input log-mean and adaptation over time.
    #[arg(long, value_name = "FILE.svg")]
    pub(crate) plot: Option<PathBuf>,
    /// Write one self-contained HTML page: metrics per shot with pass/fail, time plots, filmstrip (with --report, also the run's settings and effects).
    #[arg(long, value_name = "FILE.html")]
    pub(crate) html: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub(crate) struct CheckArgs {
    #[command(flatten)]
    pub(crate) flicker: FlickerArgs,
    /// Largest allowed GBF_hf (RMS of mean L* around its ±0.25 s average), L*.
    #[arg(long, default_value_t = 0.5)]
    pub(crate) max_gbf_hf: f64,
    /// Largest allowed mean-L* step while the input is static, L*.
    #[arg(long, default_value_t = 1.0)]
    pub(crate) max_gbf_jump: f64,
    /// Largest allowed fraction of frames with a brightness reversal.
    #[arg(long, default_value_t = 0.0)]
    pub(crate) max_reversals: f64,
    /// Largest allowed tone-curve step between frames, display JNDs (needs --report).
    #[arg(long, default_value_t = 1.0)]
    pub(crate) max_m4: f64,
    /// Largest allowed per-pixel flicker M2 over static pixels, L* (needs --input).
    #[arg(long, default_value_t = 0.5)]
    pub(crate) max_m2: f64,
}

#[derive(Args, Debug)]
pub(crate) struct MapArgs {
    /// Input: a pattern (shot/beauty.%04d.exr or shot/beauty.####.exr), a folder of numbered frames, or one file.
    pub(crate) input: String,
    /// Output: a pattern (out/frame.%04d.png or out/frame.####.png; input frame numbers are kept), a folder, or one file for a single frame.
    #[arg(short, long)]
    pub(crate) output: String,
    /// Frames to map, inclusive: 10-40, 10- or 25.
    #[arg(long, value_name = "A-B")]
    pub(crate) frames: Option<FrameRange>,
    #[command(flatten)]
    pub(crate) common: CommonArgs,
    /// PNG sample depth, 8 or 16 bits. Default: 8, or 16 for rec2100-pq and rec2100-hlg.
    #[arg(long, value_enum)]
    pub(crate) bit_depth: Option<BitDepth>,
    /// Deflate effort: fast, balanced (far slower, a few % smaller) or high (slowest, smallest).
    #[arg(long, value_enum, default_value_t = Compression::Fast)]
    pub(crate) png_compression: Compression,
    /// Write a JSON report of every frame (statistics, eye state, curve, effects, stage times).
    #[arg(long, value_name = "FILE")]
    pub(crate) report: Option<PathBuf>,
    /// No progress bar.
    #[arg(short, long)]
    pub(crate) quiet: bool,
    /// Worker threads, which decode and render (default: one per core).
    #[arg(long)]
    pub(crate) threads: Option<usize>,
    /// Continue a killed run: keep the PNGs already written, replay their statistics, write the rest (same bytes as one run).
    #[arg(long)]
    pub(crate) resume: bool,
}

/// Options shared by every command that computes frames.
#[derive(Args, Debug)]
pub(crate) struct CommonArgs {
    /// Tone-mapping operator.
    #[arg(long, value_enum, default_value_t = Operator::Ward97)]
    pub(crate) operator: Operator,
    /// Ward 97 ceiling: human (never more visible than in the world) or linear (never exaggerate contrast).
    #[arg(long, value_enum, default_value_t = Ceiling::Human)]
    pub(crate) ceiling: Ceiling,
    /// Eye adaptation model through time.
    #[arg(long, value_enum, default_value_t = Adaptation::Pattanaik00)]
    pub(crate) adaptation: Adaptation,
    /// Physiology speed-up for artistic use (2 = adapt twice as fast).
    #[arg(long, default_value_t = 1.0, value_name = "FACTOR", allow_negative_numbers = true)]
    pub(crate) time_scale: f64,
    /// ev-speed: brightening speed, EV per second.
    #[arg(long, default_value_t = 3.0, value_name = "EV/S", allow_negative_numbers = true)]
    pub(crate) ev_up: f64,
    /// ev-speed: darkening speed, EV per second.
    #[arg(long, default_value_t = 1.0, value_name = "EV/S", allow_negative_numbers = true)]
    pub(crate) ev_down: f64,
    /// Time constant of the histogram-shape smoothing, seconds (noise and small flicker are averaged over it).
    #[arg(long, default_value_t = 1.0, value_name = "S", allow_negative_numbers = true)]
    pub(crate) histogram_tau: f64,
    /// Artistic limit: the displayed adaptation moves at most this many EV per second. Off by default, so the display follows the adaptation model; a limit departs from the model (a lights-off then shows no recovery).
    #[arg(long, value_name = "EV/S", allow_negative_numbers = true)]
    pub(crate) max_speed: Option<f64>,
    /// Veiling glare: auto runs it only where a bright source needs it.
    #[arg(long, value_enum, default_value_t = EffectMode::Auto)]
    pub(crate) glare: EffectMode,
    /// Scotopic colour loss: auto runs it only in mesopic and scotopic frames.
    #[arg(long, value_enum, default_value_t = EffectMode::Auto)]
    pub(crate) scotopic: EffectMode,
    /// Acuity loss: auto runs it only where the eye resolves less than the display shows.
    #[arg(long, value_enum, default_value_t = EffectMode::Auto)]
    pub(crate) acuity: EffectMode,
    /// Glare, colour loss and acuity on auto, as pcond's -h: the defaults already, so this only overrides a --glare, --scotopic or --acuity given with it.
    #[arg(long)]
    pub(crate) human: bool,
    /// Horizontal field of view of the frames, degrees. Default: a Radiance picture's own VIEW line (as pcond reads it), else 40.
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub(crate) fov: Option<f64>,
    /// The display written for: srgb; display-p3 (P3 primaries, sRGB curve); rec2100-pq or rec2100-hlg (Rec.2020 primaries, 16-bit PNG with a cICP chunk). The eye model maps to its range.
    #[arg(long, value_enum, default_value_t = DisplaySpace::Srgb)]
    pub(crate) display: DisplaySpace,
    /// Display peak luminance, cd/m². Default: 100, or 1000 for rec2100-pq and rec2100-hlg.
    #[arg(long, value_name = "CD/M2", allow_negative_numbers = true)]
    pub(crate) ld_max: Option<f64>,
    /// Display dynamic range Ldmax/Ldmin. Default: 100, or 10000 for rec2100-pq and rec2100-hlg.
    #[arg(long, value_name = "RATIO", allow_negative_numbers = true)]
    pub(crate) ld_range: Option<f64>,
    /// Colours the display cannot show: oklab lowers chroma at constant OkLab lightness and hue; desaturate moves toward grey of the same luminance in linear light; clip clips each channel (hue shifts; the output before output version 3).
    #[arg(long, value_enum, default_value_t = GamutMapping::Oklab)]
    pub(crate) gamut: GamutMapping,
    /// The frames' colour space, over the file's own: rec709, acescg, aces2065-1, rec2020, p3-d65, xyz, or an OpenColorIO ACES config name (ACEScg, ACES2065-1, Linear Rec.2020, ...). Default: an EXR's chromaticities attribute (else Rec.709), a Radiance PRIMARIES line (else Radiance's primaries).
    #[arg(long, value_name = "NAME")]
    pub(crate) input_space: Option<InputSpace>,
    /// Chromatic adaptation from the input's white to the display's D65: bradford, cat02, or none (the light as it is: a D60 or equal-energy white shows tinted).
    #[arg(long, value_enum, default_value_t = WhiteBalance::Bradford)]
    pub(crate) white_balance: WhiteBalance,
    /// cd/m² per unit of input. Default: the file's own (an EXR's whiteLuminance, 179 for Radiance .hdr); an EXR without one is taken as relative, 1.0 = 100 cd/m² (SDR reference white), and the run says so.
    #[arg(long, value_name = "CD/M2", allow_negative_numbers = true)]
    pub(crate) nits_per_unit: Option<f64>,
    /// Frames per second (default: the file's framesPerSecond attribute, else 24).
    #[arg(long, allow_negative_numbers = true)]
    pub(crate) fps: Option<f64>,
    /// EXR layer to read (part name, view or channel prefix; default: the first RGB layer).
    #[arg(long)]
    pub(crate) layer: Option<String>,
    /// Memory for the run, MB: a frame is refused from its header, before anything is allocated, when a run of frames like it would need more (the frames in flight, two more than --threads, each with its planes and file; each thread's frame's codes and PNG, its rows and acuity's pyramid; the formula is in the README). Default: half of the machine's memory.
    #[arg(long, value_name = "MB")]
    pub(crate) memory_limit: Option<u64>,
    /// An input's alpha: keep writes RGBA PNGs with straight alpha (the colour un-premultiplied); drop writes the premultiplied colour, as over black, in RGB.
    #[arg(long, value_enum, default_value_t = AlphaMode::Keep)]
    pub(crate) alpha: AlphaMode,
    /// File of frame numbers that start a new shot (one per line).
    #[arg(long, value_name = "FILE")]
    pub(crate) cuts: Option<PathBuf>,
    /// Do not detect hard cuts from the input.
    #[arg(long)]
    pub(crate) no_cut_detection: bool,
    /// At a cut: reset the eye to the new shot's steady state, or adapt through it.
    #[arg(long, value_enum, default_value_t = OnCut::Reset)]
    pub(crate) on_cut: OnCut,
    /// Start adapted to the first N frames pooled instead of the first frame.
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub(crate) preroll: usize,
    /// Treat missing frame numbers as elapsed time instead of an error.
    #[arg(long)]
    pub(crate) allow_gaps: bool,
    /// exact (the curve's formula per pixel, the yardstick), balanced (4096-entry table) or fast (1024 entries, bit-trick log).
    #[arg(long, value_enum, default_value_t = Quality::Balanced)]
    pub(crate) quality: Quality,
}

impl CommonArgs {
    /// The library's configuration from these options (validated by the library).
    pub(crate) fn config(&self) -> anyhow::Result<Config> {
        let cut_frames = match &self.cuts {
            Some(p) => read_cuts(p)?,
            None => Vec::new(),
        };
        let effects = if self.human {
            Effects::default()
        } else {
            Effects { glare: self.glare, scotopic: self.scotopic, acuity: self.acuity }
        };
        Ok(Config {
            read: ReadOptions {
                nits_per_unit: self.nits_per_unit,
                layer: self.layer.clone(),
                alpha: self.alpha,
                memory_limit_bytes: Some(
                    self.memory_limit.map_or_else(super::system::half_of_memory, |mb| mb << 20),
                ),
                run_memory: Default::default(),
                input_space: self.input_space,
                white_balance: self.white_balance,
            },
            fov_deg: self.fov.unwrap_or(40.0),
            fov_from_file: self.fov.is_none(),
            display: Display {
                ld_max_cd_m2: self.ld_max.unwrap_or(self.display.default_ld_max_cd_m2()),
                ld_range: self.ld_range.unwrap_or(self.display.default_ld_range()),
                space: self.display,
                gamut: self.gamut,
            },
            operator: self.operator,
            ceiling: self.ceiling,
            adaptation: AdaptationParams {
                model: self.adaptation,
                time_scale: self.time_scale,
                ev_up_per_s: self.ev_up,
                ev_down_per_s: self.ev_down,
                histogram_tau_s: self.histogram_tau,
                max_speed_ev_per_s: self.max_speed,
            },
            effects,
            cuts: Cuts { detect: !self.no_cut_detection, frames: cut_frames, on_cut: self.on_cut },
            fps: self.fps,
            preroll_frames: self.preroll,
            quality: self.quality,
        })
    }
}

/// The sample depth: the one asked for, else 8 bits, or 16 for an HDR display.
pub(crate) fn bit_depth(asked: Option<BitDepth>, display: DisplaySpace) -> BitDepth {
    asked.unwrap_or(if display.is_hdr() { BitDepth::Sixteen } else { BitDepth::Eight })
}

/// The `--cuts` file's frames; a file that cannot be read is named as the
/// `--cuts` file.
pub(crate) fn read_cuts(path: &std::path::Path) -> anyhow::Result<Vec<i64>> {
    eyetone::read_cut_list(path).map_err(|e| match e {
        eyetone::Error::Io { source, .. } => {
            anyhow::anyhow!(
                "the --cuts file {}: {source} (a list of frame numbers that start a shot)",
                path.display()
            )
        }
        e => e.into(),
    })
}
