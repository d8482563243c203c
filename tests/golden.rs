//! Output bytes held to committed hashes: every shipped sequence mapped
//! with several option sets, the PNG bytes hashed and compared with
//! `tests/data/golden-hashes.txt`, under one `OUTPUT_VERSION`.

mod util;
use std::fmt::Write as _;
use util::*;

const OPTION_SETS: [(&str, &[&str]); 9] = [
    ("default", &[]),
    // Output version 2's default bytes (per-channel clipping), kept.
    ("clip", &["--gamut", "clip"]),
    ("pq", &["--display", "rec2100-pq"]),
    ("p3-hlg", &["--display", "rec2100-hlg", "--input-space", "p3-d65"]),
    ("human", &["--human"]),
    ("exact", &["--quality", "exact"]),
    ("16-bit", &["--bit-depth", "16"]),
    ("effects-on", &["--glare", "on", "--scotopic", "on", "--acuity", "on"]),
    ("krawczyk05", &["--adaptation", "krawczyk05", "--quality", "fast"]),
];

/// XXH3-64 over every PNG of `dir`, in name order (names included).
fn tree_hash(dir: &std::path::Path) -> u64 {
    let mut names: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "png"))
        .collect();
    names.sort();
    let mut all = Vec::new();
    for p in names {
        all.extend_from_slice(p.file_name().unwrap().to_string_lossy().as_bytes());
        all.extend_from_slice(&std::fs::read(&p).unwrap());
    }
    eyetone::internals::input::content_hash(&all)
}

#[test]
fn output_bytes_match_the_committed_hashes() {
    let mut names: Vec<String> = std::fs::read_dir(root().join("sequences"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let mut table = String::new();
    for name in &names {
        for (label, extra) in OPTION_SETS {
            let d = tempfile::tempdir().unwrap();
            let out = d.path().join("f.%04d.png");
            let input = seq(name);
            let mut args = vec!["map", &input, "-o", out.to_str().unwrap(), "-q"];
            args.extend_from_slice(extra);
            eyetone_ok(&args);
            writeln!(table, "{name} {label} {:016x}", tree_hash(d.path())).unwrap();
        }
    }
    let path = root().join("tests/data/golden-hashes.txt");
    let committed = std::fs::read_to_string(&path).unwrap();
    let (head, want) = committed.split_once('\n').unwrap_or_default();
    let version = eyetone::OUTPUT_VERSION;
    if std::env::var_os("EYETONE_BLESS").is_some() {
        assert!(
            want == table || head != format!("output_version {version}"),
            "the output changed: raise eyetone::OUTPUT_VERSION (now {version}) before blessing"
        );
        std::fs::write(&path, format!("output_version {version}\n{table}")).unwrap();
        return;
    }
    assert_eq!(head, format!("output_version {version}"), "hashes of another output version: bless them");
    let diff: Vec<String> = want
        .lines()
        .zip(table.lines())
        .filter(|(a, b)| a != b)
        .map(|(a, b)| format!("committed {a}, now {b}"))
        .collect();
    assert!(diff.is_empty() && want.lines().count() == table.lines().count(), "{}", diff.join("\n"));
}

#[test]
fn gamut_clip_gives_output_version_2s_default_bytes() {
    // Output version 4 changed only what gamut mapping moves: `--gamut clip` must
    // give, byte for byte, what the default gave before it.
    let hashes = |text: &str, label: &str| -> Vec<(String, String)> {
        text.lines()
            .skip(1)
            .filter_map(|l| {
                let f: Vec<&str> = l.split(' ').collect();
                (f.len() == 3 && f[1] == label).then(|| (f[0].to_string(), f[2].to_string()))
            })
            .collect()
    };
    let v2 = std::fs::read_to_string(root().join("tests/data/golden-hashes-v2.txt")).unwrap();
    let now = std::fs::read_to_string(root().join("tests/data/golden-hashes.txt")).unwrap();
    assert!(v2.starts_with("output_version 2\n"));
    let (old, clip) = (hashes(&v2, "default"), hashes(&now, "clip"));
    assert!(!old.is_empty());
    assert_eq!(old, clip, "the committed clip hashes are not version 2's default");
}
