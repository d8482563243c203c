//! Time plots: panels stacked on one shared time axis, each with its own
//! labelled y axis, cuts drawn across all of them; and labelled points (the
//! presets' time against error). Drawn with `plotters` into SVG; each panel
//! is a `<g class="panel">` so pages and tests can find it.

use plotters::coord::Shift;
use plotters::prelude::*;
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

/// Width of a plot, pixels.
const WIDTH: u32 = 820;
/// Height of one panel, pixels.
const PANEL_HEIGHT: u32 = 200;
/// Room right of a panel for its legend, pixels.
const LEGEND_WIDTH: u32 = 160;

/// A CSS `#rrggbb` colour (grey for anything else).
fn rgb(css: &str) -> RGBColor {
    let hex = css.strip_prefix('#').filter(|h| h.len() == 6);
    let byte = |k: usize| hex.and_then(|h| u8::from_str_radix(&h[k..k + 2], 16).ok()).unwrap_or(128);
    RGBColor(byte(0), byte(2), byte(4))
}

/// Digits after the point for tick labels on a range of `span`.
fn digits(span: f64) -> usize {
    if span > 0.0 && span.is_finite() {
        (1.0 - span.log10().floor()).clamp(0.0, 6.0) as usize
    } else {
        1
    }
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

type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// Renders `panels` stacked on one time axis, with a dashed vertical line
/// at each of `marks` (cuts, in x units) across every panel.
pub fn panels(title: &str, x_label: &str, panels: &[Panel<'_>], marks: &[f64]) -> String {
    let xs = panels.iter().flat_map(|p| p.series.iter().flat_map(|s| s.points.iter().map(|q| q.0)));
    let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    let x = if x0.is_finite() && x1 > x0 { (x0, x1) } else { (0.0, 1.0) };
    let top = if title.is_empty() { 0 } else { 28 };
    let height = top + panels.len() as u32 * PANEL_HEIGHT + 20;
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{height}" viewBox="0 0 {WIDTH} {height}" font-family="sans-serif"><rect width="100%" height="100%" fill="white"/>"#
    );
    if !title.is_empty() {
        let _ =
            write!(s, r#"<text x="{}" y="19" text-anchor="middle" font-size="15">{title}</text>"#, WIDTH / 2);
    }
    for (k, p) in panels.iter().enumerate() {
        let last = k + 1 == panels.len();
        let svg = panel(p, x, marks, if last { x_label } else { "" });
        let y = top + k as u32 * PANEL_HEIGHT;
        let _ =
            write!(s, r#"<g class="panel">{}</g>"#, svg.replacen("<svg ", &format!(r#"<svg y="{y}" "#), 1));
    }
    s.push_str("</svg>\n");
    s
}

/// One panel as its own SVG (`x_label` under it when not empty).
fn panel(p: &Panel<'_>, (x0, x1): (f64, f64), marks: &[f64], x_label: &str) -> String {
    let mut s = String::new();
    let mut extra = String::new();
    let drawn = {
        let root = SVGBackend::with_string(&mut s, (WIDTH, PANEL_HEIGHT + 20 * !x_label.is_empty() as u32))
            .into_drawing_area();
        draw_panel(&root, p, (x0, x1), marks, x_label, &mut extra).and_then(|()| Ok(root.present()?))
    };
    if let Err(e) = drawn {
        return format!(
            r#"<svg xmlns="http://www.w3.org/2000/svg"><text y="20">plot failed: {e}</text></svg>"#
        );
    }
    // The cuts as dashed lines of their own (plotters dashes by segments),
    // and the legend.
    match s.rfind("</svg>") {
        Some(end) => s.insert_str(end, &extra),
        None => s.push_str(&extra),
    }
    s
}

fn draw_panel(
    root: &DrawingArea<SVGBackend<'_>, Shift>,
    p: &Panel<'_>,
    (x0, x1): (f64, f64),
    marks: &[f64],
    x_label: &str,
    extra: &mut String,
) -> DrawResult {
    root.fill(&WHITE)?;
    let (y0, y1) = p.y_range.unwrap_or_else(|| data_range(p));
    let mut chart = ChartBuilder::on(root)
        .margin_top(16)
        .margin_right(LEGEND_WIDTH)
        .x_label_area_size(if x_label.is_empty() { 22 } else { 42 })
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    draw_mesh(&mut chart, (x_label, p.y_label), (digits(x1 - x0), digits(y1 - y0)), (10, 6))?;
    for se in &p.series {
        let c = rgb(se.colour);
        let pts = se.points.iter().filter(|q| q.1.is_finite()).map(|&(x, y)| (x, y.clamp(y0, y1)));
        chart.draw_series(LineSeries::new(pts, c.stroke_width(2)))?;
    }
    // The legend beside the plot, not over its lines (drawn here: plotters
    // keeps a legend inside the plotting area).
    let x = WIDTH - LEGEND_WIDTH + 12;
    for (k, se) in p.series.iter().enumerate() {
        let y = 26 + 18 * k as u32;
        let _ = write!(
            extra,
            r#"<line x1="{x}" x2="{}" y1="{y}" y2="{y}" stroke="{}" stroke-width="3"/><text x="{}" y="{}" font-family="sans-serif" font-size="12">{}</text>"#,
            x + 18,
            se.colour,
            x + 24,
            y + 4,
            se.name
        );
    }
    for &m in marks {
        let ((ax, ay), (_, by)) = (chart.backend_coord(&(m, y1)), chart.backend_coord(&(m, y0)));
        let _ = write!(
            extra,
            r##"<line class="cut" x1="{ax}" x2="{ax}" y1="{ay}" y2="{by}" stroke="#888" stroke-dasharray="4 3"/>"##
        );
    }
    Ok(())
}

/// A chart of this module: f64 on both axes, into SVG.
type Chart<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// The grid, ticks and axis names of a chart, in this module's style:
/// `digits` after the point on each axis, about `labels` ticks on each.
fn draw_mesh(
    chart: &mut Chart<'_, '_>,
    (x_desc, y_desc): (&str, &str),
    (xd, yd): (usize, usize),
    (nx, ny): (usize, usize),
) -> DrawResult {
    chart
        .configure_mesh()
        .x_labels(nx)
        .y_labels(ny)
        .x_desc(x_desc)
        .y_desc(y_desc)
        .x_label_formatter(&|v| format!("{v:.xd$}"))
        .y_label_formatter(&|v| format!("{v:.yd$}"))
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 16))
        .light_line_style(RGBColor(246, 246, 246))
        .bold_line_style(RGBColor(221, 221, 221))
        .draw()?;
    Ok(())
}

/// One labelled point of [`labelled_points`].
pub struct LabelledPoint<'a> {
    /// Text beside the point.
    pub label: &'a str,
    /// Legend entry of its group (its colour).
    pub group: &'a str,
    /// CSS `#rrggbb` colour.
    pub colour: &'a str,
    /// Position.
    pub x: f64,
    /// Position.
    pub y: f64,
}

