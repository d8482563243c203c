//! SVG time plots: panels stacked on one shared time axis, each with its own
//! labelled y axis and round-numbered ticks, and cuts drawn across all of
//! them. Hand-written: a few polylines do not justify a plotting crate's
//! compile time in CI.

use std::fmt::Write;

/// One series: a name, a colour and `(x, y)` points.
pub struct Series<'a> {
    /// Legend text.
    pub name: &'a str,
    /// CSS colour.
    pub colour: &'a str,
    /// Points (non-finite `y` are left out).
    pub points: Vec<(f64, f64)>,
}

/// One panel: its y axis and the series drawn on it.
pub struct Panel<'a> {
    /// The y axis' label, with its unit.
    pub y_label: &'a str,
    /// A fixed y range, or `None` to fit the data.
    pub y_range: Option<(f64, f64)>,
    /// The series.
    pub series: Vec<Series<'a>>,
}

/// Round tick values covering `[a, b]` (1, 2 or 5 times a power of ten apart).
pub fn ticks(a: f64, b: f64, at_most: usize) -> Vec<f64> {
    if !(b > a) || !a.is_finite() || !b.is_finite() {
        return vec![a];
    }
    let raw = (b - a) / at_most.max(1) as f64;
    let p = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * p).find(|s| *s >= raw).unwrap_or(10.0 * p);
    let first = (a / step).ceil() as i64;
    let last = (b / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

fn tick_label(v: f64, step: f64) -> String {
    let digits = if step >= 1.0 { 0 } else { (-step.log10().floor()) as usize };
    format!("{v:.digits$}")
}

/// The range of a panel's values with a 5 % margin (±1 around a constant).
fn data_range(p: &Panel<'_>) -> (f64, f64) {
    let ys = p.series.iter().flat_map(|s| s.points.iter().map(|q| q.1)).filter(|y| y.is_finite());
    let (a, b) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| (a.min(y), b.max(y)));
    match (a.is_finite(), b > a) {
        (true, true) => (a - 0.05 * (b - a), b + 0.05 * (b - a)),
        (true, false) => (a - 1.0, a + 1.0),
        _ => (0.0, 1.0),
    }
}

