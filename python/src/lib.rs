//! eyetone's Python module, `eyetone._eyetone`, over the library's façade.
//! The Python package (`python/eyetone/`) wraps it: docstrings, type stubs
//! and the report classes are there. Options arrive as keyword arguments
//! named as the command line's flags (`ld_max` for `--ld-max`) and take the
//! values the flags take; errors are Python exceptions, never a panic or an
//! exit. The GIL is released while frames are decoded, rendered and
//! encoded.

use clap::ValueEnum;
use eyetone::{
    AlphaMode, BitDepth, Ceiling, Compression, Config, Cuts, DisplaySpace, EffectMode, Effects,
    EncodeOptions, FrameRange, GamutMapping, InputSpace, MapJob, Mapper, MapperState, OnCut, Operator,
    Quality, ReadOptions, WhiteBalance,
};
use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyKeyboardInterrupt, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

create_exception!(_eyetone, EyetoneError, PyException, "Base class of eyetone's errors.");
create_exception!(
    _eyetone,
    InputError,
    EyetoneError,
    "A file or frame that cannot be read or written, or a sequence that is not one; the message names the file and frame."
);
create_exception!(
    _eyetone,
    OptionError,
    EyetoneError,
    "An option out of its range or options that do not fit together; `setting`, `valid` and `value` say which and why."
);
create_exception!(
    _eyetone,
    FlickerError,
    EyetoneError,
    "`check` found flicker over a limit; `frame` is the worst frame, `failures` the limits exceeded."
);

/// The keyword a library setting is given by (the flag without `--`).
fn keyword(setting: eyetone::Setting) -> &'static str {
    use eyetone::Setting as S;
    match setting {
        S::FovDeg => "fov",
        S::LdMaxCdM2 => "ld_max",
        S::LdRange => "ld_range",
        S::NitsPerUnit => "nits_per_unit",
        S::Fps => "fps",
        S::TimeScale => "time_scale",
        S::HistogramTauS => "histogram_tau",
        S::MaxSpeedEvPerS => "max_speed",
        S::EvUpPerS => "ev_up",
        S::EvDownPerS => "ev_down",
        _ => "an option",
    }
}

fn option_error(
    py: Python<'_>,
    message: String,
    setting: &str,
    valid: &str,
    value: Option<PyObject>,
) -> PyErr {
    let e = OptionError::new_err(message);
    let v = e.value(py);
    let _ = v.setattr("setting", setting);
    let _ = v.setattr("valid", valid);
    let _ = v.setattr("value", value.unwrap_or_else(|| py.None()));
    e
}

/// A library error as the Python exception a caller catches.
fn to_py(py: Python<'_>, e: eyetone::Error) -> PyErr {
    match e {
        eyetone::Error::InvalidOption(eyetone::OptionError::OutOfRange { setting, valid, value }) => {
            let name = keyword(setting);
            option_error(
                py,
                format!("{name} must be {valid}, got {value}"),
                name,
                valid,
                Some(value.into_pyobject(py).map(|v| v.into_any().unbind()).unwrap_or_else(|_| py.None())),
            )
        }
        e @ eyetone::Error::InvalidOption(_) => option_error(py, e.to_string(), "", "", None),
        eyetone::Error::Cancelled => PyKeyboardInterrupt::new_err(
            "interrupted: every frame written is whole; map again with resume=True to continue",
        ),
        eyetone::Error::CheckFailed(text) => FlickerError::new_err(text),
        e => InputError::new_err(e.to_string()),
    }
}

/// The per-frame settings: every keyword a [`PyMapper`] takes, and `map` too.
const SETTINGS: &[&str] = &[
    "operator",
    "ceiling",
    "adaptation",
    "time_scale",
    "ev_up",
    "ev_down",
    "histogram_tau",
    "max_speed",
    "glare",
    "scotopic",
    "acuity",
    "human",
    "fov",
    "display",
    "ld_max",
    "ld_range",
    "gamut",
    "input_space",
    "white_balance",
    "nits_per_unit",
    "alpha",
    "no_cut_detection",
    "on_cut",
    "quality",
    "bit_depth",
];

/// The keywords only a run over files takes (`map`'s besides [`SETTINGS`]).
const RUN_OPTIONS: &[&str] = &[
    "frames",
    "fps",
    "layer",
    "memory_limit",
    "cuts",
    "preroll",
    "allow_gaps",
    "png_compression",
    "report",
    "threads",
    "resume",
    "progress",
];

