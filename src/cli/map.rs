//! `eyetone map`: the whole job in one process.

use super::args::MapArgs;
use super::progress::Bar;
use eyetone::{EncodeOptions, MapJob};

use std::path::Path;

pub(crate) fn run(a: &MapArgs) -> anyhow::Result<()> {
    let config = a.common.config()?;
    let bit_depth = super::args::bit_depth(a.bit_depth, config.display.space);
    let job = MapJob {
        input: a.input.clone(),
        output: a.output.clone(),
        range: a.frames,
        allow_gaps: a.common.allow_gaps,
        config,
        encode: EncodeOptions { bit_depth, compression: a.png_compression },
        threads: a.threads,
        resume: a.resume,
    };
    if let Some(p) = &a.report {
        check_writable(p, "--report")?;
    }
    let bar = Bar::new(a.quiet);
    let started = std::time::Instant::now();
    let report = eyetone::map(&job, &bar)?;
    bar.finish();
    if let Some(p) = &a.report {
        eyetone::write_json(p, &report)?;
    }
    if let Some(note) = a.frames.and_then(|r| range_note(r, &report)) {
        eprintln!("eyetone: note: {note}");
    }
    if let Some(v) = report.view.as_ref().filter(|v| v.source == eyetone::FovSource::File) {
        eprintln!(
            "eyetone: note: the field of view is the picture's own, {:.1}° (VIEW= {}, as pcond reads it); --fov sets another",
            v.fov_deg,
            v.file_view.as_deref().unwrap_or("")
        );
    }
    for note in report.notes() {
        eprintln!("eyetone: note: {note}");
    }
    if !a.quiet {
        eprintln!("{}", report.summary(&a.output, started.elapsed().as_secs_f64()));
    }
    Ok(())
}

/// Refuses, before any frame is rendered, a file that cannot be written
/// (its folder cannot be made or written), naming the option that gave it.
pub(crate) fn check_writable(path: &Path, option: &str) -> anyhow::Result<()> {
    eyetone::prepare_folder(path).map_err(|e| {
        anyhow::anyhow!("cannot write the {option} file {}: {e}; nothing was rendered", path.display())
    })
}

/// A note when `--frames` reaches past the sequence: where it starts or
/// ends, and which frames were mapped.
fn range_note(r: eyetone::FrameRange, report: &eyetone::Report) -> Option<String> {
    let (first, last) = (report.frames.first()?.frame?, report.frames.last()?.frame?);
    let mut ends = Vec::new();
    if r.first != i64::MIN && r.first < first {
        ends.push(format!("starts at frame {first}"));
    }
    if r.last != i64::MAX && r.last > last {
        ends.push(format!("ends at frame {last}"));
    }
    let text = |n: i64, open: i64| if n == open { String::new() } else { n.to_string() };
    (!ends.is_empty()).then(|| {
        format!(
            "--frames {}-{} reaches past the sequence, which {}: mapped the {} frames {first}-{last}",
            text(r.first, i64::MIN),
            text(r.last, i64::MAX),
            ends.join(" and "),
            report.frames.len()
        )
    })
}
