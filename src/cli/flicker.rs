//! `eyetone flicker` and `eyetone check`: metrics of a written sequence.

use super::args::{CheckArgs, FlickerArgs, ReportArgs};
use anyhow::Context;
use eyetone::{FlickerReport, ReadOptions, Report};

use std::io::IsTerminal;
use std::path::Path;

/// Measures, prints the table and notes, and writes `--json` and `--plot`.
pub(crate) fn flicker(a: &FlickerArgs) -> anyhow::Result<FlickerReport> {
    let run: Option<Report> = a.report.as_deref().map(eyetone::read_json).transpose()?;
    let opts = eyetone::FlickerOptions {
        input: a.input.clone(),
        read: ReadOptions { nits_per_unit: a.nits_per_unit, ..Default::default() },
        report: run.clone(),
        fps: a.fps,
        cuts: a.cuts.as_deref().map(super::args::read_cuts).transpose()?.unwrap_or_default(),
        frames: None,
    };
    let r = eyetone::measure(&a.output, &opts)?;
    print!("{}", r.markdown_table());
    for note in r.notes() {
        eprintln!("note: {}", super::errors::note(note));
    }
    if let Some(p) = &a.json {
        eyetone::write_json(p, &r)?;
    }
    if let Some(p) = &a.plot {
        let title = p.file_stem().map_or_else(|| a.output.clone(), |s| s.to_string_lossy().into_owned());
        let svg = r.svg_plot(&title);
        std::fs::write(p, svg).with_context(|| format!("cannot write {}", p.display()))?;
    }
    if let Some(p) = &a.html {
        write_page(&a.output, &r, run.as_ref(), p, false)?;
    }
    Ok(r)
}

/// Writes the shot page of `output` to `page`, with a progress bar for the
/// thumbnails on a terminal.
pub(crate) fn write_page(
    output: &str,
    r: &FlickerReport,
    run: Option<&Report>,
    page: &std::path::Path,
    quiet: bool,
) -> anyhow::Result<()> {
    let title = page.file_stem().map_or_else(|| output.to_string(), |s| s.to_string_lossy().into_owned());
    let opts = eyetone::PageOptions { page_path: page.to_path_buf(), title, ..Default::default() };
    let bar = (!quiet && std::io::stderr().is_terminal()).then(|| indicatif::ProgressBar::new(0));
    let html = eyetone::shot_page(output, r, run, &opts, &|done, total| {
        if let Some(b) = &bar {
            b.set_length(total as u64);
            b.set_position(done as u64);
        }
    })?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    eyetone::write_atomic(page, html.as_bytes(), None)?;
    Ok(())
}

/// `eyetone report`: the page of a `map --report` run, or of a farm's
/// `render --report` chunks. The report's paths are absolute; older
/// reports' relative paths are found from the current folder, else from the
/// report's.
pub(crate) fn report(a: &ReportArgs) -> anyhow::Result<()> {
    let mut parts = Vec::new();
    for p in &a.reports {
        parts.push((p.display().to_string(), read_run_report(p)?));
    }
    let json_dir = a.reports[0].parent().map(Path::to_path_buf).unwrap_or_default();
    let run = Report::merged(parts).map_err(|e| anyhow::anyhow!(e))?;
    let (first, last) = match (run.frames.first(), run.frames.last()) {
        (Some(f), Some(l)) => (f, l),
        _ => anyhow::bail!("{}: the report has no frames", a.reports[0].display()),
    };
    let frames = match (first.frame, last.frame) {
        (Some(first), Some(last)) => Some(eyetone::FrameRange { first, last }),
        _ => None,
    };
    // Reports from before the run's patterns were kept: the folders.
    let folder =
        |p: &str| Path::new(p).parent().map_or_else(|| ".".into(), |d| d.to_string_lossy().into_owned());
    let output = if run.output.is_empty() { folder(&first.output) } else { run.output.clone() };
    let output = found(&output, &json_dir);
    let measure = |input: Option<String>| {
        let opts = eyetone::FlickerOptions {
            input,
            read: ReadOptions {
                nits_per_unit: run.calibration.as_ref().map(|c| c.nits_per_unit),
                ..Default::default()
            },
            report: Some(run.clone()),
            fps: None,
            cuts: vec![],
            frames,
        };
        eyetone::measure(&output, &opts)
    };
    let input = match &a.input {
        Some(i) => i.clone(),
        None if run.input.is_empty() => found(&folder(&first.input), &json_dir),
        None => found(&run.input, &json_dir),
    };
    let r = match &a.input {
        Some(_) => measure(Some(input))?,
        None => measure(Some(input.clone())).or_else(|e| {
            eprintln!(
                "eyetone: note: the run's input {input} cannot be measured ({e}): the metrics are gated on the \
                 report's levels, and M2 is over all pixels; give --input"
            );
            measure(None)
        })?,
    };
    write_page(&output, &r, Some(&run), &a.output, a.quiet)?;
    if !a.quiet {
        eprintln!("wrote {}", a.output.display());
    }
    Ok(())
}

/// A report written by `map --report` or `render --report`; a farm's state
/// or statistics file is named as what it is.
fn read_run_report(path: &Path) -> anyhow::Result<Report> {
    let v: serde_json::Value = eyetone::read_json(path)?;
    if v.get("made_from").is_some()
        || v.get("width").is_some() && v.get("config").is_some() && v.get("fps").is_none()
    {
        anyhow::bail!(
            "{}: this is a farm's state or statistics file, not a run's report; give the reports of \
             `eyetone render --report FILE` (one per chunk)",
            path.display()
        );
    }
    serde_json::from_value(v)
        .with_context(|| format!("{}: not a report of map --report or render --report", path.display()))
}

/// `path` as given when it (or, for a pattern, its folder) is there from
/// the current folder, else relative to `dir` (the report's folder).
fn found(path: &str, dir: &Path) -> String {
    let p = Path::new(path);
    let here = |p: &Path| p.exists() || p.parent().is_some_and(|d| !d.as_os_str().is_empty() && d.is_dir());
    if p.is_absolute() || here(p) || !here(&dir.join(p)) {
        path.to_string()
    } else {
        dir.join(p).to_string_lossy().into_owned()
    }
}

/// `flicker`, then exit 1 naming the worst frame of each limit exceeded.
pub(crate) fn check(c: &CheckArgs) -> anyhow::Result<()> {
    let r = flicker(&c.flicker)?;
    let limits = eyetone::Thresholds {
        max_gbf_hf: c.max_gbf_hf,
        max_gbf_jump: c.max_gbf_jump,
        max_reversals: c.max_reversals,
        max_m4: c.max_m4,
        max_m2: c.max_m2,
    };
    let failed: Vec<String> = limits.failures(&r.worst()).into_iter().map(|e| e.text).collect();
    if failed.is_empty() {
        eprintln!("check passed: {}", c.flicker.output);
        Ok(())
    } else {
        Err(eyetone::Error::CheckFailed(format!("{}: {}", c.flicker.output, failed.join("; "))).into())
    }
}
