//! The farm: analyse, plan and render in separate processes give the bytes
//! of one `map`; thread counts do not change bytes; a state refuses other
//! input.

mod util;
use std::path::Path;
use util::*;

fn same_tree(a: &Path, b: &Path) {
    let (fa, fb) = (pngs(a), pngs(b));
    assert_eq!(fa.len(), fb.len());
    assert!(!fa.is_empty());
    for (x, y) in fa.iter().zip(&fb) {
        assert_eq!(x.file_name(), y.file_name());
        assert!(std::fs::read(x).unwrap() == std::fs::read(y).unwrap(), "{} differs", x.display());
    }
}

#[test]
fn four_uneven_chunks_in_separate_processes_match_one_map() {
    let d = tempfile::tempdir().unwrap();
    let p = |s: &str| d.path().join(s).to_string_lossy().to_string();
    let input = seq("sunrise");
    let chunks = ["1-5", "6-23", "24-26", "27-48"];
    let mut stats = Vec::new();
    for (i, c) in chunks.iter().enumerate() {
        let s = p(&format!("s{i}.json"));
        eyetone_ok(&["analyze", &input, "--frames", c, "--stats", &s]);
        stats.push(s);
    }
    // Pieces in any order.
    let state = p("state.json");
    eyetone_ok(&["plan", &stats[2], &stats[0], &stats[3], &stats[1], "--state", &state]);
    let mut reports = Vec::new();
    for c in ["27-48", "1-5", "24-26", "6-23"] {
        let r = p(&format!("r{c}.json"));
        eyetone_ok(&[
            "render",
            &input,
            "-o",
            &p("farm/f.%04d.png"),
            "--state",
            &state,
            "--frames",
            c,
            "-q",
            "--report",
            &r,
        ]);
        reports.push(r);
    }
    eyetone_ok(&["map", &input, "-o", &p("map/f.%04d.png"), "-q", "--report", &p("map.json")]);
    same_tree(&d.path().join("farm"), &d.path().join("map"));
    // Each chunk's report holds its frames, with map's eye and curves; the
    // page takes them all, in any order, as one shot.
    let read = |f: &str| -> serde_json::Value { serde_json::from_slice(&std::fs::read(f).unwrap()).unwrap() };
    let (chunk, whole) = (read(&reports[0]), read(&p("map.json")));
    assert_eq!(chunk["frames"].as_array().unwrap().len(), 22);
    for (a, b) in chunk["frames"].as_array().unwrap().iter().zip(&whole["frames"].as_array().unwrap()[26..]) {
        assert_eq!(a["frame"], b["frame"]);
        assert_eq!(a["curve"], b["curve"]);
        assert_eq!(a["adaptation_cd_m2"], b["adaptation_cd_m2"]);
    }
    let mut args = vec!["report".to_string()];
    args.extend(reports.iter().cloned());
    args.extend(["-o".into(), p("farm.html"), "-q".into()]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = eyetone(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let h = std::fs::read_to_string(p("farm.html")).unwrap();
    assert!(h.contains("<td>1–48</td>"), "one shot of every chunk's frames");
    // Two chunks holding one frame are not one run.
    let o = eyetone(&["report", &reports[1], &reports[1], "-o", &p("x.html"), "-q"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("which an earlier report holds too"));
    // The state is not a report, and is named as what it is.
    let o = eyetone(&["report", &state, "-o", &p("x.html"), "-q"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("a farm's state or statistics file, not a run's report")
    );

    // Gaps and overlaps between pieces are refused.
    let out = eyetone(&["plan", &stats[0], &stats[2], "--state", &p("x.json")]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing"));
    let out = eyetone(&["plan", &stats[0], &stats[0], "--state", &p("x.json")]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("more than one"));
    // Options the statistics depend on must match.
    let out = eyetone(&[
        "plan",
        &stats[0],
        &stats[1],
        &stats[2],
        &stats[3],
        "--fov",
        "60",
        "--state",
        &p("x.json"),
    ]);
    assert_eq!(out.status.code(), Some(1));
    // A state refuses a different input.
    let out = eyetone(&[
        "render",
        &seq("flash"),
        "-o",
        &p("bad/f.%04d.png"),
        "--state",
        &state,
        "--frames",
        "1-3",
        "-q",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("not the file this state was planned from") || err.contains("sequence is"), "{err}");
}

#[test]
fn thread_count_does_not_change_bytes() {
    let d = tempfile::tempdir().unwrap();
    let input = seq("night-street");
    for t in ["1", "2"] {
        let out = d.path().join(t).join("f.%04d.png");
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_eyetone"))
            .env("RAYON_NUM_THREADS", t)
            .args(["map", &input, "-o", out.to_str().unwrap(), "-q", "--threads", t, "--human"])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    same_tree(&d.path().join("1"), &d.path().join("2"));
}

#[test]
fn held_frames_reuse_statistics_and_give_the_bytes_of_a_full_decode() {
    // lights-off frames 20-29 with 22-25 held on frame 21 (byte-identical copies).
    let d = tempfile::tempdir().unwrap();
    let p = |s: &str| d.path().join(s).to_string_lossy().to_string();
    let src = root().join("sequences/lights-off");
    std::fs::create_dir(d.path().join("in")).unwrap();
    for n in 20..30 {
        let from = if (22..=25).contains(&n) { 21 } else { n };
        std::fs::copy(
            src.join(format!("frame.{from:04}.exr")),
            d.path().join(format!("in/frame.{n:04}.exr")),
        )
        .unwrap();
    }
    let input = p("in/frame.%04d.exr");
    eyetone_ok(&["map", &input, "-o", &p("map/f.%04d.png"), "--report", &p("r.json"), "-q"]);
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(p("r.json")).unwrap()).unwrap();
    let repeats: Vec<i64> = report["frames"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|f| f["times"]["repeat"].as_bool() == Some(true))
        .map(|f| f["frame"].as_i64().unwrap())
        .collect();
    // Held frames are repeats, and so is any frame the static scene made identical.
    let bytes = |n: i64| std::fs::read(d.path().join(format!("in/frame.{n:04}.exr"))).unwrap();
    let expected: Vec<i64> = (21..30).filter(|&n| bytes(n) == bytes(n - 1)).collect();
    assert!([22, 23, 24, 25].iter().all(|n| expected.contains(n)));
    assert_eq!(repeats, expected);
    assert!(expected.len() < 9, "some frames must differ");
    // The farm path analyses every frame on its own: same bytes.
    eyetone_ok(&["analyze", &input, "--stats", &p("s.json")]);
    eyetone_ok(&["plan", &p("s.json"), "--state", &p("state.json")]);
    eyetone_ok(&["render", &input, "-o", &p("farm/f.%04d.png"), "--state", &p("state.json"), "-q"]);
    same_tree(&d.path().join("farm"), &d.path().join("map"));
}

/// `plan` records each file's content hash; `render` refuses a file that
/// changed since, naming it, even when its pixels (and so its statistics)
/// are the same: here one trailing byte, which the decoder ignores.
#[test]
fn render_refuses_a_file_changed_since_it_was_planned() {
    let d = tempfile::tempdir().unwrap();
    let p = |s: &str| d.path().join(s).to_string_lossy().to_string();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("sequences/flash");
    std::fs::create_dir(d.path().join("in")).unwrap();
    for n in 1..=4 {
        let name = format!("frame.{n:04}.exr");
        std::fs::copy(src.join(&name), d.path().join("in").join(&name)).unwrap();
    }
    let input = p("in/frame.%04d.exr");
    eyetone_ok(&["analyze", &input, "--stats", &p("s.json")]);
    eyetone_ok(&["plan", &p("s.json"), "--state", &p("state.json")]);
    let render = |out: &str| eyetone(&["render", &input, "-o", &p(out), "--state", &p("state.json"), "-q"]);
    assert_eq!(render("a/f.%04d.png").status.code(), Some(0));
    let changed = d.path().join("in/frame.0003.exr");
    let mut bytes = std::fs::read(&changed).unwrap();
    bytes.push(0);
    std::fs::write(&changed, bytes).unwrap();
    let o = render("b/f.%04d.png");
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("frame.0003.exr") && err.contains("it changed since"), "{err}");
}

/// The state carries everything rendering needs (the curve, the cells'
/// veil, acuity's rates), so `render` decodes and does not analyse: a fault
/// planted in the statistics stage of frame 2 fails `map` and leaves
/// `render` untouched, and the bytes still match `map`'s. (The fault hook
/// is compiled into debug builds only.)
#[test]
#[cfg(debug_assertions)]
fn render_decodes_without_analysing() {
    let d = tempfile::tempdir().unwrap();
    let p = |s: &str| d.path().join(s).to_string_lossy().to_string();
    let input = seq("night-street");
    eyetone_ok(&["analyze", &input, "--stats", &p("s.json"), "--glare", "on", "--acuity", "on"]);
    eyetone_ok(&["plan", &p("s.json"), "--state", &p("state.json"), "--glare", "on", "--acuity", "on"]);
    let run = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_eyetone"))
            .args(args)
            .env("EYETONE_FAULT", "statistics:2")
            .output()
            .unwrap()
    };
    let mapped = run(&["map", &input, "-o", &p("map/f.%04d.png"), "-q", "--glare", "on", "--acuity", "on"]);
    assert_eq!(mapped.status.code(), Some(1), "the fault fires where frames are analysed");
    let rendered = run(&["render", &input, "-o", &p("farm/f.%04d.png"), "--state", &p("state.json"), "-q"]);
    assert!(rendered.status.success(), "{}", String::from_utf8_lossy(&rendered.stderr));
    eyetone_ok(&["map", &input, "-o", &p("ok/f.%04d.png"), "-q", "--glare", "on", "--acuity", "on"]);
    same_tree(&d.path().join("farm"), &d.path().join("ok"));
}

#[test]
fn a_farm_render_reports_the_statistics_it_was_planned_from() {
    use eyetone::farm;
    use eyetone::Config;
    use eyetone::EncodeOptions;
    let d = tempfile::tempdir().unwrap();
    let input = seq("lights-off");
    let config = Config::default();
    let stats = farm::analyze(&input, None, false, &config).unwrap();
    let state = farm::plan(&[("s.json".into(), stats.clone())], &config, false).unwrap();
    let out = d.path().join("f.%04d.png").to_string_lossy().to_string();
    let progress = eyetone::NoProgress;
    let reports = farm::render(
        &input,
        &out,
        &state,
        Path::new("state.json"),
        None,
        EncodeOptions::default(),
        None,
        &progress,
    )
    .unwrap()
    .frames;
    assert_eq!(reports.len(), stats.frames.len());
    for (r, s) in reports.iter().zip(&stats.frames) {
        assert_eq!(r.frame, s.number);
        assert_eq!(r.log_mean_cd_m2, s.fovea_log_mean_cd_m2, "frame {:?}", r.frame);
        assert_eq!((r.lum_min_cd_m2, r.lum_max_cd_m2), (s.lum_min_cd_m2, s.lum_max_cd_m2));
        assert!(r.log_mean_cd_m2 > 0.0 && r.lum_max_cd_m2 > 0.0);
    }
}

#[test]
fn statistics_of_an_older_format_are_refused_by_name() {
    let d = tempfile::tempdir().unwrap();
    let p = |s: &str| d.path().join(s).to_string_lossy().to_string();
    let stats = p("s.json");
    eyetone_ok(&["analyze", &seq("flash"), "--frames", "1-3", "--stats", &stats]);
    eyetone_ok(&["plan", &stats, "--state", &p("ok.json")]);
    let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(&stats).unwrap()).unwrap();
    v["version"] = 1.into();
    std::fs::write(&stats, serde_json::to_vec(&v).unwrap()).unwrap();
    let out = eyetone(&["plan", &stats, "--state", &p("x.json")]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("statistics format 1 (this eyetone reads 2)") && err.contains("s.json"), "{err}");
}

/// A state planned by an eyetone whose output differs (another
/// `OUTPUT_VERSION`, or none recorded) is refused, naming the file: its
/// chunks would mix two versions' frames.
#[test]
fn a_state_from_an_eyetone_with_other_output_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let p = |s: &str| d.path().join(s).to_string_lossy().to_string();
    eyetone_ok(&["analyze", &seq("flash"), "--frames", "1-3", "--stats", &p("s.json")]);
    eyetone_ok(&["plan", &p("s.json"), "--state", &p("state.json")]);
    let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(p("state.json")).unwrap()).unwrap();
    assert_eq!(v["output_version"], eyetone::OUTPUT_VERSION, "the state records it");
    let render = |out: &str| {
        eyetone(&[
            "render",
            &seq("flash"),
            "--frames",
            "1-3",
            "-o",
            &p(out),
            "--state",
            &p("state.json"),
            "-q",
        ])
    };
    assert_eq!(render("a/f.%04d.png").status.code(), Some(0));
    for other in [Some(eyetone::OUTPUT_VERSION + 1), None] {
        match other {
            Some(n) => v["output_version"] = n.into(),
            None => drop(v.as_object_mut().unwrap().remove("output_version")),
        }
        std::fs::write(p("state.json"), serde_json::to_vec(&v).unwrap()).unwrap();
        let o = render("b/f.%04d.png");
        assert_eq!(o.status.code(), Some(1));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("state.json") && err.contains("whose output differs"), "{err}");
        assert!(
            !d.path().join("b").exists() || std::fs::read_dir(d.path().join("b")).unwrap().next().is_none()
        );
    }
}