/// A scatter of labelled points on axes from 0, one legend entry a group:
/// for the presets' time against error (`docs/plots/time-vs-error.svg`).
pub fn labelled_points(title: &str, x_label: &str, y_label: &str, points: &[LabelledPoint<'_>]) -> String {
    let mut s = String::new();
    let drawn = {
        let root = SVGBackend::with_string(&mut s, (WIDTH, 520)).into_drawing_area();
        draw_points(&root, title, (x_label, y_label), points).and_then(|()| Ok(root.present()?))
    };
    match drawn {
        Ok(()) => s,
        Err(e) => {
            format!(r#"<svg xmlns="http://www.w3.org/2000/svg"><text y="20">plot failed: {e}</text></svg>"#)
        }
    }
}

fn draw_points(
    root: &DrawingArea<SVGBackend<'_>, Shift>,
    title: &str,
    (x_label, y_label): (&str, &str),
    points: &[LabelledPoint<'_>],
) -> DrawResult {
    root.fill(&WHITE)?;
    let max =
        |f: fn(&LabelledPoint<'_>) -> f64| points.iter().map(f).filter(|v| v.is_finite()).fold(0.0, f64::max);
    let (x1, y1) = (max(|p| p.x) * 1.25, max(|p| p.y) * 1.15);
    let (x1, y1) = (if x1 > 0.0 { x1 } else { 1.0 }, if y1 > 0.0 { y1 } else { 1.0 });
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 19))
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..x1, 0.0..y1)?;
    draw_mesh(&mut chart, (x_label, y_label), (digits(x1), digits(y1)), (10, 10))?;
    let mut groups: Vec<&str> = Vec::new();
    for p in points {
        if !groups.contains(&p.group) {
            groups.push(p.group);
        }
    }
    // Each label beside its point, moved to the first of a few places where
    // it covers no label already placed (points of two presets can lie close).
    let mut placed: Vec<(i32, i32, i32, i32)> = Vec::new();
    let mut offsets = Vec::with_capacity(points.len());
    for p in points {
        let (px, py) = chart.backend_coord(&(p.x, p.y));
        let width = 8 * (p.label.chars().count() as i32 + 1);
        let spot = [(8, -18), (8, 4), (8, -36), (8, 22), (-width - 8, -18), (-width - 8, 4)]
            .into_iter()
            .find(|&(dx, dy)| {
                let (x0, y0) = (px + dx, py + dy);
                placed
                    .iter()
                    .all(|&(a, b, w, h)| x0 + width <= a || a + w <= x0 || y0 + 14 <= b || b + h <= y0)
            })
            .unwrap_or((8, -18));
        placed.push((px + spot.0, py + spot.1, width, 14));
        offsets.push(spot);
    }
    for g in groups {
        let members: Vec<(usize, &LabelledPoint<'_>)> =
            points.iter().enumerate().filter(|(_, p)| p.group == g).collect();
        let c = rgb(members[0].1.colour);
        chart
            .draw_series(members.iter().map(|(_, p)| Circle::new((p.x, p.y), 5, c.filled())))?
            .label(g)
            .legend(move |(x, y)| Circle::new((x + 8, y), 5, c.filled()));
        chart.draw_series(members.iter().map(|&(k, p)| {
            EmptyElement::at((p.x, p.y))
                + Text::new(p.label.to_string(), offsets[k], ("sans-serif", 15).into_font().color(&c))
        }))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.9))
        .border_style(RGBColor(200, 200, 200))
        .label_font(("sans-serif", 15))
        .draw()?;
    Ok(())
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

    /// Whether `svg` has a text element reading `t` (plotters puts the
    /// text on a line of its own).
    fn has_text(svg: &str, t: &str) -> bool {
        svg.contains(&format!(">{t}<")) || svg.contains(&format!(">\n{t}\n<"))
    }

    #[test]
    fn tick_labels_carry_the_digits_their_range_needs() {
        assert_eq!((digits(100.0), digits(3.0), digits(0.08), digits(0.002)), (0, 1, 3, 4));
        assert_eq!(rgb("#1f77b4"), RGBColor(0x1f, 0x77, 0xb4));
    }

    #[test]
    fn every_line_stays_inside_its_plot_frame() {
        // A line at the range's edge (the page's linear fallback, 1.05 of
        // 1.1) and one far beyond it: both inside the plotting area, which
        // starts at the panel's top margin and ends above its axis labels.
        let p = Panel {
            y_label: "effects",
            y_range: Some((0.0, 1.1)),
            series: vec![
                Series {
                    name: "edge",
                    colour: "#000000",
                    points: vec![(0.0, 0.0), (0.5, 1.05), (1.0, 1.05)],
                },
                Series { name: "beyond", colour: "#ff0000", points: vec![(0.0, 5.0), (1.0, -3.0)] },
            ],
        };
        let svg = panel(&p, (0.0, 1.0), &[], "");
        let lines: Vec<&str> = svg.split("<polyline").filter(|l| l.contains("stroke-width=\"2\"")).collect();
        assert_eq!(lines.len(), 2, "{svg}");
        for l in lines {
            let pts = l.split("points=\"").nth(1).unwrap().split('"').next().unwrap();
            for xy in pts.split_whitespace() {
                let y: f64 = xy.split(',').nth(1).unwrap().parse().unwrap();
                assert!((16.0..=(PANEL_HEIGHT - 22) as f64).contains(&y), "y {y} outside the frame: {l}");
            }
        }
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
        assert_eq!(svg.matches(r#"class="cut""#).count(), 2);
        // Both y labels and the one time label are there, and the cut sits
        // mid-axis: between the panel's left and right edge.
        assert!(has_text(&svg, "x") && has_text(&svg, "y") && svg.matches("\ntime (s)\n").count() == 1);
        let at: f64 =
            svg.split(r#"class="cut" x1=""#).nth(1).unwrap().split('"').next().unwrap().parse().unwrap();
        assert!(at > 250.0 && at < 450.0, "{at}");
    }

    #[test]
    fn labelled_points_name_every_point_on_readable_axes() {
        let pts = [
            LabelledPoint { label: "exact", group: "1080p", colour: "#1f77b4", x: 95.0, y: 0.0 },
            LabelledPoint { label: "balanced", group: "1080p", colour: "#1f77b4", x: 48.0, y: 0.021 },
            LabelledPoint { label: "fast", group: "4K", colour: "#d62728", x: 150.0, y: 0.08 },
        ];
        let svg = labelled_points("t", "ms per frame", "max ΔL*", &pts);
        for l in ["exact", "balanced", "fast", "1080p", "4K", "ms per frame", "max ΔL*"] {
            assert!(has_text(&svg, l), "{l}");
        }
        assert_eq!(svg.matches("<circle").count(), 3 + 2, "a marker a point and a legend entry a group");
        // Error ticks are distinct numbers, not "0.0, 0.0, …".
        assert!(has_text(&svg, "0.020") && has_text(&svg, "0.040"), "{svg}");
    }
}
