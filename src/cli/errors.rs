//! The library's errors in the command line's terms: settings by their
//! flags, and the flag that gets past a refusal.

use eyetone::{CheckNote, Error, OptionError, RunDifference, SequenceError, Setting};

/// The flag that sets `setting`.
pub(crate) fn flag(setting: Setting) -> &'static str {
    match setting {
        Setting::FovDeg => "--fov",
        Setting::LdMaxCdM2 => "--ld-max",
        Setting::LdRange => "--ld-range",
        Setting::NitsPerUnit => "--nits-per-unit",
        Setting::Fps => "--fps",
        Setting::TimeScale => "--time-scale",
        Setting::HistogramTauS => "--histogram-tau",
        Setting::MaxSpeedEvPerS => "--max-speed",
        Setting::EvUpPerS => "--ev-up",
        Setting::EvDownPerS => "--ev-down",
        _ => "an option",
    }
}

/// The message for `e`: a library error with its settings named by flag
/// and the flag that gets past it; anything else as it is.
pub(crate) fn message(e: &anyhow::Error) -> String {
    let Some(lib) = e.downcast_ref::<Error>() else {
        return e.to_string();
    };
    match lib {
        Error::InvalidOption(OptionError::OutOfRange { setting, valid, value }) => {
            format!("{} must be {valid}, got {value}", flag(*setting))
        }
        Error::Sequence(SequenceError::Gap { .. }) => {
            format!("{lib}; pass --allow-gaps to treat gaps as elapsed time")
        }
        Error::Sequence(SequenceError::StatisticsGap { .. }) => {
            format!("{lib} (pass --allow-gaps to plan across the gap)")
        }
        Error::FrameTooLarge { threads, .. } if *threads > 1 => {
            format!("{lib}; raise --memory-limit MB, or run fewer frames at once with --threads")
        }
        Error::FrameTooLarge { .. } => format!("{lib}; raise it with --memory-limit MB"),
        Error::StaleCheckpoint { path, differs: RunDifference::Encoding } => format!(
            "{}: this checkpoint was made for other PNG options (--bit-depth or --png-compression); \
             remove it to start again, or run without --resume",
            path.display()
        ),
        Error::StaleCheckpoint { .. } => format!("{lib}, or run without --resume"),
        _ => lib.to_string(),
    }
}

/// A metrics note in the command line's words (the flags that supply what
/// was missing).
pub(crate) fn note(n: CheckNote) -> String {
    match n {
        CheckNote::LevelUnknown => {
            "the input's light level is unknown (give --input or --report), so light changes count as flicker"
                .into()
        }
        CheckNote::M2OverAllPixels => {
            "M2 is over all pixels: without --input, static pixels cannot be told".into()
        }
        _ => n.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_are_named_by_their_flags() {
        let e = anyhow::Error::from(Error::from(OptionError::OutOfRange {
            setting: Setting::FovDeg,
            valid: "in (0, 180) degrees",
            value: 200.0,
        }));
        assert_eq!(message(&e), "--fov must be in (0, 180) degrees, got 200");
        // Every setting has its own flag.
        let all = [
            Setting::FovDeg,
            Setting::LdMaxCdM2,
            Setting::LdRange,
            Setting::NitsPerUnit,
            Setting::Fps,
            Setting::TimeScale,
            Setting::HistogramTauS,
            Setting::MaxSpeedEvPerS,
            Setting::EvUpPerS,
            Setting::EvDownPerS,
        ];
        let flags: std::collections::HashSet<_> = all.iter().map(|s| flag(*s)).collect();
        assert_eq!(flags.len(), all.len());
        assert!(!flags.contains("an option"));
    }
}
