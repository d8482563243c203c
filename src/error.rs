//! Typed errors of the library. Every variant that concerns input names the
//! file and, where known, the frame number, so a message can be acted on.

use std::path::PathBuf;

/// Result alias for the library.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong in eyetone's library.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A frame file could not be decoded or is of a kind eyetone does not handle.
    #[error("{path}{}: {reason}", frame.suffix())]
    Decode {
        /// The file.
        path: PathBuf,
        /// Its frame number (`-` for a single file without a number).
        frame: FrameLabel,
        /// What was wrong, in words a user can act on.
        reason: String,
    },
    /// The input pattern matched nothing, or the sequence is not consistent.
    #[error(transparent)]
    Sequence(#[from] SequenceError),
    /// An option is out of its valid range, or the options do not fit together.
    #[error(transparent)]
    InvalidOption(#[from] OptionError),
    /// A run of frames like this one would take more than the memory limit
    /// ([`crate::input::ReadOptions::memory_limit_bytes`]).
    #[error("{path}{}: a run of {width} x {height} frames needs about {} ({frames_in_flight} frame(s) in flight on {threads} thread(s)), over the memory limit of {}", frame.suffix(), megabytes(*need_bytes), megabytes(*limit_bytes))]
    FrameTooLarge {
        /// The file.
        path: PathBuf,
        /// Its frame number.
        frame: FrameLabel,
        /// Width in pixels.
        width: usize,
        /// Height in pixels.
        height: usize,
        /// What the run would take at its peak, bytes ([`crate::input::run_bytes`]).
        need_bytes: u64,
        /// The limit, bytes.
        limit_bytes: u64,
        /// Frames the run holds at once.
        frames_in_flight: usize,
        /// Its worker threads.
        threads: usize,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// An output folder could not be made.
    #[error("{path}: cannot create the output folder: {source}{}", folder_hint(source))]
    CreateFolder {
        /// The folder.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// An output folder is there but files cannot be made in it.
    #[error("{path}: cannot write into the output folder: {source}")]
    FolderNotWritable {
        /// The folder.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// Another run holds the lock of these output frames.
    #[error("{}: another eyetone run (process {pid} on {host}, started {started}) is writing these frames; wait for it to end, or, if it is gone, remove its lock {}", output.display(), lock.display())]
    OutputLocked {
        /// The output pattern.
        output: PathBuf,
        /// The other run's lock file.
        lock: PathBuf,
        /// Its process id.
        pid: u32,
        /// Its machine.
        host: String,
        /// When it started, as text.
        started: String,
    },
    /// A statistics, state or report file is malformed or does not match.
    #[error("{path}: {reason}")]
    StateFile {
        /// The file.
        path: PathBuf,
        /// What was wrong.
        reason: String,
    },
    /// A `--resume` checkpoint that was made for another run.
    #[error("{}: this checkpoint was made for {differs}; remove it to start again", path.display())]
    StaleCheckpoint {
        /// The checkpoint.
        path: PathBuf,
        /// What the run it was made for had otherwise.
        differs: RunDifference,
    },
    /// A PNG could not be encoded or decoded.
    #[error("{path}{}: {reason}", frame.suffix())]
    Png {
        /// The file.
        path: PathBuf,
        /// Its frame number.
        frame: FrameLabel,
        /// What was wrong.
        reason: String,
    },
    /// A stage of the pipeline failed on a frame (a panic, caught: a bug).
    #[error("{path}{}: {stage} failed: {reason}", frame.suffix())]
    Stage {
        /// The frame's input file.
        path: PathBuf,
        /// Its frame number.
        frame: FrameLabel,
        /// `decode`, `statistics`, `plan`, `render`, `encode` or `write`.
        stage: &'static str,
        /// What happened.
        reason: String,
    },
    /// A line of a cut list (`--cuts`) is not a frame number.
    #[error("{path}:{line}: not a frame number: {text:?}")]
    CutList {
        /// The list.
        path: PathBuf,
        /// Its 1-based line number.
        line: usize,
        /// The line, without its comment.
        text: String,
    },
    /// A temporal-stability check failed (`eyetone check`).
    #[error("check failed: {0}")]
    CheckFailed(String),
    /// The run was cancelled.
    #[error("cancelled")]
    Cancelled,
}

impl Error {
    /// Wraps an I/O error with the path it concerns.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io { path: path.into(), source }
    }

    /// A decode error for `path` at frame `frame`.
    pub fn decode(path: impl Into<PathBuf>, frame: Option<i64>, reason: impl Into<String>) -> Self {
        Error::Decode { path: path.into(), frame: FrameLabel(frame), reason: reason.into() }
    }

    /// Whether the error is a usage error (exit code 2) rather than the
    /// user's input (exit code 1).
    pub fn is_usage(&self) -> bool {
        matches!(self, Error::InvalidOption(_))
    }
}

/// What a checkpoint's run had that this run has otherwise.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RunDifference {
    /// Another checkpoint format.
    #[error("format version {found} (this eyetone writes {expected})")]
    Version {
        /// The checkpoint's.
        found: u32,
        /// This eyetone's.
        expected: u32,
    },
    /// Frames written by an eyetone that writes other bytes.
    #[error("an eyetone whose output differs (output version {was}; this one writes {now})")]
    OutputVersion {
        /// The checkpoint's.
        was: u32,
        /// This eyetone's ([`crate::OUTPUT_VERSION`]).
        now: u32,
    },
    /// Another input.
    #[error("input {was:?}, not {now:?}")]
    Input {
        /// The checkpoint's.
        was: String,
        /// This run's.
        now: String,
    },
    /// Another output.
    #[error("output {was:?}, not {now:?}")]
    Output {
        /// The checkpoint's.
        was: String,
        /// This run's.
        now: String,
    },
    /// Other frames.
    #[error("{was} frames, not these {now}")]
    Frames {
        /// The checkpoint's count.
        was: usize,
        /// This run's.
        now: usize,
    },
    /// Other PNG options (bit depth or compression).
    #[error("other PNG options (bit depth or compression)")]
    Encoding,
    /// Other tone-mapping options, by their field names.
    #[error("other options ({})", .0.join(", "))]
    Options(Vec<String>),
}

/// A setting of [`crate::config::Config`] or of a run that an error can name. The
/// library names it by its field; a front end maps it to its own spelling
/// (the CLI's flags).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Setting {
    /// `Config::fov_deg`.
    FovDeg,
    /// `Display::ld_max_cd_m2`.
    LdMaxCdM2,
    /// `Display::ld_range`.
    LdRange,
    /// `ReadOptions::nits_per_unit`.
    NitsPerUnit,
    /// `Config::fps`.
    Fps,
    /// `adapt::Params::time_scale`.
    TimeScale,
    /// `adapt::Params::histogram_tau_s`.
    HistogramTauS,
    /// `adapt::Params::max_speed_ev_per_s`.
    MaxSpeedEvPerS,
    /// `adapt::Params::ev_up_per_s`.
    EvUpPerS,
    /// `adapt::Params::ev_down_per_s`.
    EvDownPerS,
}

impl Setting {
    /// The setting's field name.
    pub fn field(self) -> &'static str {
        match self {
            Setting::FovDeg => "fov_deg",
            Setting::LdMaxCdM2 => "ld_max_cd_m2",
            Setting::LdRange => "ld_range",
            Setting::NitsPerUnit => "nits_per_unit",
            Setting::Fps => "fps",
            Setting::TimeScale => "time_scale",
            Setting::HistogramTauS => "histogram_tau_s",
            Setting::MaxSpeedEvPerS => "max_speed_ev_per_s",
            Setting::EvUpPerS => "ev_up_per_s",
            Setting::EvDownPerS => "ev_down_per_s",
        }
    }
}

