//! The progress bar of long runs, on a terminal only, and the run's notes.

use eyetone::{Calibration, CalibrationSource, Progress};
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
                    "{bar:40} {pos}/{len} frames  {rate}  ETA {eta}  {msg}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
                .with_key(
                    "rate",
                    |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                        let _ = write!(w, "{}", rate_text(s.per_sec()));
                    },
                ),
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

/// Frames a second as the bar shows them: `6.7 frames/s`, `0.25 frames/s`.
fn rate_text(per_s: f64) -> String {
    if per_s >= 10.0 {
        format!("{per_s:.0} frames/s")
    } else if per_s >= 1.0 {
        format!("{per_s:.1} frames/s")
    } else {
        format!("{per_s:.2} frames/s")
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_rate_has_a_few_digits() {
        assert_eq!(super::rate_text(6.6958), "6.7 frames/s");
        assert_eq!(super::rate_text(123.4), "123 frames/s");
        assert_eq!(super::rate_text(0.254), "0.25 frames/s");
    }
}
