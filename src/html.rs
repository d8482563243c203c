//! The shot page: one self-contained HTML file to look at a run before
//! reading it. Inline SVG and CSS, thumbnails embedded as data URIs, no
//! script and nothing fetched. It holds the run's settings, a per-shot table
//! of the flicker metrics marked pass or fail against `check`'s thresholds,
//! time plots on one time axis (input level and the eye's adaptation; output
//! mean L*; which effects ran, with cuts and fallbacks), a filmstrip (evenly
//! spaced frames plus each metric's worst) and, when a check fails, the
//! worst frame beside the one before it, large.
//!
//! Bounded for long shots: plot points are thinned to what the plot's
//! pixels can show, and the filmstrip is capped, so a 10,000-frame page is a
//! few MB (docs/bench.md).

use crate::error::{Error, FrameLabel, Result, SequenceError};
use crate::input::Sequence;
use crate::metrics::check::Thresholds;
use crate::metrics::svg::{panels, time_panels};
use crate::metrics::{FlickerReport, ShotMetrics};
use crate::report::Report;
use base64::Engine as _;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What the page shows and how big it gets.
#[derive(Debug, Clone)]
pub struct PageOptions {
    /// `check`'s limits, for the pass/fail marks.
    pub thresholds: Thresholds,
    /// Evenly spaced thumbnails in the filmstrip (each metric's worst frame
    /// is added to them).
    pub filmstrip: usize,
    /// Thumbnail width, pixels.
    pub thumb_width: usize,
    /// Width of the large pair shown for a failed check, pixels.
    pub large_width: usize,
    /// Where the page will be written: links to the PNGs are made relative
    /// to its folder.
    pub page_path: PathBuf,
    /// The page's title.
    pub title: String,
}

impl Default for PageOptions {
    fn default() -> Self {
        PageOptions {
            thresholds: Thresholds::default(),
            filmstrip: 12,
            thumb_width: 192,
            large_width: 1100,
            page_path: PathBuf::from("report.html"),
            title: "eyetone shot".into(),
        }
    }
}

/// Most points a plot series keeps, about (the plot is 820 px wide).
const MAX_POINTS: usize = 1600;

const STYLE: &str = "body{font-family:sans-serif;margin:24px;color:#222;max-width:1100px}\
table{border-collapse:collapse;margin:8px 0 20px}td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}\
th{background:#f3f3f3}td.key{text-align:left}.pass{color:#17702a}.fail{color:#b00020;font-weight:bold}\
.filmstrip{display:flex;flex-wrap:wrap;gap:8px}figure{margin:0;font-size:12px}figure img{display:block;border:1px solid #999}\
.worst figcaption{color:#b00020}.pair figure{margin:0 0 12px}.pair img{width:100%;height:auto;image-rendering:pixelated}.note{color:#666}\
td.unmeasured{color:#666;font-style:italic}dl.legend{font-size:13px;margin:0 0 20px}dl.legend dt{font-weight:bold;margin-top:6px}\
dl.legend dd{margin:0 0 0 16px}details.settings summary{cursor:pointer;font-size:1.3em;font-weight:bold;margin:16px 0 8px}";

