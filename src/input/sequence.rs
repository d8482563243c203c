//! Frame sequences: `shot/beauty.%04d.exr`, `shot/beauty.####.exr`, a folder
//! of numbered frames, or one file. Frames are sorted by number, not by name,
//! and a missing frame in the middle is an error unless gaps are allowed.

use crate::error::{Error, OptionError, Result, SequenceError};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// An inclusive frame-number range (`--frames A-B`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct FrameRange {
    /// First frame, inclusive.
    pub first: i64,
    /// Last frame, inclusive.
    pub last: i64,
}

impl std::str::FromStr for FrameRange {
    type Err = String;
    /// Parses `A-B`, `A-` (to the end), `-B` (from the start) or `A`.
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let bad = || format!("frame range must look like 10-40, 10- or 25, got {s:?}");
        let num = |t: &str| t.trim().parse::<i64>().map_err(|_| bad());
        let r = match s.split_once('-') {
            Some((a, b)) => FrameRange {
                first: if a.trim().is_empty() { i64::MIN } else { num(a)? },
                last: if b.trim().is_empty() { i64::MAX } else { num(b)? },
            },
            None => {
                let n = num(s)?;
                FrameRange { first: n, last: n }
            }
        };
        if r.first > r.last {
            return Err(format!("frame range {s:?} is empty (first > last)"));
        }
        Ok(r)
    }
}

/// A pattern with one frame-number slot: text before, digit width, text after.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Pattern {
    prefix: String,
    /// Zero-padded width (`%04d` → 4, `####` → 4, `%d` → 0 = no padding).
    width: usize,
    suffix: String,
}

impl Pattern {
    /// Parses `%0Nd`, `%d` or a run of `#`; `None` when the text has no slot.
    pub fn parse(text: &str) -> Option<Pattern> {
        if let Some(i) = text.find('%') {
            let rest = &text[i + 1..];
            let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
            if rest[digits.len()..].starts_with('d') {
                let width = digits.parse::<usize>().unwrap_or(0);
                return Some(Pattern {
                    prefix: text[..i].to_string(),
                    width,
                    suffix: rest[digits.len() + 1..].to_string(),
                });
            }
        }
        let i = text.find('#')?;
        let n = text[i..].chars().take_while(|&c| c == '#').count();
        Some(Pattern { prefix: text[..i].to_string(), width: n, suffix: text[i + n..].to_string() })
    }

    /// The path for frame `n`.
    pub fn format(&self, n: i64) -> PathBuf {
        PathBuf::from(format!("{}{:0w$}{}", self.prefix, n, self.suffix, w = self.width))
    }

    /// The frame number of `path` if it matches this pattern.
    pub fn matches(&self, path: &str) -> Option<i64> {
        let mid = path.strip_prefix(&self.prefix)?.strip_suffix(&self.suffix)?;
        if mid.is_empty() || !mid.bytes().all(|b| b.is_ascii_digit()) {
            return None;
        }
        let n: i64 = mid.parse().ok()?;
        (format!("{:0w$}", n, w = self.width) == mid).then_some(n)
    }

    /// The pattern in the `####` form (`%d`, unpadded, as it is).
    pub fn text(&self) -> String {
        let slot = if self.width == 0 { "%d".to_string() } else { "#".repeat(self.width) };
        format!("{}{slot}{}", self.prefix, self.suffix)
    }

    /// The folder the pattern's files live in.
    pub fn folder(&self) -> PathBuf {
        let p = Path::new(&self.prefix);
        if self.prefix.ends_with('/') {
            return p.to_path_buf();
        }
        match p.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        }
    }
}

/// One frame of a sequence.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SequenceFrame {
    /// Frame number, `None` for a single file without one.
    pub number: Option<i64>,
    /// Its file.
    pub path: PathBuf,
}

/// An ordered list of input frames.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Sequence {
    /// The frames, sorted by number.
    pub frames: Vec<SequenceFrame>,
    /// Frame numbers missing inside the range (only with gaps allowed).
    pub gaps: Vec<i64>,
}

const EXTENSIONS: [&str; 4] = ["exr", "hdr", "pic", "rgbe"];

/// The last run of digits in a file stem, with the text around it.
fn split_number(name: &str) -> Option<(String, usize, i64, String)> {
    let stem_end = name.rfind('.').unwrap_or(name.len());
    let stem = &name[..stem_end];
    let end = stem.rfind(|c: char| c.is_ascii_digit())? + 1;
    let start = stem[..end].rfind(|c: char| !c.is_ascii_digit()).map(|i| i + 1).unwrap_or(0);
    let digits = &stem[start..end];
    let n: i64 = digits.parse().ok()?;
    Some((name[..start].to_string(), digits.len(), n, name[end..].to_string()))
}

