//! The shot page (`eyetone report`, `flicker --html`): panels, thumbnails,
//! one row per shot, pass/fail marks, what each metric means, and no URL.

mod util;
use util::*;

fn count(h: &str, needle: &str) -> usize {
    h.matches(needle).count()
}

/// Maps `name` and writes its page with `eyetone report`.
fn page(name: &str, extra: &[&str]) -> (tempfile::TempDir, String) {
    let d = tempfile::tempdir().unwrap();
    let p = |s: &str| d.path().join(s).to_string_lossy().to_string();
    let (input, out, run) = (seq(name), p("out/f.%04d.png"), p("run.json"));
    let mut args = vec!["map", &input, "-o", &out, "-q", "--report", &run];
    args.extend_from_slice(extra);
    eyetone_ok(&args);
    eyetone_ok(&["report", &p("run.json"), "-o", &p("page.html"), "-q"]);
    let html = std::fs::read_to_string(d.path().join("page.html")).unwrap();
    (d, html)
}

#[test]
fn a_run_page_has_three_panels_a_filmstrip_and_one_row_per_shot() {
    let (_d, h) = page("lights-off", &[]);
    assert_eq!(count(&h, "<g class=\"panel\">"), 3, "levels, output L*, effects");
    // Twelve evenly spaced thumbnails. The drop at frame 25 is the eye's
    // (the run's curve explains it), so no frame is worth a "worst" look:
    // GBF_jump is render noise, 0.003 L*.
    assert_eq!(count(&h, "<figure class=\"thumb"), 12);
    assert_eq!(count(&h, "data:image/png;base64,"), 12);
    assert!(!h.contains("worst GBF_jump"), "no worst frame for noise");
    assert_eq!(count(&h, "<tr class=\"shot\">"), 1);
    assert_eq!(count(&h, "class=\"pass\""), 5, "every metric passes on lights-off");
    assert_eq!(count(&h, "class=\"fail\""), 0);
    assert!(h.contains("<a href=\"out/f.0001.png\">"), "thumbnails link to their PNG, relative to the page");
    assert!(h.contains("pattanaik00"), "the run's settings");
    // Nested options a row each by their dotted path, in words, not JSON.
    let settings = &h[h.find("<table class=\"settings\">").unwrap()..];
    let settings = &settings[..settings.find("</table>").unwrap()];
    let row = |k: &str, v: &str| format!("<td class=\"key\">{k}</td><td class=\"key\">{v}</td>");
    assert!(settings.contains(&row("adaptation.model", "pattanaik00")), "{settings}");
    assert!(settings.contains(&row("display.ld_max_cd_m2", "100.0")), "{settings}");
    assert!(settings.contains(&row("adaptation.max_speed_ev_per_s", "–")), "{settings}");
    assert!(!settings.contains("&quot;") && !settings.contains('{'), "no JSON left: {settings}");
    // Each setting once: the fps the run took, not the option's "–" too.
    assert_eq!(count(settings, "<td class=\"key\">fps</td>"), 1, "{settings}");
    assert!(settings.contains(&row("fps", "24")), "{settings}");
    assert!(settings.contains("field of view</td><td class=\"key\">40.0° (Default)"), "{settings}");
    // The colour pipeline: space and its source, white, display, gamut mapping.
    assert!(settings.contains(&row("input space", "rec709 (Assumed), white balance bradford")), "{settings}");
    assert!(settings.contains(&row("display", "srgb (100 cd/m², range 100)")), "{settings}");
    assert!(settings.contains("gamut mapping</td><td class=\"key\">oklab, at most"), "{settings}");
    // The shots, the plots and the filmstrip come first; the settings
    // last, collapsed.
    let at = |needle: &str| h.find(needle).unwrap_or_else(|| panic!("{needle} not in the page"));
    assert!(at("<table class=\"shots\">") < at("<g class=\"panel\">"));
    assert!(at("<g class=\"panel\">") < at("class=\"filmstrip\""));
    assert!(at("class=\"filmstrip\"") < at("<details class=\"settings\"><summary>Settings</summary>"));
    assert!(!h.contains("<details class=\"settings\" open"), "collapsed");
    // Every metric has its definition, unit and limit, in a legend and as
    // its column's tooltip.
    for (name, limit) in [
        ("GBF_hf", "limit 0.5"),
        ("GBF_jump", "limit 1."),
        ("M2 p95", "limit 0.5"),
        ("M3 reversals", "limit 0."),
        ("M4 (JND)", "limit 1."),
    ] {
        let dd = &h[at(&format!("<dt>{name}</dt><dd>"))..];
        let dd = &dd[..dd.find("</dd>").unwrap()];
        assert!(
            dd.contains(limit) && (dd.contains("L*") || dd.contains("JND") || dd.contains("fraction")),
            "{dd}"
        );
        assert!(h.contains(&format!("\">{name}</th>")) && h.contains("<th title=\""), "{name}'s tooltip");
    }
    for url in ["://", "src=\"//", "href=\"//", "<script", "<link", "@import", "url("] {
        assert!(!h.contains(url), "{url} in the page");
    }
    // Self-contained: the thumbnails are real PNGs.
    let at = h.find("data:image/png;base64,").unwrap() + 22;
    assert!(h[at..].starts_with("iVBORw0KGgo"), "a PNG signature");
}