/// Each metric's name, what it is, its unit and `check`'s limit, in table
/// order (the page's legend and its column tooltips).
fn metric_legend(t: &Thresholds) -> [(&'static str, String); 5] {
    [
        ("GBF_hf", format!("global brightness flicker: the RMS of the frame's mean L* around its local quadratic trend over ±0.25 s, over stretches whose input is static. L*; check's limit {}.", t.max_gbf_hf)),
        ("GBF_jump", format!("the largest step of the mean L* on static input that a smooth change does not explain (a step that turns back counts its size). L*; limit {}.", t.max_gbf_jump)),
        ("M2 p95", format!("per-pixel flicker: over the pixels whose input held still (and lie two foveal cells or more from any change), the 95th percentile of each pixel's RMS non-smooth L* step. L*; limit {}.", t.max_m2)),
        ("M3 reversals", format!("the fraction of frames whose output brightness moves against a brightening or darkening input. A fraction of frames; limit {}.", t.max_reversals)),
        ("M4 (JND)", format!("the largest step of the tone curve that undoes the step before, at the luminances present, in display just-noticeable differences (needs the run's report). JND; limit {}.", t.max_m4)),
    ]
}

/// Builds the page for the written PNGs `output` (pattern, folder or file)
/// measured as `metrics`, with the run's report when there is one.
/// `progress(done, total)` is called as thumbnails are made.
pub fn shot_page(
    output: &str,
    metrics: &FlickerReport,
    run: Option<&Report>,
    opts: &PageOptions,
    progress: &dyn Fn(usize, usize),
) -> Result<String> {
    let seq = Sequence::discover_with(output, &["png"])?;
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>{t}</title><style>{STYLE}</style></head><body><h1>{t}</h1>",
        t = escape(&opts.title)
    );
    shots_table(&mut h, metrics, &opts.thresholds);
    h.push_str("<h2>Through time</h2><div class=\"plots\">");
    h.push_str(&plots(metrics, run));
    h.push_str("</div>");
    let picks = filmstrip_frames(metrics, opts.filmstrip);
    let failed = worst_failure(metrics, &opts.thresholds);
    let total = picks.len() + if failed.is_some() { 2 } else { 0 };
    h.push_str("<h2>Filmstrip</h2><div class=\"filmstrip\">");
    for (k, (i, why)) in picks.iter().enumerate() {
        let path = &seq.frames.get(*i).ok_or_else(|| frames_mismatch(output))?.path;
        figure(&mut h, path, seq.frames[*i].number, why, opts.thumb_width, &opts.page_path)?;
        progress(k + 1, total);
    }
    h.push_str("</div>");
    if let Some((i, what)) = failed {
        let _ = write!(h, "<h2 class=\"fail\">Check failed: {}</h2><div class=\"pair\">", escape(&what));
        for (k, j) in [i.saturating_sub(1), i].into_iter().enumerate() {
            let f = seq.frames.get(j).ok_or_else(|| frames_mismatch(output))?;
            let label = if k == 0 { "the frame before" } else { "the worst frame" };
            figure(&mut h, &f.path, f.number, label, opts.large_width, &opts.page_path)?;
            progress(picks.len() + k + 1, total);
        }
        h.push_str("</div>");
    }
    settings(&mut h, output, metrics, run);
    h.push_str("</body></html>\n");
    Ok(h)
}

fn frames_mismatch(output: &str) -> Error {
    SequenceError::NotTheMeasuredFrames { output: output.into() }.into()
}

/// The run's settings, collapsed, each once.
fn settings(h: &mut String, output: &str, metrics: &FlickerReport, run: Option<&Report>) {
    h.push_str("<details class=\"settings\"><summary>Settings</summary><table class=\"settings\">");
    let mut row = |k: &str, v: String| {
        let _ =
            write!(h, "<tr><td class=\"key\">{}</td><td class=\"key\">{}</td></tr>", escape(k), escape(&v));
    };
    row("output", output.to_string());
    row("frames", metrics.frames.len().to_string());
    row("fps", format!("{}", metrics.fps));
    row("gated on the input's level", metrics.gated.to_string());
    if let Some(r) = run {
        row("eyetone", r.eyetone.clone());
        if let Some(c) = &r.calibration {
            row("calibration", format!("{} cd/m² per unit ({:?})", c.nits_per_unit, c.source));
        }
        if let Some(c) = r.frames.iter().find_map(|f| f.colour.as_ref()) {
            let d = &r.config.display;
            row(
                "input space",
                format!("{} ({:?}), white balance {}", c.input_space, c.input_source, c.white_balance.name()),
            );
            let moved = r
                .frames
                .iter()
                .filter_map(|f| f.colour.as_ref())
                .map(|c| c.gamut_mapped_fraction)
                .fold(0.0, f64::max);
            row("display", format!("{} ({} cd/m², range {})", d.space, d.ld_max_cd_m2, d.ld_range));
            row(
                "gamut mapping",
                format!("{}, at most {:.1} % of a frame's pixels moved", d.gamut.name(), 100.0 * moved),
            );
        }
        if let Some(v) = &r.view {
            let from = v.file_view.as_ref().map_or(String::new(), |t| format!(", the file's view {t}"));
            row("field of view", format!("{:.1}° ({:?}{from})", v.fov_deg, v.source));
        }
        if let Ok(mut config) = serde_json::to_value(&r.config) {
            // Shown above as used: the fps the run took, the view it took.
            if let Some(m) = config.as_object_mut() {
                for shown in ["fps", "fov_deg", "fov_from_file"] {
                    m.remove(shown);
                }
            }
            setting_rows(&mut row, "", &config);
        }
    }
    h.push_str("</table></details>");
}

/// The run's options a row each, nested ones by their dotted path
/// (`adaptation.model`), as words: no JSON quotes, `–` for none.
fn setting_rows(row: &mut impl FnMut(&str, String), path: &str, v: &serde_json::Value) {
    use serde_json::Value;
    match v {
        Value::Object(m) => {
            for (k, v) in m {
                let key = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
                setting_rows(row, &key, v);
            }
        }
        _ => row(path, setting_words(v)),
    }
}

/// One option's value in words (see [`setting_rows`]).
fn setting_words(v: &serde_json::Value) -> String {
    use serde_json::Value;
    match v {
        Value::Null => "–".into(),
        Value::String(s) => s.clone(),
        Value::Array(a) if a.is_empty() => "–".into(),
        Value::Array(a) => a.iter().map(setting_words).collect::<Vec<_>>().join(", "),
        other => other.to_string(),
    }
}

