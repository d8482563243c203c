//! End-to-end tests of the `eyetone` binary on the shipped sequences.

mod util;
use util::*;

#[test]
fn maps_a_shipped_sequence_to_numbered_pngs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("frame.%04d.png");
    let report = dir.path().join("run.json");
    eyetone_ok(&[
        "map",
        &seq("lights-off"),
        "-o",
        out.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    let files = pngs(dir.path());
    assert_eq!(files.len(), 72);
    assert!(files[0].ends_with("frame.0001.png") && files[71].ends_with("frame.0072.png"));
    let p = read_png(&files[0]);
    assert_eq!((p.width, p.height, p.channels), (160, 90, 3));
    // No temporary files left behind (the resume checkpoint and journal
    // stay, on purpose, named after the output pattern).
    assert!(dir.path().join(".frame.####.png.eyetone-checkpoint.json").exists());
    assert!(dir.path().join(".frame.####.png.eyetone-frames.jsonl").exists());
    assert!(std::fs::read_dir(dir.path()).unwrap().all(|e| {
        let name = e.unwrap().file_name().to_string_lossy().to_string();
        is_resume_file(&name) || !name.starts_with('.')
    }));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(r["frames"].as_array().unwrap().len(), 72);
    assert_eq!(r["frames"][0]["frame"], 1);
    assert!(r["frames"][0]["times"]["decode_ms"].as_f64().unwrap() > 0.0);
}

#[test]
fn frame_ranges_hash_patterns_and_16_bit() {
    let dir = tempfile::tempdir().unwrap();
    let hash_in = seq("flash").replace("%04d", "####");
    let out = dir.path().join("f.####.png");
    eyetone_ok(&[
        "map",
        &hash_in,
        "-o",
        out.to_str().unwrap(),
        "--frames",
        "10-14",
        "--bit-depth",
        "16",
        "-q",
    ]);
    let files = pngs(dir.path());
    let names: Vec<String> =
        files.iter().map(|p| p.file_name().unwrap().to_string_lossy().to_string()).collect();
    assert_eq!(names, ["f.0010.png", "f.0011.png", "f.0012.png", "f.0013.png", "f.0014.png"]);
    let p = read_png(&files[0]);
    // 16-bit samples are not all multiples of 257 (i.e. not widened 8-bit).
    assert!(p.data.iter().any(|v| !((v * 65535.0).round() as u32).is_multiple_of(257)));
}

#[test]
fn a_scene_that_fits_the_display_is_the_exact_linear_fallback() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("fits.exr");
    // 2 … 50 cd/m²: 25:1 fits the 100:1 display.
    write_exr(&input, 64, 32, |x, _| {
        let v = 2.0 * 25f32.powf(x as f32 / 63.0);
        (v, v, v)
    });
    let out = dir.path().join("fits.png");
    let report = dir.path().join("r.json");
    eyetone_ok(&[
        "map",
        input.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--ceiling",
        "linear",
        "--adaptation",
        "none",
        "--glare",
        "off",
        "--scotopic",
        "off",
        "--acuity",
        "off",
        "--report",
        report.to_str().unwrap(),
    ]);
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(r["frames"][0]["mode"], "linear_fits");
    assert_eq!(r["frames"][0]["fallback"], true);
    let lwa = r["frames"][0]["target_cd_m2"].as_f64().unwrap();
    let p = read_png(&out);
    for x in [0usize, 20, 40, 63] {
        let lw = (2.0 * 25f32.powf(x as f32 / 63.0)) as f64;
        // Ld = Lw · Lmid / Lwa, display value Ld / Ldmax, then sRGB.
        let want = (eyetone::internals::colour::srgb_oetf(lw * 10.0 / lwa / 100.0) * 255.0).round() / 255.0;
        assert!((p.data[x * 3] - want).abs() < 1e-9, "x {x}: {} vs {want}", p.data[x * 3]);
    }
}