/// Renders `panels` stacked on one time axis, with a vertical line at each
/// of `marks` (cuts, in x units).
pub fn panels(title: &str, x_label: &str, panels: &[Panel<'_>], marks: &[f64]) -> String {
    let (w, ph, left, right, top, gap) = (820.0, 180.0, 70.0, 20.0, 48.0, 40.0);
    let height = top + panels.len() as f64 * (ph + gap) + 30.0;
    let xs = panels.iter().flat_map(|p| p.series.iter().flat_map(|s| s.points.iter().map(|q| q.0)));
    let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    let (x0, x1) = if x0.is_finite() && x1 > x0 { (x0, x1) } else { (0.0, 1.0) };
    let px = |x: f64| left + (x - x0) / (x1 - x0) * (w - left - right);
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{height}" font-family="sans-serif" font-size="12"><rect width="100%" height="100%" fill="white"/><text x="{}" y="20" text-anchor="middle" font-size="14">{title}</text>"#,
        w / 2.0
    );
    let xt = ticks(x0, x1, 10);
    let xstep = if xt.len() > 1 { xt[1] - xt[0] } else { 1.0 };
    for (k, p) in panels.iter().enumerate() {
        let y_top = top + k as f64 * (ph + gap);
        let (y0, y1) = p.y_range.unwrap_or_else(|| data_range(p));
        let py = |y: f64| y_top + ph - (y - y0) / (y1 - y0) * ph;
        let _ = write!(
            s,
            r##"<g class="panel"><rect x="{left}" y="{y_top}" width="{}" height="{ph}" fill="none" stroke="#444"/>"##,
            w - left - right
        );
        let yt = ticks(y0, y1, 5);
        let ystep = if yt.len() > 1 { yt[1] - yt[0] } else { 1.0 };
        for &v in &yt {
            let _ = write!(
                s,
                r##"<line x1="{left}" x2="{}" y1="{y:.1}" y2="{y:.1}" stroke="#ddd"/><text x="{}" y="{:.1}" text-anchor="end">{}</text>"##,
                w - right,
                left - 5.0,
                py(v) + 4.0,
                tick_label(v, ystep),
                y = py(v)
            );
        }
        for &v in &xt {
            let _ = write!(
                s,
                r##"<line x1="{x:.1}" x2="{x:.1}" y1="{y_top}" y2="{}" stroke="#eee"/>"##,
                y_top + ph,
                x = px(v)
            );
        }
        for &m in marks {
            let _ = write!(
                s,
                r##"<line x1="{x:.1}" x2="{x:.1}" y1="{y_top}" y2="{}" stroke="#999" stroke-dasharray="4 3"/>"##,
                y_top + ph,
                x = px(m)
            );
        }
        let _ = write!(
            s,
            r#"<text x="16" y="{c}" transform="rotate(-90 16 {c})" text-anchor="middle">{}</text>"#,
            p.y_label,
            c = y_top + ph / 2.0
        );
        let mut legend_x = left + 8.0;
        for se in &p.series {
            let pts: Vec<String> = se
                .points
                .iter()
                .filter(|q| q.1.is_finite())
                .map(|&(x, y)| format!("{:.1},{:.1}", px(x), py(y.clamp(y0, y1))))
                .collect();
            let _ = write!(
                s,
                r#"<polyline fill="none" stroke="{}" stroke-width="2" points="{}"/><rect x="{legend_x}" y="{}" width="14" height="3" fill="{}"/><text x="{}" y="{}">{}</text>"#,
                se.colour,
                pts.join(" "),
                y_top - 9.0,
                se.colour,
                legend_x + 18.0,
                y_top - 5.0,
                se.name
            );
            legend_x += 26.0 + 7.0 * se.name.len() as f64;
        }
        s.push_str("</g>");
        // Time ticks under every panel: they share the axis.
        for &v in &xt {
            let _ = write!(
                s,
                r#"<text x="{:.1}" y="{}" text-anchor="middle">{}</text>"#,
                px(v),
                y_top + ph + 14.0,
                tick_label(v, xstep)
            );
        }
    }
    let centre = (left + w - right) / 2.0;
    let _ =
        writeln!(s, r#"<text x="{centre}" y="{}" text-anchor="middle">{x_label}</text></svg>"#, height - 6.0);
    s
}

/// The time panels of a measured sequence, on one axis: input level and
/// the eye's adaptation (cones, rods) in log10 cd/m² where they are known,
/// output mean L*, and with a run's report the effects' strengths with its
/// linear fallbacks; with the cut times. Each series keeps the lowest and
/// highest of every `step` points ([`thin`]).
pub fn time_panels(
    r: &super::FlickerReport,
    run: Option<&crate::report::Report>,
    step: usize,
) -> (Vec<Panel<'static>>, Vec<f64>) {
    let t = |i: usize| i as f64 / r.fps;
    let log10 = |ev: f64| ev * std::f64::consts::LN_2 / std::f64::consts::LN_10;
    let series = |name, colour, f: &dyn Fn(usize) -> Option<f64>| Series {
        name,
        colour,
        points: thin((0..r.frames.len()).filter_map(|i| f(i).map(|v| (t(i), v))).collect(), step),
    };
    let m = &r.frames;
    let mut level = vec![
        series("input log-mean", "#1f77b4", &|i| m[i].input_key_ev.map(log10)),
        series("eye's adaptation", "#2ca02c", &|i| m[i].adaptation_ev.map(log10)),
        series("cones", "#9467bd", &|i| m[i].cone_ev.map(log10)),
        series("rods", "#8c564b", &|i| m[i].rod_ev.map(log10)),
    ];
    level.retain(|s| !s.points.is_empty());
    let mut list = Vec::new();
    if !level.is_empty() {
        list.push(Panel { y_label: "log10 cd/m²", y_range: None, series: level });
    }
    list.push(Panel {
        y_label: "output mean L*",
        y_range: Some((0.0, 100.0)),
        series: vec![series("output mean L*", "#d62728", &|i| Some(m[i].mean_lstar))],
    });
    if let Some(f) = run.map(|r| &r.frames).filter(|f| f.len() == m.len()) {
        // Offset a little, so lines at full strength do not hide each other.
        let on = |ran: bool, s: f64| Some(if ran { s } else { 0.0 });
        list.push(Panel {
            y_label: "effects (strength)",
            y_range: Some((0.0, 1.1)),
            series: vec![
                series("glare", "#ff7f0e", &|i| on(f[i].glare.ran, f[i].glare.strength)),
                series("colour loss", "#17becf", &|i| on(f[i].scotopic.ran, f[i].scotopic.strength * 0.97)),
                series("acuity", "#7f7f7f", &|i| on(f[i].acuity.ran, f[i].acuity.strength * 0.94)),
                series("linear fallback", "#000000", &|i| Some(if f[i].fallback { 1.05 } else { 0.0 })),
            ],
        });
    }
    let cuts = m.iter().enumerate().filter(|(_, f)| f.cut).map(|(i, _)| t(i)).collect();
    (list, cuts)
}

/// `points` thinned to the lowest and highest of every `step` in a row
/// (kept in time order), so a one-frame spike survives; unchanged when
/// `step` is 1.
pub fn thin(points: Vec<(f64, f64)>, step: usize) -> Vec<(f64, f64)> {
    if step <= 1 {
        return points;
    }
    let mut out = Vec::with_capacity(2 * points.len().div_ceil(step));
    for bucket in points.chunks(step) {
        let lo = bucket.iter().min_by(|a, b| a.1.total_cmp(&b.1)).copied();
        let hi = bucket.iter().max_by(|a, b| a.1.total_cmp(&b.1)).copied();
        if let (Some(lo), Some(hi)) = (lo, hi) {
            let (a, b) = if lo.0 <= hi.0 { (lo, hi) } else { (hi, lo) };
            out.push(a);
            if b != a {
                out.push(b);
            }
        }
    }
    out
}

/// `flicker --plot`: the [`time_panels`] of a measured sequence, every point.
pub fn flicker_plot(r: &super::FlickerReport, title: &str) -> String {
    let (list, cuts) = time_panels(r, None, 1);
    panels(title, "time (s)", &list, &cuts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thinning_keeps_a_one_frame_spike() {
        let mut p: Vec<(f64, f64)> = (0..10_000).map(|i| (i as f64, 50.0)).collect();
        p[4321].1 = 90.0;
        let thinned = thin(p, 13);
        assert!(thinned.len() <= 2 * 10_000usize.div_ceil(13));
        assert!(thinned.contains(&(4321.0, 90.0)));
        assert!(thinned.windows(2).all(|w| w[0].0 < w[1].0), "time order");
    }

    #[test]
    fn ticks_are_round_and_cover_the_range() {
        assert_eq!(ticks(0.0, 3.0, 6), vec![0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0]);
        assert_eq!(ticks(-7.3, 2.1, 5), vec![-6.0, -4.0, -2.0, 0.0, 2.0]);
        assert_eq!(tick_label(0.5, 0.5), "0.5");
        assert_eq!(tick_label(20.0, 20.0), "20");
    }

    #[test]
    fn one_panel_group_per_panel_and_a_line_per_cut() {
        let p = |label| Panel {
            y_label: label,
            y_range: None,
            series: vec![Series { name: "a", colour: "red", points: vec![(0.0, 1.0), (1.0, 2.0)] }],
        };
        let svg = panels("t", "time (s)", &[p("x"), p("y")], &[0.5]);
        assert_eq!(svg.matches(r#"<g class="panel">"#).count(), 2);
        assert_eq!(svg.matches("stroke-dasharray").count(), 2);
    }
}