fn shots_table(h: &mut String, metrics: &FlickerReport, t: &Thresholds) {
    let legend = metric_legend(t);
    h.push_str("<h2>Flicker per shot</h2><table class=\"shots\"><tr><th>shot</th><th>frames</th>");
    for (name, what) in &legend {
        let _ = write!(h, "<th title=\"{}\">{name}</th>", escape(what));
    }
    h.push_str("</tr>");
    for (k, s) in metrics.shots.iter().enumerate() {
        let _ = write!(
            h,
            "<tr class=\"shot\"><td>{}</td><td>{}–{}</td>",
            k + 1,
            FrameLabel(s.first),
            FrameLabel(s.last)
        );
        for verdict in verdicts(s, t) {
            let _ = match verdict {
                Verdict::Measured(value, true) => write!(h, "<td class=\"pass\">{value} ✓</td>"),
                Verdict::Measured(value, false) => write!(h, "<td class=\"fail\">{value} ✗</td>"),
                Verdict::NotMeasured((short, why)) => write!(
                    h,
                    "<td class=\"unmeasured\" title=\"{}\">not measured: {}</td>",
                    escape(why),
                    escape(short)
                ),
            };
        }
        h.push_str("</tr>");
    }
    h.push_str("</table><dl class=\"legend\">");
    for (name, what) in &legend {
        let _ = write!(h, "<dt>{name}</dt><dd>{}</dd>", escape(what));
    }
    h.push_str("</dl>");
}

/// A metric of a shot: its value and whether it is within its limit, or
/// why it could not be measured.
enum Verdict {
    Measured(String, bool),
    /// Why, in a few words and in full.
    NotMeasured((&'static str, &'static str)),
}

/// Each metric of `s` in table order.
fn verdicts(s: &ShotMetrics, t: &Thresholds) -> [Verdict; 5] {
    let one_frame = s.first.is_some() && s.first == s.last;
    let value = |v: f64, limit: f64| {
        if one_frame {
            Verdict::NotMeasured(("a shot of one frame", "a shot of one frame has no change to measure"))
        } else {
            Verdict::Measured(format!("{v:.3}"), v <= limit)
        }
    };
    let m2 = match s.m2 {
        Some(m) => value(m, t.max_m2),
        None if one_frame => value(0.0, 0.0),
        None => Verdict::NotMeasured((
            "no pixel held still",
            "no pixel held still through the shot (render noise, a pan, a light change everywhere)",
        )),
    };
    let m4 = match s.m4 {
        Some(m) => value(m, t.max_m4),
        None => Verdict::NotMeasured(("no tone curves", "no tone curves: it needs the run's report")),
    };
    [value(s.gbf_hf, t.max_gbf_hf), value(s.gbf_jump, t.max_gbf_jump), m2, value(s.m3, t.max_reversals), m4]
}

/// The time plots ([`time_panels`]), thinned to about [`MAX_POINTS`] a series.
fn plots(m: &FlickerReport, run: Option<&Report>) -> String {
    let (list, cuts) = time_panels(m, run, (2 * m.frames.len()).div_ceil(MAX_POINTS).max(1));
    // Inline SVG in HTML needs no namespace: the page names no URL at all.
    panels("", "time (s)", &list, &cuts).replace(" xmlns=\"http://www.w3.org/2000/svg\"", "")
}

/// Frame indices for the filmstrip: `n` evenly spaced, then each metric's
/// worst frame (labelled), without repeats.
fn filmstrip_frames(m: &FlickerReport, n: usize) -> Vec<(usize, String)> {
    let len = m.frames.len();
    let mut picks: Vec<(usize, String)> = Vec::new();
    let mut add = |i: usize, why: String| {
        if i < len && !picks.iter().any(|(j, _)| *j == i) {
            picks.push((i, why));
        }
    };
    // Every frame of a shot shorter than the strip.
    let n = n.min(len);
    for k in 0..n {
        let i = if n > 1 { k * (len - 1) / (n - 1) } else { 0 };
        add(i, String::new());
    }
    let index_of = |frame: Option<i64>| m.frames.iter().position(|f| f.frame == frame && frame.is_some());
    let w = m.worst();
    // A worst frame worth a look: a tenth of a JND or more (a smaller one
    // is render noise, once the run's curve has explained its eye).
    const WORTH_LSTAR: f64 = 0.05;
    for (frame, name) in [
        (w.gbf_jump_frame.filter(|_| w.gbf_jump >= WORTH_LSTAR), "worst GBF_jump"),
        (w.m4_frame.filter(|_| w.m4.is_some_and(|v| v > 0.0)), "worst M4"),
        (w.m3_frames.first().copied(), "first reversal (M3)"),
    ] {
        if let Some(i) = index_of(frame) {
            add(i, name.into());
        }
    }
    picks
}