#[test]
fn the_histogram_operator_is_monotone_in_world_luminance() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("f.%04d.png");
    let report = dir.path().join("r.json");
    eyetone_ok(&[
        "map",
        &seq("night-street"),
        "-o",
        out.to_str().unwrap(),
        "--frames",
        "1-2",
        "--adaptation",
        "none",
        "--glare",
        "off",
        "--acuity",
        "off",
        "--scotopic",
        "off",
        "--ceiling",
        "linear",
        "--report",
        report.to_str().unwrap(),
    ]);
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(r["frames"][0]["mode"], "histogram");
    let curve: Vec<f64> =
        r["frames"][0]["curve"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert!(curve.windows(2).all(|w| w[1] >= w[0]), "curve not monotone");
    // Pixel level: sort by input luminance; output luminance never falls by more than one code.
    let frame = eyetone::read_frame(
        &root().join("sequences/night-street/frame.0001.exr"),
        Some(1),
        &eyetone::ReadOptions::default(),
    )
    .unwrap();
    let png = read_png(&dir.path().join("f.0001.png"));
    let lum = png_luminance(&png);
    // Saturated pixels whose brightest channel clipped at white lose luminance
    // by design (chromaticity kept, then clipped): leave them out.
    let mut idx: Vec<usize> =
        (0..lum.len()).filter(|&i| png.data[i * 3..i * 3 + 3].iter().all(|&v| v < 0.999)).collect();
    assert!(idx.len() > lum.len() / 2);
    idx.sort_by(|&a, &b| frame.lum_cd_m2[a].partial_cmp(&frame.lum_cd_m2[b]).unwrap());
    let mut max_seen = 0.0f64;
    for &i in &idx {
        assert!(
            lum[i] >= max_seen * 0.97 - 2e-3,
            "brighter world pixel mapped darker: {} < {}",
            lum[i],
            max_seen
        );
        max_seen = max_seen.max(lum[i]);
    }
}

