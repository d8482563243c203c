//! One run at a time writes a frame: a lock file beside the output, per
//! output pattern and frame range (`.f.####.png.1-48.eyetone-lock`), made
//! with `create_new` so two runs started together cannot both take it. A
//! run whose range overlaps a live lock's is refused, naming the other
//! run's process and start time; a lock whose process is gone (a killed
//! run, on this machine) is stale and taken over. Farm chunks of one shot
//! take their own ranges, so they render side by side.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// What a lock file says of the run holding it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LockHolder {
    /// Its process id.
    pub pid: u32,
    /// The machine it runs on.
    pub host: String,
    /// When it started, seconds since 1970 (UTC).
    pub started_unix_s: u64,
    /// The first and last frame number it writes.
    pub frames: (i64, i64),
}

/// A held lock: removed when dropped.
#[derive(Debug)]
pub struct OutputLock {
    path: PathBuf,
}

impl Drop for OutputLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// This machine's name, as lock files record it.
fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::fs::read_to_string("/etc/hostname"))
        .map(|s| s.trim().to_string())
        .ok()
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "this machine".into())
}

/// Whether process `pid` of this machine is running (elsewhere than Linux
/// there is no cheap way to tell: every lock counts as live).
fn alive(pid: u32) -> bool {
    if cfg!(target_os = "linux") {
        Path::new("/proc").join(pid.to_string()).exists()
    } else {
        true
    }
}

impl OutputLock {
    /// Takes the lock of frames `frames` of the output `pattern` (its
    /// `####` form, or its one file), whose folder exists.
    pub fn acquire(pattern: &Path, frames: (i64, i64)) -> Result<OutputLock> {
        let dir = pattern.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        let name = pattern.file_name().map_or_else(|| "frames".into(), |n| n.to_string_lossy().into_owned());
        let prefix = format!(".{name}.");
        let host = host_name();
        let me = LockHolder {
            pid: std::process::id(),
            host: host.clone(),
            started_unix_s: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs()),
            frames,
        };
        let path = dir.join(format!("{prefix}{}-{}.eyetone-lock", frames.0, frames.1));
        // Stale locks first, then ours; then a look for a live one taken
        // at the same moment (the earlier start, then the lower id, keeps it).
        let others = || holders(dir, &prefix);
        for (p, h) in others()? {
            if h.host == host && h.pid != me.pid && !alive(h.pid) {
                let _ = std::fs::remove_file(p);
            }
        }
        if let Some((p, h)) = others()?.into_iter().find(|(_, h)| overlaps(h, frames)) {
            return Err(locked(pattern, p, h));
        }
        let bytes = serde_json::to_vec(&me)
            .map_err(|e| Error::StateFile { path: path.clone(), reason: e.to_string() })?;
        // Written whole under another name, then linked to the lock's:
        // the link fails if the lock is there, so a lock is never seen half
        // written.
        let tmp = dir.join(format!("{prefix}{}.eyetone-lock-tmp", me.pid));
        let made = std::fs::write(&tmp, &bytes).and_then(|()| std::fs::hard_link(&tmp, &path)).or_else(|e| {
            // A file system without hard links: made in place, nearly as well.
            if e.kind() == std::io::ErrorKind::AlreadyExists {
                return Err(e);
            }
            let mut f = std::fs::OpenOptions::new().write(true).create_new(true).open(&path)?;
            std::io::Write::write_all(&mut f, &bytes)
        });
        let _ = std::fs::remove_file(&tmp);
        if let Err(e) = made {
            return match holders(dir, &prefix)?.into_iter().find(|(p, _)| *p == path) {
                Some((p, h)) => Err(locked(pattern, p, h)),
                None => Err(Error::io(&path, e)),
            };
        }
        let lock = OutputLock { path: path.clone() };
        let first = others()?.into_iter().find(|(p, h)| {
            *p != path && overlaps(h, frames) && (h.started_unix_s, h.pid) < (me.started_unix_s, me.pid)
        });
        match first {
            Some((p, h)) => Err(locked(pattern, p, h)),
            None => Ok(lock),
        }
    }
}

fn overlaps(h: &LockHolder, (a, b): (i64, i64)) -> bool {
    h.frames.0 <= b && a <= h.frames.1
}

fn locked(pattern: &Path, lock: PathBuf, h: LockHolder) -> Error {
    Error::OutputLocked {
        output: pattern.to_path_buf(),
        lock,
        pid: h.pid,
        host: h.host,
        started: utc_text(h.started_unix_s),
    }
}

/// The lock files of one output pattern in `dir` and what they say
/// (unreadable ones, being written this instant, count as held by nobody).
fn holders(dir: &Path, prefix: &str) -> Result<Vec<(PathBuf, LockHolder)>> {
    let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    let mut out = Vec::new();
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with(prefix) && name.ends_with(".eyetone-lock") {
            if let Some(h) = std::fs::read(e.path()).ok().and_then(|b| serde_json::from_slice(&b).ok()) {
                out.push((e.path(), h));
            }
        }
    }
    Ok(out)
}

/// `2026-12-23 21:04:05 UTC` from seconds since 1970.
pub fn utc_text(unix_s: u64) -> String {
    let (days, secs) = ((unix_s / 86_400) as i64, unix_s % 86_400);
    // Days to a civil date (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + (m <= 2) as i64;
    format!("{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02} UTC", secs / 3600, secs / 60 % 60, secs % 60)
}

/// Removes the temporary files a killed run left for frames `frames` of
/// `pattern` (`.f.0076.png.22732.tmp`, and the resume files'), which only
/// the holder of their lock may write: names of this pattern only.
pub fn remove_stale_temporaries(pattern: &Path, frames: (i64, i64)) {
    let dir = pattern.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let Some(name) = pattern.file_name().map(|n| n.to_string_lossy().into_owned()) else { return };
    let frame_pattern = crate::input::sequence::Pattern::parse(&name);
    let ours = std::process::id().to_string();
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let file = e.file_name().to_string_lossy().into_owned();
        let Some((target, pid)) =
            file.strip_prefix('.').and_then(|f| f.strip_suffix(".tmp")).and_then(|f| f.rsplit_once('.'))
        else {
            continue;
        };
        if pid.is_empty() || !pid.bytes().all(|b| b.is_ascii_digit()) || pid == ours {
            continue;
        }
        let in_range = match &frame_pattern {
            Some(p) => p.matches(target).is_some_and(|n| n >= frames.0 && n <= frames.1),
            None => target == name,
        };
        let resume_file = target.starts_with(&format!(".{name}.eyetone-"));
        if in_range || resume_file {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_text_reads_as_a_calendar() {
        assert_eq!(utc_text(0), "1970-01-01 00:00:00 UTC");
        assert_eq!(utc_text(1_798_059_845), "2026-12-23 21:04:05 UTC");
        assert_eq!(utc_text(951_782_400), "2000-02-29 00:00:00 UTC");
    }
}