/// Keyword arguments read as the command line reads its flags.
struct Options<'py> {
    py: Python<'py>,
    given: Vec<(String, Bound<'py, PyAny>)>,
}

impl<'py> Options<'py> {
    fn of(py: Python<'py>, kwargs: Option<&Bound<'py, PyDict>>, lists: &[&[&str]]) -> PyResult<Options<'py>> {
        let allowed: Vec<&str> = lists.iter().flat_map(|l| l.iter().copied()).collect();
        let mut given = Vec::new();
        if let Some(d) = kwargs {
            for (k, v) in d.iter() {
                let k: String = k.extract()?;
                if !allowed.contains(&k.as_str()) {
                    return Err(PyTypeError::new_err(format!(
                        "unexpected keyword argument {k:?}; the options are: {}",
                        allowed.join(", ")
                    )));
                }
                if !v.is_none() {
                    given.push((k, v));
                }
            }
        }
        Ok(Options { py, given })
    }

    fn get(&self, name: &str) -> Option<&Bound<'py, PyAny>> {
        self.given.iter().find(|(k, _)| k == name).map(|(_, v)| v)
    }

    fn number(&self, name: &str) -> PyResult<Option<f64>> {
        self.get(name)
            .map(|v| {
                v.extract::<f64>().map_err(|_| {
                    option_error(
                        self.py,
                        format!("{name} must be a number, got {v}"),
                        name,
                        "a number",
                        Some(v.clone().unbind()),
                    )
                })
            })
            .transpose()
    }

    fn flag(&self, name: &str) -> PyResult<bool> {
        self.get(name).map_or(Ok(false), |v| v.is_truthy())
    }

    fn text(&self, name: &str) -> PyResult<Option<String>> {
        self.get(name).map(|v| v.str().map(|s| s.to_string())).transpose()
    }

    /// A value of the flag's value enum, by the name the flag takes.
    fn choice<T: ValueEnum>(&self, name: &str, default: T) -> PyResult<T> {
        let Some(v) = self.get(name) else { return Ok(default) };
        let text = v.str()?.to_string();
        T::from_str(&text, true).map_err(|_| {
            let names: Vec<String> = T::value_variants()
                .iter()
                .filter_map(|c| c.to_possible_value())
                .map(|p| p.get_name().to_string())
                .collect();
            let valid = names.join(", ");
            option_error(
                self.py,
                format!("{name} must be one of {valid}, got {text:?}"),
                name,
                &valid,
                Some(v.clone().unbind()),
            )
        })
    }

    /// The run's settings, as `CommonArgs::config` of the command line makes them.
    fn config(&self) -> PyResult<Config> {
        let py = self.py;
        let display: DisplaySpace = self.choice("display", DisplaySpace::Srgb)?;
        let effects = if self.flag("human")? {
            Effects::default()
        } else {
            Effects {
                glare: self.choice("glare", EffectMode::Auto)?,
                scotopic: self.choice("scotopic", EffectMode::Auto)?,
                acuity: self.choice("acuity", EffectMode::Auto)?,
            }
        };
        let input_space = match self.text("input_space")? {
            Some(t) => Some(t.parse::<InputSpace>().map_err(|e| {
                option_error(py, format!("input_space: {e}"), "input_space", "a colour space name", None)
            })?),
            None => None,
        };
        let cut_frames = match self.text("cuts")? {
            Some(p) => eyetone::read_cut_list(std::path::Path::new(&p)).map_err(|e| to_py(py, e))?,
            None => Vec::new(),
        };
        let memory_limit = self.number("memory_limit")?.map(|mb| (mb.max(0.0) as u64) << 20);
        let fov = self.number("fov")?;
        let preroll = self.number("preroll")?.unwrap_or(0.0);
        Ok(Config {
            read: ReadOptions {
                nits_per_unit: self.number("nits_per_unit")?,
                layer: self.text("layer")?,
                alpha: self.choice("alpha", AlphaMode::Keep)?,
                memory_limit_bytes: Some(memory_limit.unwrap_or_else(half_of_memory)),
                run_memory: Default::default(),
                input_space,
                white_balance: self.choice("white_balance", WhiteBalance::Bradford)?,
            },
            fov_deg: fov.unwrap_or(40.0),
            fov_from_file: fov.is_none(),
            display: eyetone::Display {
                ld_max_cd_m2: self.number("ld_max")?.unwrap_or(display.default_ld_max_cd_m2()),
                ld_range: self.number("ld_range")?.unwrap_or(display.default_ld_range()),
                space: display,
                gamut: self.choice("gamut", GamutMapping::Oklab)?,
            },
            operator: self.choice("operator", Operator::Ward97)?,
            ceiling: self.choice("ceiling", Ceiling::Human)?,
            adaptation: eyetone::AdaptationParams {
                model: self.choice("adaptation", eyetone::Adaptation::Pattanaik00)?,
                time_scale: self.number("time_scale")?.unwrap_or(1.0),
                ev_up_per_s: self.number("ev_up")?.unwrap_or(3.0),
                ev_down_per_s: self.number("ev_down")?.unwrap_or(1.0),
                histogram_tau_s: self.number("histogram_tau")?.unwrap_or(1.0),
                max_speed_ev_per_s: self.number("max_speed")?,
            },
            effects,
            cuts: Cuts {
                detect: !self.flag("no_cut_detection")?,
                frames: cut_frames,
                on_cut: self.choice("on_cut", OnCut::Reset)?,
            },
            fps: self.number("fps")?,
            preroll_frames: preroll.max(0.0) as usize,
            quality: self.choice("quality", Quality::Balanced)?,
        })
    }

    /// `bit_depth`: 8 or 16 (default: 8, or 16 for the HDR displays).
    fn bit_depth(&self, display: DisplaySpace) -> PyResult<BitDepth> {
        match self.get("bit_depth") {
            None => Ok(if display.is_hdr() { BitDepth::Sixteen } else { BitDepth::Eight }),
            Some(v) => match v.str()?.to_string().as_str() {
                "8" => Ok(BitDepth::Eight),
                "16" => Ok(BitDepth::Sixteen),
                t => Err(option_error(
                    self.py,
                    format!("bit_depth must be 8 or 16, got {t}"),
                    "bit_depth",
                    "8 or 16",
                    Some(v.clone().unbind()),
                )),
            },
        }
    }

    fn frames(&self) -> PyResult<Option<FrameRange>> {
        match self.get("frames") {
            None => Ok(None),
            Some(v) => {
                let text = match v.extract::<(i64, i64)>() {
                    Ok((a, b)) => format!("{a}-{b}"),
                    Err(_) => v.str()?.to_string(),
                };
                text.parse::<FrameRange>().map(Some).map_err(|e| {
                    option_error(
                        self.py,
                        format!("frames: {e}"),
                        "frames",
                        "A-B, A-, -B or A",
                        Some(v.clone().unbind()),
                    )
                })
            }
        }
    }
}

