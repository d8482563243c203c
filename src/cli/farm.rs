//! The farm's three steps: `analyze`, `plan`, `render`.

use super::args::{AnalyzeArgs, PlanArgs, RenderArgs};
use super::progress::Bar;
use eyetone::farm::{self, StateFile, StatsFile};
use eyetone::EncodeOptions;

pub(crate) fn analyze(a: &AnalyzeArgs) -> anyhow::Result<()> {
    let config = a.common.config()?;
    let stats = farm::analyze(&a.input, a.frames, a.common.allow_gaps, &config)?;
    eyetone::write_json(&a.stats, &stats)?;
    eprintln!("analysed {} frames into {}", stats.frames.len(), a.stats.display());
    Ok(())
}

pub(crate) fn plan(a: &PlanArgs) -> anyhow::Result<()> {
    let config = a.common.config()?;
    let t = std::time::Instant::now();
    let mut pieces = Vec::new();
    for p in &a.stats {
        let s: StatsFile = eyetone::read_json(p)?;
        pieces.push((p.display().to_string(), s));
    }
    let state = farm::plan(&pieces, &config, a.common.allow_gaps)?;
    eyetone::write_json(&a.state, &state)?;
    let secs = t.elapsed().as_secs_f64();
    eprintln!("planned {} frames into {} in {secs:.3} s", state.frames.len(), a.state.display());
    Ok(())
}

pub(crate) fn render(a: &RenderArgs) -> anyhow::Result<()> {
    let state: StateFile = eyetone::read_json(&a.state)?;
    let bar = Bar::new(a.quiet);
    let bit_depth = super::args::bit_depth(a.bit_depth, state.made_from.config.display.space);
    let encode = EncodeOptions { bit_depth, compression: a.png_compression };
    if let Some(p) = &a.report {
        super::map::check_writable(p, "--report")?;
    }
    let report = farm::render(&a.input, &a.output, &state, &a.state, a.frames, encode, a.threads, &bar)?;
    bar.finish();
    if let Some(p) = &a.report {
        eyetone::write_json(p, &report)?;
    }
    if !a.quiet {
        eprintln!("rendered {} frames to {}", report.frames.len(), a.output);
    }
    Ok(())
}
