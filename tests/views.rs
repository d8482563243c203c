//! What a file says of itself: a multi-view EXR's default view by name, and
//! a Radiance picture's VIEW line as the field of view (as pcond reads it).

mod util;
use std::path::Path;
use util::*;

/// A stereo EXR: the default view `left` unprefixed (grey 10 cd/m²), and
/// `right.` channels (grey 1000), `multiView` = [left, right].
fn write_stereo(path: &Path) {
    use exr::prelude::*;
    let (w, h) = (64usize, 36usize);
    let plane = |v: f32| FlatSamples::F32(vec![v; w * h]);
    let channels = AnyChannels::sort(
        vec![
            AnyChannel::new("R", plane(10.0)),
            AnyChannel::new("G", plane(10.0)),
            AnyChannel::new("B", plane(10.0)),
            AnyChannel::new("right.R", plane(1000.0)),
            AnyChannel::new("right.G", plane(1000.0)),
            AnyChannel::new("right.B", plane(1000.0)),
        ]
        .into(),
    );
    let mut attrs = LayerAttributes::named("");
    attrs.white_luminance = Some(1.0);
    attrs.multi_view_names = Some(vec![Text::from("left"), Text::from("right")]);
    let layer = Layer::new((w, h), attrs, Encoding::SMALL_LOSSLESS, channels);
    Image::from_layer(layer).write().non_parallel().to_file(path).unwrap();
}

#[test]
fn the_default_view_of_a_stereo_file_is_a_layer_by_its_name() {
    let d = tempfile::tempdir().unwrap();
    let file = d.path().join("stereo.exr");
    write_stereo(&file);
    let read = |layer: Option<&str>| {
        let opts = eyetone::ReadOptions { layer: layer.map(String::from), ..Default::default() };
        eyetone::read_frame(&file, None, &opts).unwrap().rgb[1][0]
    };
    assert_eq!(read(None), 10.0, "the default view");
    assert_eq!(read(Some("left")), 10.0, "the default view by its name");
    assert_eq!(read(Some("right")), 1000.0);
    let o = eyetone(&[
        "map",
        file.to_str().unwrap(),
        "-o",
        d.path().join("x.png").to_str().unwrap(),
        "--layer",
        "middle",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("(default) (view left), right"), "the layers are listed: {err}");
}

/// A flat Radiance picture of `w × h` mid-grey pixels with `view` as its
/// VIEW line (none when empty).
fn write_radiance(path: &Path, view: &str, (w, h): (usize, usize)) {
    let mut b = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n".to_vec();
    if !view.is_empty() {
        b.extend_from_slice(format!("VIEW= {view}\n").as_bytes());
    }
    b.extend_from_slice(format!("\n-Y {h} +X {w}\n").as_bytes());
    for i in 0..w * h {
        let v = 100 + (i % 7) as u8 * 20;
        b.extend_from_slice(&[v, v, v, 0x80]);
    }
    std::fs::write(path, b).unwrap();
}

/// The run's field of view and its source, from `map --report`.
fn view_of(file: &Path, extra: &[&str]) -> (f64, String, String) {
    let (r, err) = map_report(file.to_str().unwrap(), extra);
    let v = &r["view"];
    assert_eq!(v["fov_deg"], r["config"]["fov_deg"], "the run used it");
    (v["fov_deg"].as_f64().unwrap(), v["source"].as_str().unwrap().to_string(), err)
}

#[test]
fn a_radiance_view_line_sets_the_field_of_view_unless_fov_is_given() {
    let d = tempfile::tempdir().unwrap();
    let pic = |name: &str, view: &str| {
        let p = d.path().join(name);
        write_radiance(&p, view, (96, 54));
        p
    };
    // A perspective view: its horizontal angle.
    let (fov, source, err) = view_of(&pic("v.hdr", "-vtv -vp 0 0 0 -vd 0 1 0 -vh 60 -vv 36"), &[]);
    assert_eq!((fov, source.as_str()), (60.0, "file"));
    assert!(err.contains("the field of view is the picture's own, 60.0°") && err.contains("-vh 60"), "{err}");
    // An angular fisheye of 182°: pcond lays the angle on the tangent plane
    // (|hvec| = 182° in radians), a 115.6° perspective grid, not 40°.
    let (fov, source, _) = view_of(&pic("a.hdr", "-vta -vv 182 -vh 182"), &[]);
    assert_eq!(source, "file");
    assert!((fov - 2.0 * (182f64.to_radians() / 2.0).atan().to_degrees()).abs() < 1e-9, "{fov}");
    assert!((fov - 115.6).abs() < 0.1, "{fov}");
    // Later options win, as in Radiance.
    let (fov, _, _) = view_of(&pic("two.hdr", "-vtv -vh 20\nVIEW= -vh 30"), &[]);
    assert_eq!(fov, 30.0);
    // --fov wins over the file; no VIEW line keeps the default.
    assert_eq!(view_of(&pic("o.hdr", "-vtv -vh 60"), &["--fov", "50"]).0, 50.0);
    assert_eq!(view_of(&pic("o.hdr", "-vtv -vh 60"), &["--fov", "50"]).1, "option");
    let (fov, source, err) = view_of(&pic("none.hdr", ""), &[]);
    assert_eq!((fov, source.as_str()), (40.0, "default"));
    assert!(!err.contains("field of view"), "{err}");
    // A parallel view has no angle: the default, and the file's view noted.
    assert_eq!(view_of(&pic("l.hdr", "-vtl -vh 5"), &[]).1, "default");
}
