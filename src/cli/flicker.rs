//! `eyetone flicker` and `eyetone check`: metrics of a written sequence.

use super::args::{CheckArgs, FlickerArgs, ReportArgs};
use anyhow::Context;
use eyetone::input::ReadOptions;
use eyetone::metrics::{self, check, FlickerReport};
use eyetone::pipeline;
use eyetone::report::Report;
use std::io::IsTerminal;

/// Measures, prints the table and notes, and writes `--json` and `--plot`.
pub(crate) fn flicker(a: &FlickerArgs) -> anyhow::Result<FlickerReport> {
    let run: Option<Report> = a.report.as_deref().map(pipeline::read_json).transpose()?;
    let opts = metrics::FlickerOptions {
        input: a.input.clone(),
        read: ReadOptions { nits_per_unit: a.nits_per_unit, ..Default::default() },
        report: run.clone(),
        fps: a.fps,
        cuts: a.cuts.as_deref().map(eyetone::config::read_cut_list).transpose()?.unwrap_or_default(),
    };
    let r = metrics::measure(&a.output, &opts)?;
    print!("{}", check::markdown_table(&r));
    for note in check::notes(&r) {
        eprintln!("note: {}", super::errors::note(note));
    }
    if let Some(p) = &a.json {
        pipeline::write_json(p, &r)?;
    }
    if let Some(p) = &a.plot {
        let title = p.file_stem().map_or_else(|| a.output.clone(), |s| s.to_string_lossy().into_owned());
        let svg = metrics::svg::flicker_plot(&r, &title);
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
    let opts = eyetone::html::PageOptions { page_path: page.to_path_buf(), title, ..Default::default() };
    let bar = (!quiet && std::io::stderr().is_terminal()).then(|| indicatif::ProgressBar::new(0));
    let html = eyetone::html::shot_page(output, r, run, &opts, &|done, total| {
        if let Some(b) = &bar {
            b.set_length(total as u64);
            b.set_position(done as u64);
        }
    })?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    eyetone::output::write_atomic(page, html.as_bytes(), None)?;
    Ok(())
}

/// `eyetone report`: the page of a `map --report` run.
pub(crate) fn report(a: &ReportArgs) -> anyhow::Result<()> {
    let run: Report = pipeline::read_json(&a.report)?;
    let first = run
        .frames
        .first()
        .ok_or_else(|| anyhow::anyhow!("{}: the report has no frames", a.report.display()))?;
    let folder = |p: &str| {
        std::path::Path::new(p).parent().map_or_else(|| ".".to_string(), |d| d.to_string_lossy().into_owned())
    };
    let output = folder(&first.output);
    let measure = |input: Option<String>| {
        let opts = metrics::FlickerOptions {
            input,
            read: ReadOptions {
                nits_per_unit: run.calibration.as_ref().map(|c| c.nits_per_unit),
                ..Default::default()
            },
            report: Some(run.clone()),
            fps: None,
            cuts: vec![],
        };
        metrics::measure(&output, &opts)
    };
    // The given input, else the report's input folder when it holds only
    // that sequence, else none (the report's levels still gate the metrics).
    let r = match &a.input {
        Some(i) => measure(Some(i.clone()))?,
        None => measure(Some(folder(&first.input))).or_else(|e| {
            eprintln!(
                "eyetone: note: the input folder cannot be measured ({e}): the metrics are gated on the report's levels, \
                 and M2 is over all pixels; give --input"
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

/// `flicker`, then exit 1 naming the worst frame of each limit exceeded.
pub(crate) fn check(c: &CheckArgs) -> anyhow::Result<()> {
    let r = flicker(&c.flicker)?;
    let limits = check::Thresholds {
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