impl std::fmt::Display for Setting {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.field())
    }
}

/// Options that are out of range or do not fit together.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum OptionError {
    /// A setting outside its valid range.
    #[error("{setting} must be {valid}, got {value}")]
    OutOfRange {
        /// The setting.
        setting: Setting,
        /// The valid range, in words ("in (0, 180) degrees").
        valid: &'static str,
        /// The value given.
        value: f64,
    },
    /// A farm plan was given no statistics files.
    #[error("plan needs at least one statistics file")]
    NoStatistics,
    /// An output name without a frame number for a sequence of several frames.
    #[error("output {output:?} has no frame number but the input has {frames} frames; use e.g. out/frame.%04d.png")]
    OutputNotNumbered {
        /// The output as given.
        output: String,
        /// The input's frame count.
        frames: usize,
    },
    /// An output file that is one of the input's frames.
    #[error("output {} would overwrite an input frame", .0.display())]
    OutputIsInput(PathBuf),
    /// Frames mapped one at a time cannot use what needs the frames ahead.
    #[error(
        "shot pooling (adaptation shot) and a pre-roll need the whole shot up front; map its files instead"
    )]
    NeedsWholeShot,
    /// A saved mapper state of another format or output version.
    #[error("a mapper state of format {found}, output version {output_version}; this eyetone reads format 1 of output version {}", crate::OUTPUT_VERSION)]
    StateVersion {
        /// Its format version.
        found: u32,
        /// Its output version.
        output_version: u32,
    },
}

