//! A minimal SVG line plot (hand-written: three polylines do not justify a
//! plotting crate's compile time in CI).

use std::fmt::Write;

/// One series: a name, a colour and `(x, y)` points.
pub struct Series<'a> {
    /// Legend text.
    pub name: &'a str,
    /// CSS colour.
    pub colour: &'a str,
    /// Points.
    pub points: Vec<(f64, f64)>,
    /// Plot on the right-hand axis.
    pub right_axis: bool,
}

/// Renders series into an SVG document (left axis and right axis scaled separately).
pub fn plot(
    title: &str,
    x_label: &str,
    left_label: &str,
    right_label: &str,
    series: &[Series<'_>],
) -> String {
    let (w, h, m) = (800.0, 400.0, 60.0);
    let xs = series.iter().flat_map(|s| s.points.iter().map(|p| p.0));
    let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    let range = |right: bool| {
        let ys = series.iter().filter(|s| s.right_axis == right).flat_map(|s| s.points.iter().map(|p| p.1));
        let (a, b) = ys
            .filter(|y| y.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| (a.min(y), b.max(y)));
        if a.is_finite() {
            if b > a {
                (a, b)
            } else {
                (a - 1.0, a + 1.0)
            }
        } else {
            (0.0, 1.0)
        }
    };
    let (l0, l1) = range(false);
    let (r0, r1) = range(true);
    let x1 = if x1 > x0 { x1 } else { x0 + 1.0 };
    let px = |x: f64| m + (x - x0) / (x1 - x0) * (w - 2.0 * m);
    let py = |y: f64, a: f64, b: f64| h - m - (y - a) / (b - a) * (h - 2.0 * m);
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">"#
    );
    let _ = write!(
        s,
        r#"<rect width="100%" height="100%" fill="white"/><text x="{}" y="20" text-anchor="middle" font-size="14">{title}</text>"#,
        w / 2.0
    );
    let _ = write!(
        s,
        r#"<line x1="{m}" y1="{}" x2="{}" y2="{}" stroke="black"/><line x1="{m}" y1="{m}" x2="{m}" y2="{}" stroke="black"/><line x1="{}" y1="{m}" x2="{}" y2="{}" stroke="black"/>"#,
        h - m,
        w - m,
        h - m,
        h - m,
        w - m,
        w - m,
        h - m
    );
    for k in 0..=4 {
        let f = k as f64 / 4.0;
        let (yl, yr, xv) = (l0 + f * (l1 - l0), r0 + f * (r1 - r0), x0 + f * (x1 - x0));
        let _ = write!(
            s,
            r#"<text x="{}" y="{}" text-anchor="end">{yl:.1}</text><text x="{}" y="{}">{yr:.1}</text><text x="{}" y="{}" text-anchor="middle">{xv:.2}</text>"#,
            m - 5.0,
            py(yl, l0, l1) + 4.0,
            w - m + 5.0,
            py(yr, r0, r1) + 4.0,
            px(xv),
            h - m + 16.0
        );
    }
    let _ = write!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle">{x_label}</text><text x="15" y="{}" transform="rotate(-90 15 {})" text-anchor="middle">{left_label}</text><text x="{}" y="{}" transform="rotate(90 {} {})" text-anchor="middle">{right_label}</text>"#,
        w / 2.0,
        h - 15.0,
        h / 2.0,
        h / 2.0,
        w - 15.0,
        h / 2.0,
        w - 15.0,
        h / 2.0
    );
    for (i, se) in series.iter().enumerate() {
        let (a, b) = if se.right_axis { (r0, r1) } else { (l0, l1) };
        let pts: Vec<String> = se
            .points
            .iter()
            .filter(|p| p.1.is_finite())
            .map(|&(x, y)| format!("{:.1},{:.1}", px(x), py(y, a, b)))
            .collect();
        let _ = write!(
            s,
            r#"<polyline fill="none" stroke="{}" stroke-width="2" points="{}"/>"#,
            se.colour,
            pts.join(" ")
        );
        let _ = write!(
            s,
            r#"<rect x="{}" y="{}" width="12" height="3" fill="{}"/><text x="{}" y="{}">{}{}</text>"#,
            m + 10.0,
            m + 10.0 + 16.0 * i as f64,
            se.colour,
            m + 28.0,
            m + 15.0 + 16.0 * i as f64,
            se.name,
            if se.right_axis { " (right)" } else { "" }
        );
    }
    s.push_str("</svg>\n");
    s
}