#[test]
fn the_cut_reel_page_has_a_row_per_shot() {
    let (_d, h) = page("cut-reel", &[]);
    assert_eq!(count(&h, "<tr class=\"shot\">"), 14);
}

/// `flicker --html` works for any PNG sequence: without a run report there
/// is no effects panel and no settings from the run; a check that fails
/// marks the metric and shows the worst frame beside the one before it.
#[test]
fn check_html_marks_a_failure_and_shows_the_pair() {
    let (d, _) = page("blink", &[]);
    let out = d.path().join("out");
    // A 6 L*-ish jump on one frame of a static stretch: swap in a brighter copy.
    let (a, b) = (out.join("f.0020.png"), out.join("f.0021.png"));
    let other = tempfile::tempdir().unwrap();
    eyetone_ok(&[
        "map",
        &seq("blink").replace("%04d", "0021"),
        "-o",
        other.path().join("x.png").to_str().unwrap(),
        "-q",
        "--ld-max",
        "60",
    ]);
    std::fs::copy(other.path().join("x.png"), &b).unwrap();
    assert!(a.exists());
    let html_path = d.path().join("check.html");
    let o = eyetone(&[
        "check",
        out.to_str().unwrap(),
        "--input",
        &seq("blink"),
        "--html",
        html_path.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", String::from_utf8_lossy(&o.stderr));
    let h = std::fs::read_to_string(&html_path).unwrap();
    assert!(count(&h, "class=\"fail\"") >= 2, "the metric's cell and the heading");
    assert!(h.contains("Check failed"));
    assert!(h.contains("the frame before") && h.contains("the worst frame"));
    // GBF_hf fails first and has no frame of its own: the pair is the
    // swapped-in frame 21 beside frame 20, not GBF_jump's frame 22.
    assert!(
        h.contains("frame 20 — the frame before") && h.contains("frame 21 — the worst frame"),
        "the pair"
    );
    assert_eq!(count(&h, "<g class=\"panel\">"), 2, "no effects panel without a run report");
    // The pair at the page's full width, one above the other.
    let pair = &h[h.find("<div class=\"pair\">").unwrap()..];
    assert_eq!(count(&pair[..pair.find("</div>").unwrap()], "<figure"), 2);
    assert!(h.contains(".pair img{width:100%"), "full width");
}

/// `report --input` is the sequence measured against: another sequence's
/// frames are refused (they differ in number), and without it the report's
/// input folder is used.
#[test]
fn report_measures_against_its_input() {
    let (d, _) = page("lights-off", &[]);
    let p = |s: &str| d.path().join(s).to_string_lossy().to_string();
    let o = eyetone(&["report", &p("run.json"), "-o", &p("x.html"), "-q", "--input", &seq("flash")]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("input has 48 frames but the output 72"));
    let o = eyetone(&["report", &p("run.json"), "-o", &p("y.html")]);
    assert!(o.status.success());
    assert!(!String::from_utf8_lossy(&o.stderr).contains("cannot be measured"), "the input folder was used");
}

#[test]
fn a_report_from_before_the_decision_values_still_reads() {
    // Written by eyetone at 80b101f, whose decisions had only `reason` and
    // whose frames had no `curve_mode`: the words are read back into values,
    // and written out again unchanged.
    let text = std::fs::read_to_string(root().join("tests/data/report-before-why.json")).unwrap();
    let old: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert!(old["frames"][0]["glare"].get("why").is_none(), "the fixture is from before `why`");
    let report: eyetone::Report = serde_json::from_str(&text).unwrap();
    assert_eq!(report.frames.len(), 4);
    let again = serde_json::to_value(&report).unwrap();
    for (a, b) in old["frames"].as_array().unwrap().iter().zip(again["frames"].as_array().unwrap()) {
        for effect in ["glare", "scotopic", "acuity"] {
            assert_eq!(a[effect]["reason"], b[effect]["reason"], "{effect}");
            assert!(b[effect]["why"].is_object() || b[effect]["why"].is_string(), "{}", b[effect]);
        }
        assert_eq!(a["mode"], b["mode"]);
    }
}

/// A metric that could not be measured says so, and why, with no mark: a
/// shot of one frame, M2 where no pixel held still, M4 without curves.
#[test]
fn a_metric_not_measured_says_why_and_is_not_passed() {
    // Render noise moves every pixel: M2 cannot be measured.
    let (_d, h) = page("noisy-static", &[]);
    let row = &h[h.find("<tr class=\"shot\">").unwrap()..];
    let row = &row[..row.find("</tr>").unwrap()];
    assert!(row.contains("<td class=\"unmeasured\""), "{row}");
    assert!(row.contains("not measured: no pixel held still"), "{row}");
    assert_eq!(count(row, "✓"), 4, "M2 has no mark: {row}");
    assert!(!row.contains(">– "), "no bare dash: {row}");
    // Without a run's report there are no tone curves: M4 is not measured.
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("f.%04d.png");
    eyetone_ok(&["map", &seq("flash"), "-o", out.to_str().unwrap(), "-q"]);
    let page = d.path().join("p.html");
    eyetone_ok(&[
        "flicker",
        out.to_str().unwrap(),
        "--input",
        &seq("flash"),
        "--html",
        page.to_str().unwrap(),
    ]);
    let h = std::fs::read_to_string(&page).unwrap();
    assert!(h.contains("not measured: no tone curves"), "M4");
    // A shot of one frame: nothing to measure, nothing passed.
    let cuts = d.path().join("cuts.txt");
    std::fs::write(&cuts, "48\n").unwrap();
    let page = d.path().join("q.html");
    let cut_out = d.path().join("c/f.%04d.png");
    eyetone_ok(&[
        "map",
        &seq("flash"),
        "-o",
        cut_out.to_str().unwrap(),
        "-q",
        "--cuts",
        cuts.to_str().unwrap(),
    ]);
    let args = [
        "flicker",
        cut_out.to_str().unwrap(),
        "--cuts",
        cuts.to_str().unwrap(),
        "--html",
        page.to_str().unwrap(),
    ];
    eyetone_ok(&args);
    let h = std::fs::read_to_string(&page).unwrap();
    let last = &h[h.rfind("<tr class=\"shot\">").unwrap()..];
    let last = &last[..last.find("</tr>").unwrap()];
    assert!(last.contains("<td>48–48</td>"), "{last}");
    assert_eq!(count(last, "class=\"unmeasured\""), 5, "{last}");
    assert!(last.contains("not measured: a shot of one frame"), "{last}");
    assert_eq!(count(last, "✓") + count(last, "✗"), 0, "{last}");
}

/// A shot shorter than the filmstrip shows every frame.
#[test]
fn a_short_shot_shows_every_frame_in_the_filmstrip() {
    let (_d, h) = page("flash", &["--frames", "1-8"]);
    for n in 1..=8 {
        assert!(h.contains(&format!("<figcaption>frame {n}</figcaption>")), "frame {n} in the strip");
    }
}
