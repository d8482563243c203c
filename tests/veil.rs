//! The veil near the frame's border, against a brute-force reference: every
//! source pixel's light through the same point-spread function at every
//! receiver pixel. A bright source near a corner, at an edge and outside
//! the cell grid's last centres: no dark wedge (the veil falls with the
//! distance from the source), and within a bound of the reference.

use eyetone::internals::effects::cells::CellUpsampler;
use eyetone::internals::effects::glare::{VeilWeights, Veiled, VEIL_K};
use eyetone::{Analyser, Chromaticities, Frame};

const W: usize = 96;
const H: usize = 54;
const FOV_DEG: f64 = 40.0;
const SOURCE_CD_M2: f32 = 1e5;
const ROOM_CD_M2: f32 = 1.0;

/// A dim room with a bright 3 × 3 source centred at `(sx, sy)`.
fn frame(sx: usize, sy: usize) -> Frame {
    let lum: Vec<f32> = (0..W * H)
        .map(|i| {
            let (x, y) = (i % W, i / W);
            if x.abs_diff(sx) <= 1 && y.abs_diff(sy) <= 1 {
                SOURCE_CD_M2
            } else {
                ROOM_CD_M2
            }
        })
        .collect();
    Frame::from_rgb(None, "veil".into(), W, H, [lum.clone(), lum.clone(), lum], &Chromaticities::REC709, 1.0)
}

/// The veil eyetone renders at every pixel (cd/m², at full glare strength).
fn rendered(f: &Frame) -> Vec<f32> {
    let an = Analyser::new(W, H, FOV_DEG);
    let stats = an.analyse(f);
    let weights = VeilWeights::new(&an.view);
    let cells = Veiled::of(&weights, &an.view, &stats).veil_cd_m2;
    let up = CellUpsampler::new(an.view.cells_x, an.view.cells_y, W, H);
    let (mut c, mut row, mut out) = (Vec::new(), Vec::new(), Vec::with_capacity(W * H));
    for y in 0..H {
        up.fill_row(&cells, y, &mut c, &mut row);
        out.extend_from_slice(&row[..W]);
    }
    out
}

/// The reference: `k Σ_q L_q w(θpq) dΩ_q / Σ_q w(θpq) dΩ_q` over the
/// source pixels `q` more than half a degree from `p` (the renderer leaves
/// a cell's own light out of its veil), with pcond's
/// `w = cos θ / (2 (1 − cos θ))` and each pixel's solid angle.
fn reference(f: &Frame) -> Vec<f32> {
    let focal = (W as f64 / 2.0) / (FOV_DEG.to_radians() / 2.0).tan();
    let dir = |x: usize, y: usize| {
        let v = [(x as f64 + 0.5 - W as f64 / 2.0) / focal, (y as f64 + 0.5 - H as f64 / 2.0) / focal, 1.0];
        let n = (v[0] * v[0] + v[1] * v[1] + 1.0).sqrt();
        ([v[0] / n, v[1] / n, v[2] / n], 1.0 / (n * n * n * focal * focal))
    };
    let dirs: Vec<([f64; 3], f64)> = (0..W * H).map(|i| dir(i % W, i / W)).collect();
    let min_cos = 0.5f64.to_radians().cos();
    (0..W * H)
        .map(|p| {
            let (a, _) = dirs[p];
            let (mut num, mut den) = (0.0, 0.0);
            for (q, &(b, omega)) in dirs.iter().enumerate() {
                let c = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
                if c >= min_cos || c <= 0.0 {
                    continue;
                }
                let w = c / (2.0 * (1.0 - c)) * omega;
                num += w * f.lum_cd_m2[q] as f64;
                den += w;
            }
            (VEIL_K as f64 * num / den.max(1e-30)) as f32
        })
        .collect()
}

fn distance(p: usize, (sx, sy): (usize, usize)) -> f64 {
    let (x, y) = ((p % W) as f64, (p / W) as f64);
    ((x - sx as f64).powi(2) + (y - sy as f64).powi(2)).sqrt()
}

#[test]
fn the_veil_near_the_border_has_no_dark_wedge_and_follows_the_reference() {
    // Near a corner, at an edge, and in the corner itself (outside the cell
    // grid's last centres, which lie half a cell in).
    for source in [(4, 4), (W / 2, 1), (W - 1, H - 1), (1, H / 2)] {
        let f = frame(source.0, source.1);
        let (ours, theirs) = (rendered(&f), reference(&f));
        // No wedge: where the reference veil falls along the line from the
        // source (three pixels farther), eyetone's does not rise (5 % for
        // the bilinear interpolation between cell centres). Both rise into
        // the far corners, where a receiver has fewer neighbours to share
        // its normalisation with: that is the model, not a wedge.
        let mut wedges = Vec::new();
        for p in 0..W * H {
            let d = distance(p, source);
            if d < 6.0 {
                continue;
            }
            let (x, y) = ((p % W) as f64, (p / W) as f64);
            let (ux, uy) = ((x - source.0 as f64) / d, (y - source.1 as f64) / d);
            let (fx, fy) = ((x + 3.0 * ux).round(), (y + 3.0 * uy).round());
            if fx < 0.0 || fy < 0.0 || fx >= W as f64 || fy >= H as f64 {
                continue;
            }
            let q = fy as usize * W + fx as usize;
            if theirs[q] < 0.98 * theirs[p] && ours[q] > 1.05 * ours[p] {
                wedges.push((p % W, p / W, ours[p], ours[q]));
            }
        }
        assert!(
            wedges.is_empty(),
            "source {source:?}: the veil rises away from the source where the reference falls, at {:?}",
            &wedges[..wedges.len().min(5)]
        );
        // Against the reference, beyond two cells of the source: the ratio
        // stays within 25 % of its median everywhere, the border and the
        // corners included (a wedge is a dip of the ratio there).
        let mut ratios: Vec<f64> = (0..W * H)
            .filter(|&p| distance(p, source) >= 10.0)
            .map(|p| ours[p] as f64 / theirs[p] as f64)
            .collect();
        ratios.sort_by(f64::total_cmp);
        let median = ratios[ratios.len() / 2];
        let (lo, hi) = (ratios[0] / median, ratios[ratios.len() - 1] / median);
        eprintln!("source {source:?}: ratio to the reference {lo:.3}..{hi:.3} of its median {median:.3}");
        assert!(
            lo > 0.8 && hi < 1.25,
            "source {source:?}: ratio to the reference {lo:.2}..{hi:.2} of its median {median:.2}"
        );
        assert!((0.7..1.4).contains(&median), "source {source:?}: the veil is {median:.2}x the reference");
    }
}
