//! Colour: input spaces, the eye's white, highlights that keep their hue,
//! and display targets, on made charts (the comparison against
//! `colour-science` is scripts/colour-oracle.py, run by .ci/run).

mod util;
use eyetone::{Chromaticities, InputSpace};
use std::path::Path;
use util::*;

/// The chromaticities attribute of a named space, as an EXR stores it.
fn attr(s: InputSpace) -> [f32; 8] {
    let c = s.chromaticities();
    [c.red, c.green, c.blue, c.white]
        .concat()
        .iter()
        .map(|&v| v as f32)
        .collect::<Vec<_>>()
        .try_into()
        .unwrap()
}

/// Greys from 0.02 to 2 (input units, 100 cd/m² each), in 16 columns.
fn greys(x: usize, _: usize) -> (f32, f32, f32) {
    let v = 0.02 * 100f32.powf((x / 8) as f32 / 15.0);
    (v, v, v)
}

/// The largest |R − G| and |G − B| of a PNG, in 8-bit codes.
fn max_tint(p: &Png) -> f64 {
    p.data
        .chunks(p.channels)
        .map(|c| ((c[0] - c[1]).abs()).max((c[1] - c[2]).abs()) * 255.0)
        .fold(0.0, f64::max)
}

fn map_png(input: &Path, out: &Path, extra: &[&str]) -> (Png, String) {
    let mut args = vec!["map", input.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q"];
    args.extend_from_slice(extra);
    let o = eyetone_ok(&args);
    (read_png(out), String::from_utf8_lossy(&o.stderr).into_owned())
}

#[test]
fn a_neutral_is_neutral_from_every_input_space_and_tinted_without_adaptation() {
    let d = tempfile::tempdir().unwrap();
    for s in InputSpace::ALL {
        let exr = d.path().join(format!("{s}.exr"));
        write_exr_in(&exr, (128, 8), Some(attr(s)), greys);
        let (png, stderr) = map_png(&exr, &d.path().join(format!("{s}.png")), &[]);
        assert!(max_tint(&png) <= 1.0, "{s}: a grey comes out tinted by {} codes", max_tint(&png));
        if s != InputSpace::Rec709 {
            assert!(stderr.contains(&format!("read in {s} (the file's own)")), "{s}: {stderr}");
        }
        // Without adaptation the ACES and equal-energy whites show as they are.
        let (none, _) = map_png(&exr, &d.path().join(format!("{s}-none.png")), &["--white-balance", "none"]);
        let tinted = max_tint(&none) > 1.0;
        let d65 = matches!(s, InputSpace::Rec709 | InputSpace::Rec2020 | InputSpace::P3D65);
        assert_eq!(tinted, !d65, "{s} with --white-balance none: tint {}", max_tint(&none));
    }
}

#[test]
fn ap0_and_xyz_files_are_read_in_their_space_and_the_option_wins() {
    let d = tempfile::tempdir().unwrap();
    // A saturated chart in ACES2065-1: its colours are not Rec.709's.
    let chart = |x: usize, _: usize| match x / 16 {
        0 => (0.6, 0.1, 0.05),
        1 => (0.1, 0.5, 0.1),
        2 => (0.05, 0.1, 0.6),
        _ => (0.3, 0.3, 0.3),
    };
    let tagged = d.path().join("ap0.exr");
    let bare = d.path().join("bare.exr");
    write_exr_in(&tagged, (64, 8), Some(attr(InputSpace::Aces2065_1)), chart);
    write_exr_in(&bare, (64, 8), None, chart);
    let out = |n: &str| d.path().join(n);
    map_png(&tagged, &out("tagged.png"), &[]);
    map_png(&bare, &out("bare.png"), &[]);
    let (_, stderr) = map_png(&bare, &out("named.png"), &["--input-space", "ACES - ACES2065-1"]);
    assert!(stderr.contains("read in aces2065-1 (--input-space)"), "{stderr}");
    let bytes = |n: &str| std::fs::read(out(n)).unwrap();
    assert_ne!(bytes("tagged.png"), bytes("bare.png"), "the AP0 attribute is used");
    assert_eq!(bytes("tagged.png"), bytes("named.png"), "--input-space gives what the attribute gives");
    // The option wins over the file's attribute.
    map_png(&tagged, &out("over.png"), &["--input-space", "rec709"]);
    assert_eq!(bytes("over.png"), bytes("bare.png"));
    // The report records the space, its source and the adaptation.
    let (report, _) = map_report(tagged.to_str().unwrap(), &[]);
    let c = &report["frames"][0]["colour"];
    assert_eq!(
        (c["input_space"].as_str(), c["input_source"].as_str()),
        (Some("aces2065-1"), Some("file")),
        "{c}"
    );
    assert_eq!(c["white_balance"], "bradford");
    // XYZ (primaries on y = 0): a red patch stays red, not brown.
    let xyz = d.path().join("xyz.exr");
    let red = Chromaticities::REC709.rgb_to_xyz();
    let r = |i: usize| red[i][0] as f32 * 5.0;
    write_exr_in(&xyz, (16, 8), Some(attr(InputSpace::Xyz)), |_, _| (r(0), r(1), r(2)));
    let (p, _) = map_png(&xyz, &out("xyz.png"), &["--white-balance", "none", "--scotopic", "off"]);
    let (rr, gg, bb) = (p.data[0] * 255.0, p.data[1] * 255.0, p.data[2] * 255.0);
    assert!(rr > 60.0 && gg < 5.0 && bb < 5.0, "Rec.709 red given in XYZ: ({rr}, {gg}, {bb})");
}

#[test]
fn unusable_chromaticities_are_named_and_recorded() {
    let d = tempfile::tempdir().unwrap();
    let exr = d.path().join("flat.exr");
    // Three primaries on one line: no matrix.
    write_exr_in(&exr, (16, 8), Some([0.3, 0.3, 0.4, 0.4, 0.5, 0.5, 0.3127, 0.329]), greys);
    let (png, stderr) = map_png(&exr, &d.path().join("flat.png"), &[]);
    assert!(
        stderr.contains("chromaticities cannot be used") && stderr.contains("read as rec709"),
        "{stderr}"
    );
    assert!(max_tint(&png) <= 1.0);
    let (report, _) = map_report(exr.to_str().unwrap(), &[]);
    assert_eq!(report["frames"][0]["colour"]["input_source"], "unusable");
}

#[test]
fn radiance_greys_are_neutral_and_primaries_lines_are_honoured() {
    let d = tempfile::tempdir().unwrap();
    let grey = |x: usize, _: usize| {
        let v = 0.002 * 100f32.powf((x / 8) as f32 / 15.0);
        [v; 3]
    };
    let plain = d.path().join("plain.hdr");
    write_hdr(&plain, (128, 8), "", grey);
    let (p, stderr) = map_png(&plain, &d.path().join("plain.png"), &[]);
    assert!(max_tint(&p) <= 1.0, "Radiance R = G = B comes out tinted by {}", max_tint(&p));
    assert!(stderr.contains("the format's standard: the file names none"), "{stderr}");
    let (pink, _) = map_png(&plain, &d.path().join("pink.png"), &["--white-balance", "none"]);
    assert!(max_tint(&pink) > 3.0, "equal-energy white unadapted is pink: {}", max_tint(&pink));
    // A PRIMARIES line (Rec.709's with D65) is the file's space.
    let tagged = d.path().join("tagged.hdr");
    write_hdr(&tagged, (128, 8), "PRIMARIES= 0.64 0.33 0.30 0.60 0.15 0.06 0.3127 0.3290", grey);
    let (report, _) = map_report(tagged.to_str().unwrap(), &[]);
    let c = &report["frames"][0]["colour"];
    assert_eq!(
        (c["input_space"].as_str(), c["input_source"].as_str()),
        (Some("rec709"), Some("file")),
        "{c}"
    );
}

/// OkLab (Ottosson 2020) of linear Rec.709 RGB.
fn oklab(c: [f64; 3]) -> [f64; 3] {
    let l = 0.4122214708 * c[0] + 0.5363325363 * c[1] + 0.0514459929 * c[2];
    let m = 0.2119034982 * c[0] + 0.6806995451 * c[1] + 0.1073969566 * c[2];
    let s = 0.0883024619 * c[0] + 0.2817188376 * c[1] + 0.6299787005 * c[2];
    let [l, m, s] = [l, m, s].map(|v| v.max(0.0).cbrt());
    [
        0.2104542553 * l + 0.7936177850 * m - 0.0040720468 * s,
        1.9779984951 * l - 2.4285922050 * m + 0.4505937099 * s,
        0.0259040371 * l + 0.7827717662 * m - 0.8086757660 * s,
    ]
}

/// Mean and p95 OkLab hue difference, degrees, between the frame's colour
/// after the curve's scale and what the display shows, over pixels whose
/// input OkLab chroma is above 0.05 (the measure the hue tables in docs/bench.md use).
fn hue_error(frame: &eyetone::Frame, gamut: eyetone::GamutMapping) -> (f64, f64) {
    use eyetone::internals::config::EffectMode::Off;
    use eyetone::{Config, Effects};
    let mut config =
        Config { effects: Effects { glare: Off, scotopic: Off, acuity: Off }, ..Config::default() };
    config.display.gamut = gamut;
    let an = eyetone::Analyser::new(frame.width, frame.height, 40.0);
    let stats = an.analyse(frame);
    let plan = eyetone::Planner::new(&config, an.view.clone()).plan(&stats, 1.0 / 24.0);
    let img = eyetone::render(frame, &plan);
    let y709 = eyetone::internals::colour::REC709_Y;
    let mut diffs = Vec::new();
    for i in 0..frame.width * frame.height {
        let c = [frame.rgb[0][i], frame.rgb[1][i], frame.rgb[2][i]];
        let lum = (y709[0] * c[0] + y709[1] * c[1] + y709[2] * c[2]) as f64;
        if lum <= 0.0 {
            continue;
        }
        let k = plan.curve.display_value(lum) / lum;
        let want = oklab(c.map(|v| v as f64 * k));
        let got = oklab([0, 1, 2].map(|j| img.rgb[3 * i + j].clamp(0.0, 1.0) as f64));
        if want[1].hypot(want[2]) <= 0.05 {
            continue;
        }
        let d = (got[2].atan2(got[1]) - want[2].atan2(want[1])).to_degrees().abs();
        diffs.push(if d > 180.0 { 360.0 - d } else { d });
    }
    let mean = diffs.iter().sum::<f64>() / diffs.len().max(1) as f64;
    (mean, eyetone::internals::metrics::p95(&mut diffs).unwrap_or(0.0))
}

#[test]
fn highlights_keep_their_hue_where_clipping_each_channel_loses_it() {
    use eyetone::internals::colour::GamutMapping::{Clip, Desaturate, Oklab};
    // An ACEScg chart of saturated patches at 2-8x the white of a grey
    // surround, and the real vase (Radiance) in tests/data/real.
    let d = tempfile::tempdir().unwrap();
    let chart = d.path().join("ap1.exr");
    let hues = [
        (1.0, 0.2, 0.05),
        (1.0, 0.6, 0.05),
        (0.3, 1.0, 0.1),
        (0.1, 0.5, 1.0),
        (0.8, 0.1, 1.0),
        (0.1, 1.0, 0.9),
    ];
    write_exr_in(&chart, (192, 64), Some(attr(InputSpace::Acescg)), |x, y| {
        if !(16..48).contains(&y) {
            return (30.0, 30.0, 30.0);
        }
        let (r, g, b) = hues[x / 32];
        let k = 30.0 * (2.0 + 6.0 * (x % 32) as f32 / 31.0) * (1.0 + (y - 16) as f32 / 32.0);
        (r * k, g * k, b * k)
    });
    let read = |p: &Path| eyetone::read_frame(p, None, &Default::default()).unwrap();
    let vase =
        eyetone::read_frame(&root().join("tests/data/real/vase.exr"), None, &Default::default()).unwrap();
    for (name, frame, mean_max, p95_max) in
        [("ACEScg chart", read(&chart), 2.0, 6.0), ("vase", vase, 2.0, 6.0)]
    {
        let (dm, dp) = hue_error(&frame, Oklab);
        let (lm, lp) = hue_error(&frame, Desaturate);
        let (cm, cp) = hue_error(&frame, Clip);
        println!(
            "{name}: OkLab hue error, degrees: oklab mean {dm:.2} p95 {dp:.2}; desaturate {lm:.2} / {lp:.2}; clip {cm:.2} / {cp:.2}"
        );
        assert!(
            dm < mean_max && dp < p95_max,
            "{name}: the default gamut mapping moves hue {dm:.2} / {dp:.2}"
        );
        assert!(cm > 2.0 * dm || cp > 2.0 * dp, "{name}: clipping should lose more hue: {cm:.2}/{cp:.2}");
    }
}

#[test]
fn hdr_displays_write_cicp_and_flicker_reads_their_light() {
    let d = tempfile::tempdir().unwrap();
    let input = seq("sunrise");
    let run = |display: &str, extra: &[&str]| {
        let out = d.path().join(display).join("f.%04d.png");
        let mut args =
            vec!["map", &input, "-o", out.to_str().unwrap(), "-q", "--frames", "1-24", "--display", display];
        args.extend_from_slice(extra);
        eyetone_ok(&args);
        out
    };
    for (display, cicp, depth) in [
        ("display-p3", [12u8, 13, 0, 1], 8),
        ("rec2100-pq", [9, 16, 0, 1], 16),
        ("rec2100-hlg", [9, 18, 0, 1], 16),
    ] {
        let out = run(display, &[]);
        let first = out.parent().unwrap().join("f.0001.png");
        let r = png::Decoder::new(std::fs::File::open(&first).unwrap()).read_info().unwrap();
        let info = r.info();
        let c = info.coding_independent_code_points.expect("a cICP chunk");
        assert_eq!(
            [
                c.color_primaries,
                c.transfer_function,
                c.matrix_coefficients,
                c.is_video_full_range_image as u8
            ],
            cicp,
            "{display}"
        );
        assert!(info.srgb.is_none(), "{display}: no sRGB chunk");
        assert_eq!(info.bit_depth as u8, depth, "{display}");
        if display != "display-p3" {
            let m = info.mastering_display_color_volume.expect("an mDCV chunk");
            assert_eq!(
                (m.max_luminance, m.min_luminance),
                (1000 * 10_000, 1000),
                "{display}: 1000 cd/m², 10^4"
            );
        }
    }
    // The same display light written as sRGB and as PQ reads as the same
    // L* (a linear curve, no black offset, the same 100 cd/m² peak).
    let same =
        ["--operator", "linear", "--ld-max", "100", "--ld-range", "100", "--glare", "off", "--acuity", "off"];
    let gbf = |out: &Path| {
        let o = eyetone_ok(&["flicker", out.to_str().unwrap()]);
        let text = String::from_utf8_lossy(&o.stdout).into_owned();
        let row = text.lines().find(|l| l.starts_with("| 1 |")).unwrap().to_string();
        row.split('|').nth(3).unwrap().trim().parse::<f64>().unwrap()
    };
    let (s, p, h) =
        (gbf(&run("srgb", &same)), gbf(&run("rec2100-pq", &same)), gbf(&run("rec2100-hlg", &same)));
    assert!((s - p).abs() < 0.02 && (s - h).abs() < 0.02, "GBF_hf sRGB {s}, PQ {p}, HLG {h}");
}

#[test]
fn an_hdr_display_compresses_less() {
    // A room at 30 cd/m² with a window of 30,000: the sRGB display's 100:1
    // squeezes the 1000:1 between them, PQ's 10,000:1 need not.
    let d = tempfile::tempdir().unwrap();
    let exr = d.path().join("window.exr");
    write_exr(&exr, 160, 90, |x, _| if x >= 120 { (3e4, 3e4, 3e4) } else { (30.0, 30.0, 30.0) });
    let ratio = |display: &str| {
        let out = d.path().join(format!("{display}.png"));
        let o = eyetone_ok(&[
            "map",
            exr.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "-q",
            "--display",
            display,
        ]);
        assert!(o.status.success());
        let p = read_png(&out);
        let lum = |x: usize| {
            let v = p.data[(45 * p.width + x) * 3 + 1];
            match display {
                "srgb" => 1.0 + 99.0 * eyetone::internals::colour::srgb_eotf(v),
                _ => 1e4 * eyetone::internals::colour::display::pq_decode(v),
            }
        };
        lum(150) / lum(40)
    };
    let (sdr, hdr) = (ratio("srgb"), ratio("rec2100-pq"));
    assert!(hdr > 3.0 * sdr, "window/room on the display: sRGB {sdr:.1}, PQ {hdr:.1}");
}

#[test]
fn white_balance_and_gamut_options_each_change_what_they_name() {
    let d = tempfile::tempdir().unwrap();
    // An ACES2065-1 chart: a grey ramp, mid colours, and highlights past white.
    let exr = d.path().join("chart.exr");
    write_exr_in(&exr, (96, 16), Some(attr(InputSpace::Aces2065_1)), |x, y| {
        let v = 0.05 + 0.5 * x as f32 / 95.0;
        match y / 4 {
            0 => (v, v, v),
            1 => (1.2, 0.45, 0.15),
            2 => (0.15, 0.6, 1.35),
            _ => (8.0 * v, 1.0 * v, 0.2 * v),
        }
    });
    let run = |name: &str, extra: &[&str]| {
        let mut args = vec!["--scotopic", "off"];
        args.extend_from_slice(extra);
        map_png(&exr, &d.path().join(name), &args)
    };
    let (brad, stderr) = run("bradford.png", &[]);
    // D60 to D65 is a small step: the two transforms part at 16 bits.
    let (brad16, _) = run("bradford16.png", &["--bit-depth", "16"]);
    let (cat02, _) = run("cat02.png", &["--white-balance", "cat02", "--bit-depth", "16"]);
    let (desat, _) = run("desat.png", &["--gamut", "desaturate"]);
    let (clip, _) = run("clip.png", &["--gamut", "clip"]);
    let row = |p: &Png, y: usize| p.data[y * p.width * 3..(y + 4) * p.width * 3].to_vec();
    // Greys: neutral under both transforms; colours: the transforms differ.
    let grey = |p: &Png| Png { data: row(p, 0), height: 4, ..*p };
    assert!(max_tint(&grey(&brad)) <= 1.0 && max_tint(&grey(&cat02)) <= 1.0);
    let differ =
        |a: &Png, b: &Png, y: usize| row(a, y).iter().zip(row(b, y)).filter(|(p, q)| *p != q).count();
    println!(
        "rows 4, 8: {:?} {:?}",
        &brad.data[4 * 96 * 3..4 * 96 * 3 + 3],
        &brad.data[8 * 96 * 3..8 * 96 * 3 + 3]
    );
    assert!(
        differ(&brad16, &cat02, 4) > 0 && differ(&brad16, &cat02, 8) > 0,
        "CAT02 is not Bradford on colours"
    );
    // The gamut options differ only where a colour is past the display.
    assert_eq!(differ(&brad, &desat, 0), 0, "in-gamut greys are not touched");
    assert!(differ(&brad, &desat, 12) > 0 && differ(&brad, &clip, 12) > 0 && differ(&desat, &clip, 12) > 0);
    assert!(stderr.contains("gamut mapping (oklab) moved"), "{stderr}");
    // The report's fraction of moved pixels: the highlight rows at most.
    let (report, _) = map_report(exr.to_str().unwrap(), &[]);
    let f = report["frames"][0]["colour"]["gamut_mapped_fraction"].as_f64().unwrap();
    assert!(f > 0.01 && f <= 0.25 + 1e-9, "gamut mapped fraction {f}");
    let greys = d.path().join("greys.exr");
    write_exr_in(&greys, (128, 8), None, greys_below_white);
    let (report, _) = map_report(greys.to_str().unwrap(), &[]);
    assert_eq!(report["frames"][0]["colour"]["gamut_mapped_fraction"], 0.0);
}

/// Greys that the curve keeps below the display's white.
fn greys_below_white(x: usize, _: usize) -> (f32, f32, f32) {
    let v = 0.02 + 0.1 * x as f32 / 127.0;
    (v, v, v)
}