#[test]
fn exit_codes_and_messages() {
    // Usage error: 2.
    let out = eyetone(&["map"]);
    assert_eq!(out.status.code(), Some(2));
    let out = eyetone(&["map", &seq("flash"), "-o", "/tmp/x.png", "--fov", "200"]);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--fov must be in (0, 180)"));
    // Bad input: 1, naming the file and frame.
    let dir = tempfile::tempdir().unwrap();
    for n in 1..=3 {
        write_exr(&dir.path().join(format!("s.{n:04}.exr")), 8, 8, |_, _| (1.0, 1.0, 1.0));
    }
    std::fs::write(dir.path().join("s.0002.exr"), b"v/1\x01 not really an exr").unwrap();
    let pat = dir.path().join("s.%04d.exr");
    let o = dir.path().join("o.%04d.png");
    let out = eyetone(&["map", pat.to_str().unwrap(), "-o", o.to_str().unwrap(), "-q"]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("s.0002.exr") && err.contains("frame 2"), "{err}");
    // Several frames into one file without a number: refused.
    let out = eyetone(&["map", pat.to_str().unwrap(), "-o", dir.path().join("one.png").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    // Output over the input: refused.
    let out = eyetone(&["map", pat.to_str().unwrap(), "-o", pat.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("would overwrite an input frame"));
    // --help teaches.
    let out = eyetone(&["map", "--help"]);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("--nits-per-unit"));
}

#[test]
fn flicker_says_which_flags_supply_what_it_could_not_measure() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("f.%04d.png").to_string_lossy().to_string();
    eyetone_ok(&["map", &seq("blink"), "-o", &out, "-q"]);
    let r = eyetone(&["flicker", &out]);
    assert!(r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("light level is unknown (give --input or --report)"), "{err}");
    assert!(err.contains("without --input, static pixels"), "{err}");
    // With the input, neither note.
    let r = eyetone(&["flicker", &out, "--input", &seq("blink")]);
    assert!(!String::from_utf8_lossy(&r.stderr).contains("note:"), "{}", String::from_utf8_lossy(&r.stderr));
}

/// The README's order: two runs into one folder, then `report` from
/// another folder. Each run keeps its own checkpoint and journal, and the
/// page measures exactly the run's pattern, found from anywhere.
#[test]
fn a_report_opens_from_any_folder_after_two_runs_into_one() {
    let d = tempfile::tempdir().unwrap();
    let run = |args: &[&str]| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_eyetone"))
            .args(args)
            .current_dir(d.path())
            .output()
            .unwrap();
        assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
        o
    };
    let input = seq("lights-off");
    run(&["map", &input, "-o", "out/lights-off/frame.%04d.png", "--report", "out/lights-off.json", "-q"]);
    run(&[
        "map",
        &input,
        "-o",
        "out/lights-off/f.%04d.png",
        "--report",
        "lights-off.json",
        "-q",
        "--operator",
        "linear",
    ]);
    let folder = d.path().join("out/lights-off");
    for name in ["frame", "f"] {
        assert!(
            folder.join(format!(".{name}.####.png.eyetone-checkpoint.json")).exists(),
            "{name}'s checkpoint"
        );
    }
    let r: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.path().join("lights-off.json")).unwrap()).unwrap();
    assert!(std::path::Path::new(r["output"].as_str().unwrap()).is_absolute(), "{}", r["output"]);
    assert!(r["output"].as_str().unwrap().ends_with("out/lights-off/f.####.png"), "{}", r["output"]);
    assert!(std::path::Path::new(r["frames"][0]["output"].as_str().unwrap()).is_absolute());
    // From another folder: the page of the second run, the linear one.
    let elsewhere = tempfile::tempdir().unwrap();
    let page = elsewhere.path().join("page.html");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_eyetone"))
        .args([
            "report",
            d.path().join("lights-off.json").to_str().unwrap(),
            "-o",
            page.to_str().unwrap(),
            "-q",
        ])
        .current_dir(elsewhere.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!String::from_utf8_lossy(&o.stderr).contains("cannot be measured"), "the input was found");
    let h = std::fs::read_to_string(&page).unwrap();
    assert!(h.contains("<td class=\"key\">operator</td><td class=\"key\">linear</td>"));
    assert!(h.contains("f.0001.png") && !h.contains("frame.0001.png"), "the run's own frames");
    // A report whose folder moved with its frames (relative paths, as an
    // older eyetone wrote them) is read relative to the report.
    let mut old = r.clone();
    old.as_object_mut().unwrap().remove("output");
    old.as_object_mut().unwrap().remove("input");
    for f in old["frames"].as_array_mut().unwrap() {
        f["output"] = "out/lights-off/f.0001.png".into();
        f["input"] = "nowhere/frame.0001.exr".into();
    }
    std::fs::write(d.path().join("old.json"), serde_json::to_vec(&old).unwrap()).unwrap();
    std::fs::remove_file(folder.join("frame.0001.png")).unwrap();
    for k in 2..=72 {
        std::fs::remove_file(folder.join(format!("frame.{k:04}.png"))).unwrap();
    }
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_eyetone"))
        .args(["report", d.path().join("old.json").to_str().unwrap(), "-o", page.to_str().unwrap(), "-q"])
        .current_dir(elsewhere.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// `--human` is the defaults (the effects on auto, as pcond's -h), and
/// overrides an effect turned off beside it.
#[test]
fn human_is_the_defaults_and_overrides_an_effect_turned_off() {
    let d = tempfile::tempdir().unwrap();
    let input = seq("night-street");
    let hashes = |name: &str, extra: &[&str]| -> Vec<Vec<u8>> {
        let out = d.path().join(name).join("f.%04d.png");
        let mut args = vec!["map", input.as_str(), "-o", out.to_str().unwrap(), "-q"];
        args.extend_from_slice(extra);
        eyetone_ok(&args);
        pngs(&d.path().join(name)).iter().map(|p| std::fs::read(p).unwrap()).collect()
    };
    let default = hashes("default", &[]);
    assert_eq!(hashes("human-off", &["--human", "--glare", "off"]), default);
    assert_ne!(hashes("glare-off", &["--glare", "off"]), default, "glare runs on night-street");
}