/// Half the machine's memory, as the command line's default limit.
fn half_of_memory() -> u64 {
    // SAFETY: sysconf takes no pointers and only reads a system value.
    #[allow(unsafe_code)]
    let (pages, size) = unsafe { (libc::sysconf(libc::_SC_PHYS_PAGES), libc::sysconf(libc::_SC_PAGESIZE)) };
    if pages > 0 && size > 0 {
        (pages as u64).saturating_mul(size as u64) / 2
    } else {
        8 << 30
    }
}

/// Set by SIGINT while a run holds the handler ([`SigintGuard`]).
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

extern "C" fn on_sigint(_: libc::c_int) {
    INTERRUPTED.store(true, Ordering::SeqCst);
}

/// SIGINT caught for the length of a run: Python's own handler only runs
/// on the main thread between bytecodes, which a run in Rust never
/// reaches; the run asks [`INTERRUPTED`] before each frame instead, and the
/// interruption becomes Python's `KeyboardInterrupt` when it returns.
struct SigintGuard {
    old: libc::sigaction,
}

impl SigintGuard {
    fn install() -> SigintGuard {
        INTERRUPTED.store(false, Ordering::SeqCst);
        // SAFETY: a zeroed sigaction is valid; the handler only stores to
        // an atomic, which is async-signal-safe; the old action is kept
        // to be put back.
        #[allow(unsafe_code)]
        unsafe {
            let mut new: libc::sigaction = std::mem::zeroed();
            new.sa_sigaction = on_sigint as *const () as usize;
            libc::sigemptyset(&mut new.sa_mask);
            let mut old: libc::sigaction = std::mem::zeroed();
            libc::sigaction(libc::SIGINT, &new, &mut old);
            SigintGuard { old }
        }
    }
}