impl Sequence {
    /// Finds the frames of `input` (pattern, folder or file) inside `range`.
    ///
    /// A gap in the numbering is an error unless `allow_gaps`.
    pub fn discover(input: &str, range: Option<FrameRange>, allow_gaps: bool) -> Result<Sequence> {
        Self::discover_filtered(input, range, allow_gaps, &EXTENSIONS)
    }

    /// Finds a sequence of files with one of `extensions` (e.g. written PNGs); gaps allowed.
    pub fn discover_with(input: &str, extensions: &[&str]) -> Result<Sequence> {
        Self::discover_filtered(input, None, true, extensions)
    }

    /// [`Sequence::discover_with`] inside `range`.
    pub fn discover_in(input: &str, range: Option<FrameRange>, extensions: &[&str]) -> Result<Sequence> {
        Self::discover_filtered(input, range, true, extensions)
    }

    fn discover_filtered(
        input: &str,
        range: Option<FrameRange>,
        allow_gaps: bool,
        extensions: &[&str],
    ) -> Result<Sequence> {
        let path = Path::new(input);
        let mut frames = if let Some(pat) = Pattern::parse(input).filter(|_| !path.exists()) {
            let folder = pat.folder();
            let entries = std::fs::read_dir(&folder).map_err(|e| Error::io(&folder, e))?;
            let mut out = Vec::new();
            for e in entries {
                let e = e.map_err(|e| Error::io(&folder, e))?;
                let p = e.path();
                // Compare with the pattern as the user wrote its folder.
                let text = if pat.prefix.contains('/') || pat.prefix.starts_with('.') {
                    folder.join(e.file_name()).to_string_lossy().to_string()
                } else {
                    e.file_name().to_string_lossy().to_string()
                };
                if let Some(n) = pat.matches(&text) {
                    out.push(SequenceFrame { number: Some(n), path: p });
                }
            }
            if out.is_empty() {
                return Err(SequenceError::NoMatch { pattern: input.into() }.into());
            }
            out
        } else if path.is_dir() {
            Self::from_folder(path, extensions)?
        } else if path.is_file() {
            // One file is one frame: digits in its name are not a frame number.
            vec![SequenceFrame { number: None, path: path.to_path_buf() }]
        } else {
            return Err(SequenceError::NotFound { input: input.into() }.into());
        };
        frames.sort_by_key(|f| f.number);
        if let Some(r) = range {
            let held = frames.first().and_then(|a| Some((a.number?, frames.last()?.number?)));
            frames.retain(|f| f.number.is_none_or(|n| n >= r.first && n <= r.last));
            if frames.is_empty() {
                let (first, last) = (r.first, r.last);
                return Err(SequenceError::EmptyRange { input: input.into(), first, last, held }.into());
            }
        }
        let mut gaps = Vec::new();
        for w in frames.windows(2) {
            if let (Some(a), Some(b)) = (w[0].number, w[1].number) {
                if a == b {
                    let (first, second) = (w[0].path.clone(), w[1].path.clone());
                    return Err(SequenceError::Duplicate { frame: a, first, second }.into());
                }
                gaps.extend(a + 1..b);
            }
        }
        if !gaps.is_empty() && !allow_gaps {
            let (first_missing, missing) = (gaps[0], gaps.len());
            return Err(SequenceError::Gap { input: input.into(), first_missing, missing }.into());
        }
        Ok(Sequence { frames, gaps })
    }

    fn from_folder(dir: &Path, extensions: &[&str]) -> Result<Vec<SequenceFrame>> {
        let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
        let mut groups: std::collections::BTreeMap<(String, String), Vec<SequenceFrame>> = Default::default();
        for e in entries {
            let e = e.map_err(|e| Error::io(dir, e))?;
            let name = e.file_name().to_string_lossy().to_string();
            let ext = name.rsplit('.').next().unwrap_or("").to_ascii_lowercase();
            if !extensions.contains(&ext.as_str()) || name.starts_with('.') {
                continue;
            }
            if let Some((pre, _, n, post)) = split_number(&name) {
                groups
                    .entry((pre, post))
                    .or_default()
                    .push(SequenceFrame { number: Some(n), path: e.path() });
            }
        }
        match groups.len() {
            0 => Err(SequenceError::EmptyFolder { dir: dir.into(), extensions: extensions.join("/") }.into()),
            1 => Ok(groups.into_values().next().unwrap_or_default()),
            _ => {
                let names: Vec<String> = groups.keys().map(|(a, b)| format!("{a}####{b}")).collect();
                Err(SequenceError::SeveralSequences { dir: dir.into(), names }.into())
            }
        }
    }
}

