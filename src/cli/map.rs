//! `eyetone map`: the whole job in one process.

use super::args::MapArgs;
use super::progress::Bar;
use eyetone::output::EncodeOptions;
use eyetone::pipeline::{self, MapJob};

pub(crate) fn run(a: &MapArgs) -> anyhow::Result<()> {
    let job = MapJob {
        input: a.input.clone(),
        output: a.output.clone(),
        range: a.frames,
        allow_gaps: a.common.allow_gaps,
        config: a.common.config()?,
        encode: EncodeOptions { bit_depth: a.bit_depth, compression: a.png_compression },
        threads: a.threads,
        resume: a.resume,
    };
    let bar = Bar::new(a.quiet);
    let started = std::time::Instant::now();
    let report = pipeline::map(&job, &bar)?;
    bar.finish();
    if let Some(p) = &a.report {
        pipeline::write_json(p, &report)?;
    }
    for note in report.notes() {
        eprintln!("eyetone: note: {note}");
    }
    if !a.quiet {
        eprintln!("{}", report.summary(&a.output, started.elapsed().as_secs_f64()));
    }
    Ok(())
}