impl Drop for SigintGuard {
    fn drop(&mut self) {
        // SAFETY: puts back the action `install` replaced.
        #[allow(unsafe_code)]
        unsafe {
            libc::sigaction(libc::SIGINT, &self.old, std::ptr::null_mut());
        }
    }
}

/// A run's progress: an optional line on stderr, and Ctrl-C, which the
/// run asks about before each frame it reads.
struct Progress {
    show: bool,
    total: AtomicUsize,
    done: AtomicUsize,
}

impl eyetone::Progress for Progress {
    fn begin(&self, frames: usize) {
        self.total.store(frames, Ordering::Relaxed);
    }
    fn frame_written(&self, _number: Option<i64>, _path: &std::path::Path) {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        if self.show {
            eprint!("\reyetone: {done}/{} frames", self.total.load(Ordering::Relaxed));
        }
    }
    fn cancelled(&self) -> bool {
        INTERRUPTED.load(Ordering::SeqCst)
    }
}

/// `eyetone map`: returns the report as JSON.
#[pyfunction]
#[pyo3(signature = (input, output, **options))]
fn map(
    py: Python<'_>,
    input: String,
    output: String,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<String> {
    let o = Options::of(py, options, &[SETTINGS, RUN_OPTIONS])?;
    let config = o.config()?;
    let encode = EncodeOptions {
        bit_depth: o.bit_depth(config.display.space)?,
        compression: o.choice("png_compression", Compression::Fast)?,
    };
    let threads = o.number("threads")?.map(|t| t.max(1.0) as usize);
    let job = MapJob {
        input,
        output,
        range: o.frames()?,
        allow_gaps: o.flag("allow_gaps")?,
        config,
        encode,
        threads,
        resume: o.flag("resume")?,
    };
    let report_path = o.text("report")?.map(PathBuf::from);
    let progress =
        Progress { show: o.flag("progress")?, total: AtomicUsize::new(0), done: AtomicUsize::new(0) };
    let ran = {
        let _sigint = SigintGuard::install();
        py.allow_threads(|| eyetone::map(&job, &progress))
    };
    if progress.show {
        eprintln!();
    }
    if INTERRUPTED.swap(false, Ordering::SeqCst) {
        return Err(to_py(py, eyetone::Error::Cancelled));
    }
    let report = ran.map_err(|e| to_py(py, e))?;
    if let Some(p) = report_path {
        eyetone::write_json(&p, &report).map_err(|e| to_py(py, e))?;
    }
    serde_json::to_string(&report).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// A frame's width, height, RGB planes and alpha plane.
type Planes = (usize, usize, [Vec<f32>; 3], Option<Vec<f32>>);

/// A float32 array of H×W×3 or ×4 as the frame's planes (and alpha),
/// read in place: only C-contiguous arrays are taken.
fn planes(py: Python<'_>, frame: &Bound<'_, PyAny>) -> PyResult<Planes> {
    let arr = frame.downcast::<PyArrayDyn<f32>>().map_err(|_| {
        let dtype =
            frame.getattr("dtype").map(|d| d.to_string()).unwrap_or_else(|_| frame.get_type().to_string());
        PyTypeError::new_err(format!("a frame must be a numpy float32 array of H x W x 3 or 4, got {dtype}"))
    })?;
    let shape = arr.shape().to_vec();
    if shape.len() != 3 || !(shape[2] == 3 || shape[2] == 4) || shape[0] == 0 || shape[1] == 0 {
        return Err(PyValueError::new_err(format!(
            "a frame must be H x W x 3 or H x W x 4, got shape {shape:?}"
        )));
    }
    if !arr.is_c_contiguous() {
        return Err(PyValueError::new_err(
            "a frame must be C-contiguous (numpy.ascontiguousarray(frame) makes one)",
        ));
    }
    let (h, w, c) = (shape[0], shape[1], shape[2]);
    let view = arr.readonly();
    let data = view.as_slice().map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(py.allow_threads(|| {
        let n = w * h;
        let mut rgb = [Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n)];
        let mut alpha = (c == 4).then(|| Vec::with_capacity(n));
        for px in data.chunks_exact(c) {
            rgb[0].push(px[0]);
            rgb[1].push(px[1]);
            rgb[2].push(px[2]);
            if let Some(a) = alpha.as_mut() {
                a.push(px[3]);
            }
        }
        (w, h, rgb, alpha)
    }))
}

/// Codes as a numpy array: uint8, or uint16 in native order, H×W×C.
fn codes_array(py: Python<'_>, codes: eyetone::Codes) -> PyResult<PyObject> {
    let shape = [codes.height, codes.width, codes.channels];
    Ok(match codes.bit_depth {
        BitDepth::Eight => PyArray1::from_vec(py, codes.data).reshape(shape)?.into_any().unbind(),
        BitDepth::Sixteen => {
            let v: Vec<u16> = codes.data.chunks_exact(2).map(|b| u16::from_be_bytes([b[0], b[1]])).collect();
            PyArray1::from_vec(py, v).reshape(shape)?.into_any().unbind()
        }
    })
}

/// Frames mapped one at a time (`eyetone.Mapper` wraps it).
#[pyclass(name = "_Mapper", module = "eyetone._eyetone")]
struct PyMapper {
    inner: Mapper,
}

#[pymethods]
impl PyMapper {
    #[new]
    #[pyo3(signature = (fps = 24.0, **options))]
    fn new(py: Python<'_>, fps: f64, options: Option<&Bound<'_, PyDict>>) -> PyResult<PyMapper> {
        let o = Options::of(py, options, &[SETTINGS])?;
        let config = o.config()?;
        let depth = o.bit_depth(config.display.space)?;
        let inner = Mapper::new(config, fps, depth).map_err(|e| to_py(py, e))?;
        Ok(PyMapper { inner })
    }

    /// Maps the next frame; returns the display codes and the frame's report as JSON.
    fn push(&mut self, py: Python<'_>, frame: &Bound<'_, PyAny>) -> PyResult<(PyObject, String)> {
        let (w, h, rgb, alpha) = planes(py, frame)?;
        let inner = &mut self.inner;
        let pushed = py.allow_threads(|| {
            let f = inner.frame(w, h, rgb, alpha);
            inner.push(&f).map(|(codes, report, _)| {
                let codes = match &f.alpha {
                    Some(a) => codes.with_alpha(a),
                    None => codes,
                };
                (codes, report)
            })
        });
        let (codes, report) = pushed.map_err(|e| to_py(py, e))?;
        let json = serde_json::to_string(&report).map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok((codes_array(py, codes)?, json))
    }

    /// Frames pushed so far.
    #[getter]
    fn pushed(&self) -> u64 {
        self.inner.pushed()
    }

    /// The state after the frames pushed so far, as JSON.
    fn state(&self) -> PyResult<String> {
        serde_json::to_string(&self.inner.state()).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// A mapper that continues from a state made by `state()`.
    #[staticmethod]
    fn resume(py: Python<'_>, state: &str) -> PyResult<PyMapper> {
        let s: MapperState = serde_json::from_str(state).map_err(|e| {
            option_error(py, format!("not a mapper state: {e}"), "state", "a Mapper.state()", None)
        })?;
        Ok(PyMapper { inner: Mapper::resume(s).map_err(|e| to_py(py, e))? })
    }
}

/// One frame file as float32 cd/m², H×W×3 (×4 with alpha), with what was
/// learnt reading it, as JSON.
#[pyfunction]
#[pyo3(signature = (path, nits_per_unit = None, layer = None, alpha = "keep", input_space = None, white_balance = "bradford"))]
fn read(
    py: Python<'_>,
    path: PathBuf,
    nits_per_unit: Option<f64>,
    layer: Option<String>,
    alpha: &str,
    input_space: Option<String>,
    white_balance: &str,
) -> PyResult<(PyObject, String)> {
    let bad = |name: &str, v: &str, valid: &str| {
        option_error(py, format!("{name} must be one of {valid}, got {v:?}"), name, valid, None)
    };
    let opts = ReadOptions {
        nits_per_unit,
        layer,
        alpha: AlphaMode::from_str(alpha, true).map_err(|_| bad("alpha", alpha, "keep, drop"))?,
        memory_limit_bytes: Some(half_of_memory()),
        run_memory: Default::default(),
        input_space: input_space
            .map(|s| {
                s.parse::<InputSpace>().map_err(|e| {
                    option_error(py, format!("input_space: {e}"), "input_space", "a colour space name", None)
                })
            })
            .transpose()?,
        white_balance: WhiteBalance::from_str(white_balance, true)
            .map_err(|_| bad("white_balance", white_balance, "bradford, cat02, none"))?,
    };
    let frame = py.allow_threads(|| eyetone::read_frame(&path, None, &opts)).map_err(|e| to_py(py, e))?;
    let c = if frame.alpha.is_some() { 4 } else { 3 };
    let n = frame.width * frame.height;
    let mut data = Vec::with_capacity(n * c);
    for i in 0..n {
        data.extend([frame.rgb[0][i], frame.rgb[1][i], frame.rgb[2][i]]);
        if let Some(a) = &frame.alpha {
            data.push(a[i]);
        }
    }
    let info = serde_json::json!({
        "width": frame.width,
        "height": frame.height,
        "calibration": frame.calibration,
        "file_nits_per_unit": frame.file_nits_per_unit,
        "fps": frame.fps,
        "bad_pixels": { "nan": frame.bad.nan, "inf": frame.bad.inf, "negative": frame.bad.negative },
        "alpha_ignored": frame.alpha_ignored,
    });
    let arr = PyArray1::from_vec(py, data).reshape([frame.height, frame.width, c])?.into_any().unbind();
    Ok((arr, info.to_string()))
}

/// `eyetone flicker`: the metrics as JSON.
#[pyfunction]
#[pyo3(signature = (output, input = None, report = None, fps = None, cuts = None, frames = None))]
fn flicker(
    py: Python<'_>,
    output: String,
    input: Option<String>,
    report: Option<String>,
    fps: Option<f64>,
    cuts: Option<Vec<i64>>,
    frames: Option<(i64, i64)>,
) -> PyResult<String> {
    let report: Option<eyetone::Report> = report
        .map(|r| serde_json::from_str(&r).map_err(|e| InputError::new_err(format!("the report: {e}"))))
        .transpose()?;
    let opts = eyetone::FlickerOptions {
        input,
        read: ReadOptions::default(),
        report,
        fps,
        cuts: cuts.unwrap_or_default(),
        frames: frames.map(|(first, last)| FrameRange { first, last }),
    };
    let r = py.allow_threads(|| eyetone::measure(&output, &opts)).map_err(|e| to_py(py, e))?;
    serde_json::to_string(&r).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// The limits `metrics` (JSON of `flicker`) exceeds, worst shot first: a
/// list of (text, frame).
#[pyfunction]
#[pyo3(signature = (metrics, max_gbf_hf = 0.5, max_gbf_jump = 1.0, max_reversals = 0.0, max_m4 = 1.0, max_m2 = 0.5))]
fn failures(
    metrics: &str,
    max_gbf_hf: f64,
    max_gbf_jump: f64,
    max_reversals: f64,
    max_m4: f64,
    max_m2: f64,
) -> PyResult<Vec<(String, Option<i64>)>> {
    let r: eyetone::FlickerReport = serde_json::from_str(metrics)
        .map_err(|e| PyValueError::new_err(format!("not flicker metrics: {e}")))?;
    let t = eyetone::Thresholds { max_gbf_hf, max_gbf_jump, max_reversals, max_m4, max_m2 };
    Ok(t.failures(&r.worst()).into_iter().map(|e| (e.text, e.frame)).collect())
}

/// The metrics as the command line's Markdown table.
#[pyfunction]
fn markdown_table(metrics: &str) -> PyResult<String> {
    let r: eyetone::FlickerReport = serde_json::from_str(metrics)
        .map_err(|e| PyValueError::new_err(format!("not flicker metrics: {e}")))?;
    Ok(r.markdown_table())
}

#[pymodule]
fn _eyetone(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("EyetoneError", py.get_type::<EyetoneError>())?;
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("OptionError", py.get_type::<OptionError>())?;
    m.add("FlickerError", py.get_type::<FlickerError>())?;
    m.add("OUTPUT_VERSION", eyetone::OUTPUT_VERSION)?;
    m.add("MAP_OPTIONS", [SETTINGS, RUN_OPTIONS].concat())?;
    m.add("MAPPER_OPTIONS", SETTINGS.to_vec())?;
    m.add_function(wrap_pyfunction!(map, m)?)?;
    m.add_function(wrap_pyfunction!(read, m)?)?;
    m.add_function(wrap_pyfunction!(flicker, m)?)?;
    m.add_function(wrap_pyfunction!(failures, m)?)?;
    m.add_function(wrap_pyfunction!(markdown_table, m)?)?;
    m.add_class::<PyMapper>()?;
    Ok(())
}
