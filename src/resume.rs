//! `map --resume`: a checkpoint of the plan's state, written beside the
//! output as frames are written (in order, so "the state after the last
//! frame written" is well defined), from which a killed run continues
//! without decoding or rendering the frames already on disk.

use crate::config::Config;
use crate::error::{Error, Result, RunDifference};
use crate::input::Sequence;
use crate::output::EncodeOptions;
use crate::plan::PlanState;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Version of the checkpoint format.
pub const CHECKPOINT_VERSION: u32 = 1;

/// What `map` leaves beside its output after each frame it writes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// Format version ([`CHECKPOINT_VERSION`]).
    pub version: u32,
    /// [`crate::OUTPUT_VERSION`] of the eyetone that wrote the frames (0:
    /// one from before it was recorded).
    #[serde(default)]
    pub output_version: u32,
    /// The input as given.
    pub input: String,
    /// The output as given.
    pub output: String,
    /// The run's frame numbers, in order.
    pub frames: Vec<Option<i64>>,
    /// Every option of the run (the calibration resolved).
    pub config: Config,
    /// How frames were encoded.
    pub encode: EncodeOptions,
    /// Frames `0..written` of the run are on disk.
    pub written: usize,
    /// The plan's state after frame `written − 1`.
    pub state: PlanState,
}

/// Where the checkpoint of the run writing `first_output` lives: beside it.
pub fn checkpoint_path(first_output: &Path) -> PathBuf {
    let dir = first_output.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    dir.join(".eyetone-checkpoint.json")
}

impl Checkpoint {
    /// Reads the checkpoint at `path`, if there is one.
    pub fn read(path: &Path) -> Result<Option<Checkpoint>> {
        match std::fs::read(path) {
            Ok(bytes) => serde_json::from_slice(&bytes).map(Some).map_err(|e| Error::StateFile {
                path: path.into(),
                reason: format!("not a checkpoint: {e}"),
            }),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(Error::io(path, e)),
        }
    }

    /// Refuses a checkpoint made for another run, saying what differs.
    pub fn check_matches(
        &self,
        path: &Path,
        input: &str,
        output: &str,
        seq: &Sequence,
        config: &Config,
        encode: &EncodeOptions,
    ) -> Result<()> {
        let frames: Vec<Option<i64>> = seq.frames.iter().map(|f| f.number).collect();
        let differs = if self.version != CHECKPOINT_VERSION {
            Some(RunDifference::Version { found: self.version, expected: CHECKPOINT_VERSION })
        } else if self.output_version != crate::OUTPUT_VERSION {
            Some(RunDifference::OutputVersion { was: self.output_version, now: crate::OUTPUT_VERSION })
        } else if self.input != input {
            Some(RunDifference::Input { was: self.input.clone(), now: input.into() })
        } else if self.output != output {
            Some(RunDifference::Output { was: self.output.clone(), now: output.into() })
        } else if self.frames != frames {
            Some(RunDifference::Frames { was: self.frames.len(), now: frames.len() })
        } else if &self.encode != encode {
            Some(RunDifference::Encoding)
        } else if &self.config != config {
            let (a, b) = (serde_json::to_value(&self.config).ok(), serde_json::to_value(config).ok());
            let names: Vec<String> = match (a, b) {
                (Some(serde_json::Value::Object(a)), Some(serde_json::Value::Object(b))) => {
                    a.iter().filter(|(k, v)| b.get(*k) != Some(v)).map(|(k, _)| k.clone()).collect()
                }
                _ => vec![],
            };
            Some(RunDifference::Options(names))
        } else {
            None
        };
        match differs {
            Some(differs) => Err(Error::StaleCheckpoint { path: path.into(), differs }),
            None => Ok(()),
        }
    }
}
