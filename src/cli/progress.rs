//! The progress bar of long runs, on a terminal only, and the run's notes.

use eyetone::input::{Calibration, CalibrationSource};
use eyetone::pipeline::Progress;
use std::io::IsTerminal;
use std::path::Path;

/// A progress bar on a terminal (not with `--quiet`); nothing otherwise.
pub(crate) struct Bar(Option<indicatif::ProgressBar>);

impl Bar {
    pub(crate) fn new(quiet: bool) -> Bar {
        if quiet || !std::io::stderr().is_terminal() {
            return Bar(None);
        }
        Bar(Some(indicatif::ProgressBar::new(0)))
    }

    /// Removes the bar once the run is over.
    pub(crate) fn finish(&self) {
        if let Some(b) = &self.0 {
            b.finish_and_clear();
        }
    }
}

impl Progress for Bar {
    fn begin(&self, frames: usize) {
        if let Some(b) = &self.0 {
            b.set_length(frames as u64);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} frames  {per_sec}  ETA {eta}  {msg}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
        }
    }

    fn frame_written(&self, number: Option<i64>, _path: &Path) {
        if let Some(b) = &self.0 {
            b.inc(1);
            if let Some(n) = number {
                b.set_message(format!("frame {n}"));
            }
        }
    }

    fn calibration(&self, first: &Path, c: &Calibration) {
        if c.source == CalibrationSource::Assumed {
            let note = format!(
                "eyetone: note: {} has no calibration (no whiteLuminance attribute): taking 1.0 as {} cd/m², \
                 the SDR reference white. If the file is in cd/m², give --nits-per-unit 1 (or the right scale).",
                first.display(),
                c.nits_per_unit
            );
            match &self.0 {
                Some(b) => b.println(note),
                None => eprintln!("{note}"),
            }
        }
    }
}
