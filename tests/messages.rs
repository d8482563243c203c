//! Messages a user acts on: each names the thing, the value and the way
//! out (the sequence's range, the limit in the user's units, the option,
//! the path and the operation that failed).

mod util;
use util::*;

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn pngs_in(dir: &std::path::Path) -> usize {
    std::fs::read_dir(dir)
        .map_or(0, |r| r.flatten().filter(|e| e.path().extension().is_some_and(|x| x == "png")).count())
}

#[test]
fn a_frame_range_outside_the_sequence_names_the_sequences_frames() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("f.%04d.png");
    let o = eyetone(&["map", &seq("lights-off"), "-o", out.to_str().unwrap(), "-q", "--frames", "100-200"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("no frames inside the range 100-200; the sequence holds frames 1-72"),
        "{}",
        stderr(&o)
    );
    // A range that reaches past the end maps what there is, and says so.
    let o = eyetone(&["map", &seq("lights-off"), "-o", out.to_str().unwrap(), "-q", "--frames", "60-100"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains(
            "--frames 60-100 reaches past the sequence, which ends at frame 72: mapped the 13 frames 60-72"
        ),
        "{}",
        stderr(&o)
    );
    assert_eq!(pngs_in(d.path()), 13);
    // Inside the sequence: no note.
    let o = eyetone(&["map", &seq("lights-off"), "-o", out.to_str().unwrap(), "-q", "--frames", "10-20"]);
    assert!(!stderr(&o).contains("reaches past"), "{}", stderr(&o));
}

#[test]
fn a_memory_limit_is_said_in_the_units_given() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("f.%04d.png");
    let o = eyetone(&[
        "map",
        &seq("lights-off"),
        "-o",
        out.to_str().unwrap(),
        "-q",
        "--memory-limit",
        "1",
        "--threads",
        "2",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    // 24 MiB of program, 4 frames of 160 x 90 with their files, 2 threads' rows.
    assert!(
        e.contains("a run of 160 x 90 frames needs about 25 MB (4 frame(s) in flight on 2 thread(s))"),
        "{e}"
    );
    assert!(e.contains("over the memory limit of 1 MB; raise --memory-limit MB, or run fewer frames"), "{e}");
    assert!(!e.contains(" 0 MB"), "{e}");
}

#[test]
fn a_negative_value_is_checked_not_taken_for_a_flag() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("f.%04d.png");
    for (flag, says) in
        [("--fov", "--fov must be in (0, 180) degrees"), ("--ld-max", "--ld-max must be a positive")]
    {
        let o = eyetone(&["map", &seq("flash"), "-o", out.to_str().unwrap(), "-q", flag, "-5"]);
        assert_eq!(o.status.code(), Some(2), "{flag}: {}", stderr(&o));
        assert!(stderr(&o).contains(says) && stderr(&o).contains("got -5"), "{flag}: {}", stderr(&o));
        assert!(!stderr(&o).contains("'-- -5'"), "{}", stderr(&o));
    }
}

#[test]
fn a_missing_cuts_file_is_named_as_the_cuts_file() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("f.%04d.png");
    let o = eyetone(&["map", &seq("flash"), "-o", out.to_str().unwrap(), "-q", "--cuts", "no-such-cuts.txt"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("the --cuts file no-such-cuts.txt: No such file"), "{}", stderr(&o));
}

#[test]
fn an_unwritable_report_fails_before_any_frame_is_rendered() {
    let d = tempfile::tempdir().unwrap();
    let blocker = d.path().join("file");
    std::fs::write(&blocker, b"x").unwrap();
    let out = d.path().join("out/f.%04d.png");
    let report = blocker.join("run.json");
    let o = eyetone(&[
        "map",
        &seq("flash"),
        "-o",
        out.to_str().unwrap(),
        "-q",
        "--report",
        report.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains("cannot write the --report file")
            && e.contains("file/run.json")
            && e.contains("nothing was rendered"),
        "{e}"
    );
    assert_eq!(pngs_in(&d.path().join("out")), 0, "no PNG was written");
}

#[test]
fn an_output_that_cannot_be_made_says_which_folder_and_why() {
    let d = tempfile::tempdir().unwrap();
    // A file where the output's folder should be.
    let blocker = d.path().join("taken");
    std::fs::write(&blocker, b"x").unwrap();
    let out = blocker.join("sub/f.%04d.png");
    let o = eyetone(&["map", &seq("flash"), "-o", out.to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.contains("cannot create the output folder") && e.contains("is in the way"), "{e}");
    // A read-only folder (root ignores permissions: then there is nothing to refuse).
    let ro = d.path().join("ro");
    std::fs::create_dir(&ro).unwrap();
    std::fs::set_permissions(&ro, std::os::unix::fs::PermissionsExt::from_mode(0o555)).unwrap();
    if std::fs::write(ro.join("probe"), b"x").is_err() {
        let o = eyetone(&["map", &seq("flash"), "-o", ro.join("sub/f.%04d.png").to_str().unwrap(), "-q"]);
        assert_eq!(o.status.code(), Some(1));
        let e = stderr(&o);
        assert!(e.contains("ro/sub: cannot create the output folder") && e.contains("not writable"), "{e}");
    } else {
        eprintln!("not run: this user (root) can write into a read-only folder");
    }
}

#[test]
fn a_plan_names_the_option_that_differs() {
    let d = tempfile::tempdir().unwrap();
    let (stats, state) = (d.path().join("s.json"), d.path().join("state.json"));
    eyetone_ok(&["analyze", &seq("flash"), "--stats", stats.to_str().unwrap(), "--fov", "60"]);
    let o = eyetone(&["plan", stats.to_str().unwrap(), "--state", state.to_str().unwrap(), "--fov", "40"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("analysed with another field of view (60° against 40°)"), "{}", stderr(&o));
}

#[test]
fn the_summary_says_what_its_terms_mean_and_a_rate_of_few_digits() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("f.%04d.png");
    let o = eyetone_ok(&["map", &seq("lights-off"), "-o", out.to_str().unwrap()]);
    let e = stderr(&o);
    assert!(e.contains("wrote 72 frames to"), "{e}");
    assert!(e.contains("mapped linearly (their scene fits the display, or the histogram gave up)"), "{e}");
    assert!(e.contains("identical to the one before, not decoded again"), "{e}");
    assert!(!e.contains("fallback(s)") && !e.contains("held frame(s)"), "{e}");
}

#[test]
fn a_single_files_digits_are_no_frame_number() {
    let d = tempfile::tempdir().unwrap();
    let file = d.path().join("Rec709_YC.exr");
    std::fs::copy(seq("flash").replace("%04d", "0003"), &file).unwrap();
    let (r, _) = map_report(file.to_str().unwrap(), &[]);
    let out = d.path().join("o.png");
    assert!(r["frames"][0]["frame"].is_null(), "{}", r["frames"][0]["frame"]);
    // A message about it names the file, and no frame 709.
    std::fs::write(&file, b"v/1\x01 not an exr").unwrap();
    let o = eyetone(&["map", file.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("Rec709_YC.exr") && !stderr(&o).contains("709:") && !stderr(&o).contains("frame"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn gaps_size_changes_and_unwritable_outputs_are_clear_errors() {
    let d = tempfile::tempdir().unwrap();
    for n in [1, 2, 4, 5] {
        write_exr(&d.path().join(format!("g.{n:04}.exr")), 16, 8, |x, _| (1.0 + x as f32, 1.0, 1.0));
    }
    let pat = d.path().join("g.%04d.exr");
    let out = d.path().join("o/f.%04d.png");
    let r = eyetone(&["map", pat.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q"]);
    assert_eq!(r.status.code(), Some(1));
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(e.contains("frame 3 is missing") && e.contains("pass --allow-gaps"), "{e}");
    eyetone_ok(&["map", pat.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q", "--allow-gaps"]);
    assert_eq!(pngs(&d.path().join("o")).len(), 4);
    // A frame of another size.
    write_exr(&d.path().join("g.0003.exr"), 8, 8, |_, _| (1.0, 1.0, 1.0));
    let r =
        eyetone(&["map", pat.to_str().unwrap(), "-o", d.path().join("p/f.%04d.png").to_str().unwrap(), "-q"]);
    assert_eq!(r.status.code(), Some(1));
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(e.contains("g.0003.exr") && e.contains("8 x 8"), "{e}");
    // An output folder that cannot exist (under a regular file).
    std::fs::write(d.path().join("file"), b"x").unwrap();
    let r = eyetone(&[
        "map",
        pat.to_str().unwrap(),
        "-o",
        d.path().join("file/f.%04d.png").to_str().unwrap(),
        "-q",
        "--allow-gaps",
    ]);
    assert_eq!(r.status.code(), Some(1));
    assert!(!String::from_utf8_lossy(&r.stderr).contains("panicked"));
}