/// A sequence that cannot be read as one: nothing matched, frames twice or
/// missing, or two sequences that should match do not.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SequenceError {
    /// A frame pattern matched no file.
    #[error("{pattern}: no files match this pattern")]
    NoMatch {
        /// The pattern.
        pattern: String,
    },
    /// The input is neither a file, a folder nor a pattern.
    #[error("{input}: no such file or folder, and not a frame pattern (use %04d or ####)")]
    NotFound {
        /// The input as given.
        input: String,
    },
    /// A frame range left no frame.
    #[error("{input}: no frames inside the range {}{}", range_text(*first, *last), held.map_or(String::new(), |(a, b)| format!("; the sequence holds frames {a}-{b}")))]
    EmptyRange {
        /// The input.
        input: String,
        /// First frame of the range.
        first: i64,
        /// Last frame of the range.
        last: i64,
        /// The first and last frame the sequence holds, when numbered.
        held: Option<(i64, i64)>,
    },
    /// Two files carry one frame number.
    #[error("frame {frame} appears twice: {} and {}", first.display(), second.display())]
    Duplicate {
        /// The frame number.
        frame: i64,
        /// One file.
        first: PathBuf,
        /// The other.
        second: PathBuf,
    },
    /// Frame numbers skip, and gaps were not allowed.
    #[error("{input}: frame {first_missing} is missing ({missing} missing in all)")]
    Gap {
        /// The input.
        input: String,
        /// The first missing frame.
        first_missing: i64,
        /// How many are missing.
        missing: usize,
    },
    /// A folder holds no numbered frames.
    #[error("{}: folder holds no numbered {extensions} frames", dir.display())]
    EmptyFolder {
        /// The folder.
        dir: PathBuf,
        /// The extensions looked for, `/`-separated.
        extensions: String,
    },
    /// A folder holds more than one numbered sequence.
    #[error("{}: folder holds more than one sequence ({}); give a pattern instead", dir.display(), names.join(", "))]
    SeveralSequences {
        /// The folder.
        dir: PathBuf,
        /// The sequences, as `name.####.ext`.
        names: Vec<String>,
    },
    /// Two sequences that must be frame for frame are not.
    #[error("the input has {input} frames but the output {output}; give the same range")]
    LengthMismatch {
        /// Frames of the input.
        input: usize,
        /// Frames of the output.
        output: usize,
    },
    /// The PNGs in a folder are not the frames a report measured.
    #[error("{output}: the PNGs are not the frames that were measured")]
    NotTheMeasuredFrames {
        /// The output pattern.
        output: String,
    },
    /// A frame is in more than one statistics file.
    #[error("frame {frame} is in more than one statistics file")]
    StatisticsTwice {
        /// The frame.
        frame: i64,
    },
    /// Frames are missing from the statistics, and gaps were not allowed.
    #[error("frames {first}-{last} are missing from the statistics")]
    StatisticsGap {
        /// First missing frame.
        first: i64,
        /// Last missing frame.
        last: i64,
    },
    /// Fewer frames were written than the sequence has (a stage stopped early).
    #[error("only {written} of {total} frames were written")]
    Incomplete {
        /// Frames written.
        written: usize,
        /// Frames in the sequence.
        total: usize,
    },
}

/// What a failure to make a folder usually means.
fn folder_hint(e: &std::io::Error) -> &'static str {
    match e.kind() {
        std::io::ErrorKind::AlreadyExists | std::io::ErrorKind::NotADirectory => {
            " (a file of that name, or of a folder above it, is in the way: give another output)"
        }
        std::io::ErrorKind::PermissionDenied => " (the folder above it is not writable: give another output)",
        _ => "",
    }
}

/// A size in MB, as a user reads it: `1506 MB`, `0.13 MB`.
pub fn megabytes(bytes: u64) -> String {
    let mb = bytes as f64 / (1u64 << 20) as f64;
    if mb >= 10.0 {
        format!("{mb:.0} MB")
    } else {
        format!("{} MB", format!("{mb:.2}").trim_end_matches('0').trim_end_matches('.'))
    }
}

/// A frame range as the user writes it: `10-40`, `10-`, `-40`.
fn range_text(first: i64, last: i64) -> String {
    let end = |n: i64, open: i64| if n == open { String::new() } else { n.to_string() };
    format!("{}-{}", end(first, i64::MIN), end(last, i64::MAX))
}

/// The message of a caught panic (`catch_unwind`'s payload), or `fallback`.
pub(crate) fn panic_message(panic: &(dyn std::any::Any + Send), fallback: &str) -> String {
    panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| fallback.into())
}

/// A frame number for messages; `-` when the file carries none.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameLabel(pub Option<i64>);

impl FrameLabel {
    /// `: frame N` after a file's name in a message; nothing for a file
    /// without a number (a single file).
    pub fn suffix(self) -> String {
        self.0.map_or_else(String::new, |n| format!(": frame {n}"))
    }
}

impl std::fmt::Display for FrameLabel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0 {
            Some(n) => write!(f, "{n}"),
            None => write!(f, "-"),
        }
    }
}