#[test]
fn a_farm_renders_for_the_display_it_was_planned_for() {
    // `plan --display rec2100-pq`, then `render` with no --bit-depth: the
    // state's display decides (16-bit PQ with cICP), as one map does.
    let d = tempfile::tempdir().unwrap();
    let p = |s: &str| d.path().join(s).to_string_lossy().to_string();
    let input = seq("sunrise");
    let hdr = ["--display", "rec2100-pq", "--input-space", "acescg"];
    let mut map = vec!["map", &input, "-o", "", "--frames", "1-12", "-q"];
    let out = p("map/f.%04d.png");
    map[3] = &out;
    map.extend_from_slice(&hdr);
    eyetone_ok(&map);
    let mut analyze = vec!["analyze", &input, "--stats", "", "--frames", "1-12"];
    let stats = p("s.json");
    analyze[3] = &stats;
    analyze.extend_from_slice(&hdr);
    eyetone_ok(&analyze);
    let state = p("state.json");
    let mut plan = vec!["plan", &stats, "--state", &state];
    plan.extend_from_slice(&hdr);
    eyetone_ok(&plan);
    eyetone_ok(&["render", &input, "-o", &p("farm/f.%04d.png"), "--state", &state, "--frames", "1-12", "-q"]);
    same_tree(&d.path().join("farm"), &d.path().join("map"));
    let png = read_png(&d.path().join("farm/f.0001.png"));
    assert_eq!(png.data.len(), png.width * png.height * 3);
    let r = png::Decoder::new(std::fs::File::open(d.path().join("farm/f.0001.png")).unwrap())
        .read_info()
        .unwrap();
    assert_eq!(r.info().bit_depth, png::BitDepth::Sixteen);
    assert_eq!(r.info().coding_independent_code_points.map(|c| c.transfer_function), Some(16));
}