/// Where output frames go: a pattern, or one file for a single frame.
#[derive(Debug, Clone)]
pub struct OutputPattern {
    pattern: Option<Pattern>,
    single: PathBuf,
}

impl OutputPattern {
    /// Parses `out/frame.%04d.png`, `out/frame.####.png`, a folder (`out/`,
    /// frames become `frame.NNNN.png`) or one file for a one-frame input.
    pub fn parse(text: &str, frame_count: usize) -> Result<OutputPattern> {
        if let Some(p) = Pattern::parse(text) {
            return Ok(OutputPattern { pattern: Some(p), single: PathBuf::new() });
        }
        let path = Path::new(text);
        if text.ends_with('/') || path.is_dir() {
            let p = format!("{}/frame.%04d.png", text.trim_end_matches('/'));
            return Ok(OutputPattern { pattern: Pattern::parse(&p), single: PathBuf::new() });
        }
        if frame_count > 1 {
            return Err(OptionError::OutputNotNumbered { output: text.into(), frames: frame_count }.into());
        }
        Ok(OutputPattern { pattern: None, single: path.to_path_buf() })
    }

    /// The output file of a frame (frame numbers are kept; 0 for an unnumbered one).
    pub fn path(&self, number: Option<i64>) -> PathBuf {
        match &self.pattern {
            Some(p) => p.format(number.unwrap_or(0)),
            None => self.single.clone(),
        }
    }

    /// The pattern in the `####` form, or the one file, as a path.
    pub fn text(&self) -> PathBuf {
        match &self.pattern {
            Some(p) => PathBuf::from(p.text()),
            None => self.single.clone(),
        }
    }

    /// Refuses outputs that would overwrite an input file.
    pub fn check_against(&self, seq: &Sequence) -> Result<()> {
        let inputs: std::collections::HashSet<PathBuf> =
            seq.frames.iter().filter_map(|f| std::fs::canonicalize(&f.path).ok()).collect();
        for f in &seq.frames {
            let out = self.path(f.number);
            if let Ok(c) = std::fs::canonicalize(&out) {
                if inputs.contains(&c) {
                    return Err(OptionError::OutputIsInput(out).into());
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns_parse_and_match() {
        let p = Pattern::parse("shot/beauty.%04d.exr").unwrap();
        assert_eq!(p.format(7), PathBuf::from("shot/beauty.0007.exr"));
        assert_eq!(p.matches("shot/beauty.0012.exr"), Some(12));
        assert_eq!(p.matches("shot/beauty.12.exr"), None);
        let h = Pattern::parse("a/b.####.exr").unwrap();
        assert_eq!(h, Pattern { prefix: "a/b.".into(), width: 4, suffix: ".exr".into() });
        let d = Pattern::parse("f%d.exr").unwrap();
        assert_eq!(d.matches("f12.exr"), Some(12));
        assert_eq!(d.matches("f012.exr"), None);
        assert!(Pattern::parse("plain.exr").is_none());
    }

    #[test]
    fn ranges_parse() {
        assert_eq!("3-9".parse::<FrameRange>().unwrap(), FrameRange { first: 3, last: 9 });
        assert_eq!("5".parse::<FrameRange>().unwrap(), FrameRange { first: 5, last: 5 });
        assert_eq!("5-".parse::<FrameRange>().unwrap().last, i64::MAX);
        assert!("9-3".parse::<FrameRange>().is_err());
        assert!("x".parse::<FrameRange>().is_err());
    }

    #[test]
    fn folder_frames_sort_by_number_and_gaps_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        for n in [1, 2, 10, 9, 3, 4, 5, 6, 7, 8] {
            std::fs::write(dir.path().join(format!("f.{n}.exr")), b"x").unwrap();
        }
        let s = Sequence::discover(dir.path().to_str().unwrap(), None, false).unwrap();
        let nums: Vec<i64> = s.frames.iter().map(|f| f.number.unwrap()).collect();
        assert_eq!(nums, (1..=10).collect::<Vec<_>>());
        std::fs::remove_file(dir.path().join("f.5.exr")).unwrap();
        let e = Sequence::discover(dir.path().to_str().unwrap(), None, false).unwrap_err();
        assert!(e.to_string().contains("frame 5 is missing"), "{e}");
        let s = Sequence::discover(dir.path().to_str().unwrap(), None, true).unwrap();
        assert_eq!(s.gaps, vec![5]);
    }
}
