//! `eyetone flicker` and `eyetone check`: metrics of a written sequence.

use super::args::{CheckArgs, FlickerArgs};
use anyhow::Context;
use eyetone::input::ReadOptions;
use eyetone::metrics::{self, check, FlickerReport};
use eyetone::pipeline;

/// Measures, prints the table and notes, and writes `--json` and `--plot`.
pub(crate) fn flicker(a: &FlickerArgs) -> anyhow::Result<FlickerReport> {
    let opts = metrics::FlickerOptions {
        input: a.input.clone(),
        read: ReadOptions { nits_per_unit: a.nits_per_unit, ..Default::default() },
        report: a.report.as_deref().map(pipeline::read_json).transpose()?,
        fps: a.fps,
        cuts: a.cuts.as_deref().map(eyetone::config::read_cut_list).transpose()?.unwrap_or_default(),
    };
    let r = metrics::measure(&a.output, &opts)?;
    print!("{}", check::markdown_table(&r));
    for note in check::notes(&r) {
        eprintln!("note: {note}");
    }
    if let Some(p) = &a.json {
        pipeline::write_json(p, &r)?;
    }
    if let Some(p) = &a.plot {
        let title = p.file_stem().map_or_else(|| a.output.clone(), |s| s.to_string_lossy().into_owned());
        let svg = metrics::svg::flicker_plot(&r, &title);
        std::fs::write(p, svg).with_context(|| format!("cannot write {}", p.display()))?;
    }
    Ok(r)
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
    let failed = limits.failures(&r.worst());
    if failed.is_empty() {
        eprintln!("check passed: {}", c.flicker.output);
        Ok(())
    } else {
        Err(eyetone::Error::CheckFailed(format!("{}: {}", c.flicker.output, failed.join("; "))).into())
    }
}