/// The frame to show for the first limit exceeded, with what was exceeded:
/// the metric's worst frame, or for a metric without one (GBF_hf, M2) the
/// first frame whose mean L* stepped most from the one before.
fn worst_failure(m: &FlickerReport, t: &Thresholds) -> Option<(usize, String)> {
    let first = t.failures(&m.worst()).into_iter().next()?;
    let by_frame = first.frame.and_then(|n| m.frames.iter().position(|f| f.frame == Some(n)));
    let i = by_frame.unwrap_or_else(|| {
        let step = |i: usize| (m.frames[i].mean_lstar - m.frames[i - 1].mean_lstar).abs();
        // The first of equal steps: a one-frame spike is its own frame.
        (1..m.frames.len()).rev().max_by(|&a, &b| step(a).total_cmp(&step(b))).unwrap_or(0)
    });
    Some((i, first.text))
}

/// A thumbnail `width` pixels wide, linked to its PNG.
fn figure(
    h: &mut String,
    png: &Path,
    number: Option<i64>,
    why: &str,
    width: usize,
    page: &Path,
) -> Result<()> {
    let thumb = thumbnail(png, number, width)?;
    let class = if why.is_empty() { "thumb" } else { "thumb worst" };
    let caption = if why.is_empty() {
        format!("frame {}", FrameLabel(number))
    } else {
        format!("frame {} — {why}", FrameLabel(number))
    };
    let _ = write!(
        h,
        "<figure class=\"{class}\"><a href=\"{}\"><img alt=\"frame {}\" src=\"data:image/png;base64,{}\"></a><figcaption>{}</figcaption></figure>",
        escape(&relative_to(png, page)),
        FrameLabel(number),
        base64::engine::general_purpose::STANDARD.encode(&thumb),
        escape(&caption)
    );
    Ok(())
}

/// `png` box-filtered down to `width` pixels wide (never up), as an 8-bit
/// RGB PNG.
pub fn thumbnail(png: &Path, number: Option<i64>, width: usize) -> Result<Vec<u8>> {
    let err = |reason: String| Error::Png { path: png.to_path_buf(), frame: FrameLabel(number), reason };
    let file = std::fs::File::open(png).map_err(|e| Error::io(png, e))?;
    let mut dec = png::Decoder::new(std::io::BufReader::new(file));
    dec.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = dec.read_info().map_err(|e| err(e.to_string()))?;
    let mut buf = vec![0; reader.output_buffer_size()];
    let colour = crate::colour::display::PngColour::of_png(reader.info());
    let info = reader.next_frame(&mut buf).map_err(|e| err(e.to_string()))?;
    let (w, h, ch) = (info.width as usize, info.height as usize, info.color_type.samples());
    let k = w.div_ceil(width.max(1)).max(1);
    let (tw, th) = (w.div_ceil(k), h.div_ceil(k));
    let mut out = vec![0u8; tw * th * 3];
    for ty in 0..th {
        for tx in 0..tw {
            let (mut sum, mut n) = ([0u32; 3], 0u32);
            for y in ty * k..((ty + 1) * k).min(h) {
                for x in tx * k..((tx + 1) * k).min(w) {
                    let p = &buf[(y * w + x) * ch..];
                    for (c, s) in sum.iter_mut().enumerate() {
                        *s += p[if ch < 3 { 0 } else { c }] as u32;
                    }
                    n += 1;
                }
            }
            for c in 0..3 {
                out[(ty * tw + tx) * 3 + c] = ((sum[c] + n / 2) / n.max(1)) as u8;
            }
        }
    }
    let codes = crate::quantise::Codes {
        width: tw,
        height: th,
        bit_depth: crate::quantise::BitDepth::Eight,
        data: out,
        channels: 3,
        colour,
        gamut_mapped_px: 0,
    };
    crate::output::encode_codes(&codes, crate::output::Compression::Balanced).map_err(err)
}

/// `path` relative to the folder of `page` when it lies inside it, else as given.
fn relative_to(path: &Path, page: &Path) -> String {
    let abs = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    let dir = page.parent().filter(|d| !d.as_os_str().is_empty()).map_or_else(|| abs(Path::new(".")), abs);
    let target = abs(path);
    match target.strip_prefix(&dir) {
        Ok(rel) => rel.to_string_lossy().into_owned(),
        Err(_) => target.to_string_lossy().into_owned(),
    }
}

/// Escapes text for HTML.
fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escape_leaves_no_markup() {
        assert_eq!(escape("<a href=\"x\">&</a>"), "&lt;a href=&quot;x&quot;&gt;&amp;&lt;/a&gt;");
    }
}
