//! The state files' JSON: reports, farm statistics and state files, written
//! atomically and read with the file named in every error.

use crate::error::{Error, Result};
use crate::output::write_atomic;
use std::path::{Path, PathBuf};

/// Writes a JSON file atomically.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    let bytes = serde_json::to_vec_pretty(value)
        .map_err(|e| Error::StateFile { path: path.to_path_buf(), reason: e.to_string() })?;
    write_atomic(path, &bytes, None)
}

/// Reads a JSON file.
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    serde_json::from_slice(&bytes)
        .map_err(|e| Error::StateFile { path: PathBuf::from(path), reason: e.to_string() })
}
