//! The plan: the one sequential step. It folds the adaptation state over
//! the frames' statistics and emits, per frame, everything rendering needs
//! (docs/architecture.md): the tone curve, the effects' strengths and the
//! ratio of the eye's adaptation to the frame's own.
//!
//! Temporal Ward 97 splits the histogram into *level* and *shape*. Each
//! frame's histogram lives on the global grid; its shape (the histogram
//! relative to the frame's adaptation target `G`, a trimmed log-mean) is
//! smoothed bin by bin, `S ← (1 − β) S + β h/G` with `β = 1 − e^(−dt/τ)`,
//! `τ` = `histogram_tau_s` (a convex blend, so the curve stays monotone),
//! and the curve is built from that shape placed at the eye's adaptation
//! luminance `A`. So the *level* moves exactly as fast as the adaptation
//! model (fast light, slow dark adaptation: after lights-off the dark frame
//! sits far below the histogram and comes out nearly black, then rises as
//! `A` falls), while render noise and a small blinking light, which change
//! the shape, are averaged over `τ`. Both steps are exact exponentials in
//! `dt`, hence frame-rate invariant. The human ceiling uses the threshold of
//! the currently adapted observer (Irawan, Ferwerda & Marschner 2005): see
//! [`maladapted_penalty`].

use crate::adapt::{self, EyeReport, Model, State};
use crate::config::{Config, EffectMode, OnCut, Operator};
use crate::curve::tvi::maladapted_penalty;
use crate::curve::{self, tvi::tvi_cd_m2, ward97, ToneCurve};
use crate::effects::acuity::{self, resolvable_cpd};
use crate::effects::glare::{VeilWeights, Veiled};
use crate::effects::scotopic::PHOTOPIC_MIN_CD_M2;
use crate::grid::LUM_MIN_CD_M2;
use crate::stats::structure::Structure;
use crate::stats::FrameStats;
use crate::view::View;
use std::sync::Arc;

mod decision;
mod fold;
mod frame_plan;
mod histogram;

use decision::{decide, fade, Tracks};
pub use decision::{CurveMode, EffectDecision, Fade, Rule, Why};
pub use fold::Fold;
pub use frame_plan::{plan_for_state, FramePlan, PlanState};
pub use histogram::histogram_weight;
use histogram::{add_into, frame_hist, RangedHistogram};

/// Seconds an effect takes to fade fully in or out.
pub const EFFECT_FADE_S: f64 = 0.5;
/// pcond's glare rule: veil off when the world range is under 4.5 ln units.
pub const GLARE_MIN_RANGE_LN: f64 = 4.5;
/// Hysteresis half-band of the glare rule, ln units.
pub const GLARE_BAND_LN: f64 = 0.25;
/// Hysteresis half-band of the colour-loss rule, ln units of L5.
pub const SCOTOPIC_BAND_LN: f64 = 0.2;
/// Hysteresis half-band of the acuity rule, relative.
pub const ACUITY_BAND: f64 = 0.05;
/// Mal-adaptation (|ln A/G|) below which the human ceiling is the adapted one's.
pub const PENALTY_DEAD_ZONE_LN: f64 = 0.1;
/// The ceiling loop's stopping fraction in sequences (see `curve`).
pub const SEQUENCE_STOP_FRACTION: f64 = 1e-4;
/// What the ceilings must leave of the histogram for its curve to be used
/// alone in a sequence (below, it is blended with the linear fallback, see
/// [`histogram_weight`]).
pub const BLEND_FULL_FRACTION: f64 = 0.10;
/// Fraction of the histogram weight left out at each end of the adaptation target.
pub const TARGET_TRIM: f64 = 0.05;
/// Cut detection: a frame whose structure changed by more than this from
/// the frame before (`1 − r`, [`Structure::change_from`]) starts a shot.
/// Set high: a missed cut costs a short adaptation, a false one the very
/// light change the user came for.
pub const CUT_SCORE: f64 = 0.7;

/// Folds [`FrameStats`] into [`FramePlan`]s.
#[derive(Debug, Clone)]
pub struct Planner {
    config: Config,
    view: View,
    state: PlanState,
    /// For `shot`: pooled histogram per shot, keyed by the shot's first frame index.
    pooled: Option<Vec<(usize, RangedHistogram)>>,
    index: usize,
    /// The view's glare weights, when glare may run (shared: up to 64 MB).
    veil: Option<Arc<VeilWeights>>,
}

impl Planner {
    /// A planner for a sequence of frames of `view`.
    pub fn new(config: &Config, view: View) -> Planner {
        let veil = (config.effects.glare != EffectMode::Off).then(|| Arc::new(VeilWeights::new(&view)));
        Planner::with_veil(config, view, veil)
    }

    fn with_veil(config: &Config, view: View, veil: Option<Arc<VeilWeights>>) -> Planner {
        Planner {
            veil,
            config: config.clone(),
            view,
            state: PlanState {
                eye: None,
                hist: None,
                tracks: Tracks::default(),
                prev_structure: Structure::default(),
                frames: 0,
                prev_ln_display: 0.0,
                histogram_weight: 1.0,
                last_histogram: None,
            },
            pooled: None,
            index: 0,
        }
    }

    /// The state after the frames planned so far (serialisable, for resume).
    pub fn state(&self) -> &PlanState {
        &self.state
    }

    /// A planner that continues from `state` (from [`Planner::state`], here
    /// or in another process): its next [`Planner::plan`] gives the frame
    /// the bytes an uninterrupted run gives it. Not for `--adaptation shot`,
    /// which pools whole shots ([`Planner::prime`]).
    pub fn resume(config: &Config, view: View, state: PlanState) -> Planner {
        let index = state.frames as usize;
        Planner { state, index, ..Planner::new(config, view) }
    }

    /// For `--adaptation shot` (all frames known in advance) and pre-roll:
    /// gives the planner the statistics of the whole sequence, or of its first
    /// frames. `shot` pools per shot; pre-roll pools the first N frames into
    /// the starting steady state.
    pub fn prime(&mut self, all: &[FrameStats]) {
        if self.config.adaptation.model == Model::Shot {
            let mut pooled: Vec<(usize, RangedHistogram)> = Vec::new();
            let mut probe = Planner::with_veil(&self.config, self.view.clone(), None);
            for (i, s) in all.iter().enumerate() {
                let cut = probe.is_cut(s);
                probe.remember(s);
                let h = self.hint_hist(s);
                if i == 0 || cut {
                    pooled.push((i, h));
                } else if let Some((_, acc)) = pooled.last_mut() {
                    add_into(acc, &h);
                }
            }
            self.pooled = Some(pooled);
        } else if self.config.preroll_frames > 1 && !all.is_empty() {
            let n = self.config.preroll_frames.min(all.len());
            let mut acc = self.hint_hist(&all[0]);
            for s in &all[1..n] {
                add_into(&mut acc, &self.hint_hist(s));
            }
            // The same target and relative shape a first frame would start from.
            let g = acc.trimmed_log_mean_cd_m2(TARGET_TRIM);
            let sr = all[..n].iter().map(|s| s.scotopic_ratio.ln()).sum::<f64>() / n as f64;
            self.state.eye = Some(State::steady_receptors(self.config.adaptation.model, g, g * sr.exp()));
            self.state.hist = Some(acc.shifted(-g.ln()));
            self.state.prev_ln_display = g.ln();
            self.state.prev_structure = all[n - 1].structure.clone();
            self.state.frames = 1; // the pre-roll stands in for a first frame
        }
    }

    /// A frame's histogram for pooling ahead of the plan: veiled in full
    /// when glare is forced on, else plain.
    fn hint_hist(&self, stats: &FrameStats) -> RangedHistogram {
        match &self.veil {
            Some(w) if self.config.effects.glare == EffectMode::On => {
                frame_hist(stats, Some(&Veiled::of(w, &self.view, stats).part), 1.0)
            }
            _ => frame_hist(stats, None, 0.0),
        }
    }

    fn is_cut(&self, stats: &FrameStats) -> bool {
        let score = stats.structure.change_from(&self.state.prev_structure);
        self.is_cut_scored(stats, score)
    }

    /// A cut: a frame named in `--cuts`, or (with detection on) a frame
    /// whose edges do not match the frame before's at any small shift. The
    /// light level plays no part: lights going off or on, a flash or a
    /// sunrise change the level, not the edges.
    fn is_cut_scored(&self, stats: &FrameStats, score: f64) -> bool {
        if self.state.frames == 0 {
            return false;
        }
        if let Some(n) = stats.number {
            if self.config.cuts.frames.contains(&n) {
                return true;
            }
        }
        self.config.cuts.detect && score > CUT_SCORE
    }

    /// Keeps what the next frame's cut decision compares against.
    fn remember(&mut self, stats: &FrameStats) {
        self.state.prev_structure = stats.structure.clone();
        self.state.frames += 1;
    }

    /// Plans the next frame, `dt_s` seconds after the previous one.
    ///
    /// The frame is shown to an observer in the state the model has after
    /// the step: the displayed adaptation level is the model's
    /// ([`FramePlan::display_adaptation_cd_m2`]), with no limit on top
    /// unless `--max-speed` asks for one.
    ///
    /// A frame without one valid sample (every pixel NaN, infinite or
    /// negative: a render's failed frame) is missing data, not darkness:
    /// it is shown black, and the eye holds its state through it, so the
    /// frames after it are planned as if it were not there
    /// ([`FramePlan::eye_held`], docs/science.md §0).
    pub fn plan(&mut self, stats: &FrameStats, dt_s: f64) -> FramePlan {
        if stats.has_no_valid_samples() {
            let kept = self.state.clone();
            let mut plan = self.plan_step(stats, 0.0);
            self.state = kept;
            plan.eye_held = true;
            return plan;
        }
        self.plan_step(stats, dt_s)
    }

    fn plan_step(&mut self, stats: &FrameStats, dt_s: f64) -> FramePlan {
        let first = self.state.eye.is_none();
        let cut_score = if first { 0.0 } else { stats.structure.change_from(&self.state.prev_structure) };
        let cut = !first && self.is_cut_scored(stats, cut_score);
        let reset = first || (cut && self.config.cuts.on_cut == OnCut::Reset);
        let dt = dt_s * self.config.adaptation.time_scale;

        // Skip-rule metrics on the unveiled frame histogram (as pcond does).
        let plain = frame_hist(stats, None, 0.0);
        let range_ln = if plain.ln_max >= plain.ln_min {
            let (lo, hi, _) = ward97::histogram_range(plain.ln_min, plain.ln_max);
            hi - lo
        } else {
            0.0
        };
        let glare = self.decide_glare(range_ln, reset, dt_s);
        let veiled =
            self.veil.as_deref().filter(|_| glare.strength > 0.0).map(|w| Veiled::of(w, &self.view, stats));
        // The frame's histogram, with the veil at its strength; its log-mean is
        // pcond's Lwa, its trimmed log-mean the adaptation target (robust to a
        // small bright light, so a blinking lamp does not pump the frame).
        let h = match &veiled {
            Some(v) => frame_hist(stats, Some(&v.part), glare.strength),
            None => plain.clone(),
        };
        let lwa_frame = h.log_mean_cd_m2();
        let temporal = self.temporal();
        let target = if temporal { h.trimmed_log_mean_cd_m2(TARGET_TRIM) } else { lwa_frame };

        let eye = self.step_eye(stats, target, dt, reset);
        let ratio = self.display_ratio(eye.adaptation_cd_m2, target, dt, reset);
        let smoothed = self.histogram_shape(&h, target, ratio, dt, reset);

        // Adaptation luminance of the eye in the frame's own terms, and the
        // frame's steady state, for the fallbacks and the mal-adaptation penalty.
        let (a, g) = if self.config.adaptation.model == Model::Shot {
            let pooled = smoothed.log_mean_cd_m2();
            (pooled, pooled)
        } else {
            (lwa_frame * ratio, lwa_frame)
        };
        // Colour loss and acuity see the real luminance through receptors at
        // their own adaptation: full sensitivity in the steady state, less
        // the further cones (colour) or the whole eye (acuity) are from it.
        let (colour_scale, acuity_scale) = if temporal {
            (
                1.0 / maladapted_penalty(target, eye.cone_cd_m2, target),
                1.0 / maladapted_penalty(target, ratio * target, target),
            )
        } else {
            (1.0, 1.0)
        };
        let l5 = plain.hist.quantile_cd_m2(0.05).unwrap_or(LUM_MIN_CD_M2);
        let (scotopic, acuity) = self.decide_eye_effects(l5 * colour_scale, l5 * acuity_scale, reset, dt_s);
        let (curve, mode) = self.curve(&smoothed, a, g, ratio, reset, dt_s);

        self.remember(stats);
        self.index += 1;
        let mut plan = FramePlan {
            number: stats.number,
            curve,
            mode,
            glare,
            scotopic,
            acuity,
            adaptation_ratio: ratio,
            target_cd_m2: target,
            display_adaptation_cd_m2: ratio * target,
            colour_lum_scale: colour_scale,
            acuity_lum_scale: acuity_scale,
            eye,
            eye_state: self.state.eye.clone(),
            cut,
            cut_score,
            quality: self.config.quality,
            display: self.config.display,
            cells: [self.view.cells_x, self.view.cells_y],
            veil_cd_m2: None,
            acuity_rate: None,
            eye_held: false,
        };
        // The cells' veil when glare runs, and acuity's rates when it runs,
        // from the cells as the veiled eye sees them.
        let glare_s = plan.glare_strength();
        plan.veil_cd_m2 = veiled.map(|v| v.veil_cd_m2).filter(|_| glare_s > 0.0);
        if plan.acuity.ran {
            let veil = plan.veil_cd_m2.as_deref().map(|v| (v, glare_s));
            let s = plan.acuity.strength as f32;
            plan.acuity_rate =
                Some(acuity::cell_rates(&stats.fovea_cd_m2, veil, plan.acuity_lum_scale, s, &self.view));
        }
        plan
    }

    fn temporal(&self) -> bool {
        !matches!(self.config.adaptation.model, Model::None | Model::Shot)
    }

    /// Veiling glare's decision, on pcond's world-range rule with hysteresis.
    fn decide_glare(&mut self, range_ln: f64, reset: bool, dt_s: f64) -> EffectDecision {
        decide(
            &mut self.state.tracks.glare,
            self.config.effects.glare,
            self.veil.is_some(),
            |on| {
                if on {
                    range_ln >= GLARE_MIN_RANGE_LN - GLARE_BAND_LN
                } else {
                    range_ln >= GLARE_MIN_RANGE_LN + if reset { 0.0 } else { GLARE_BAND_LN }
                }
            },
            reset,
            dt_s,
            Rule::WorldRange { range_ln },
        )
    }

    /// Steps the eye toward the frame (cones to the photopic target, rods
    /// to the scotopic one), or starts it in the frame's steady state.
    fn step_eye(&mut self, stats: &FrameStats, target: f64, dt: f64, reset: bool) -> EyeReport {
        let model = self.config.adaptation.model;
        let sr = stats.scotopic_ratio;
        let temporal = self.temporal();
        match (&mut self.state.eye, reset) {
            (Some(e), false) if temporal => {
                e.step_receptors(&self.config.adaptation, target, target * sr, dt)
            }
            _ => self.state.eye = Some(State::steady_receptors(model, target, target * sr)),
        }
        self.state
            .eye
            .as_ref()
            .map_or_else(|| State::steady(model, target).report(), |e| e.report_at(sr, Some(target)))
    }

    /// The displayed adaptation level over the frame's target: the model's
    /// own (`A/G`), unless the opt-in `--max-speed` limits how fast it moves.
    fn display_ratio(&mut self, a_cd_m2: f64, target: f64, dt: f64, reset: bool) -> f64 {
        if !self.temporal() {
            return 1.0;
        }
        let mut ln_a = a_cd_m2.max(LUM_MIN_CD_M2).ln();
        if let (Some(v), false) = (self.config.adaptation.max_speed_ev_per_s, reset) {
            let max = v * std::f64::consts::LN_2 * dt;
            let prev = self.state.prev_ln_display;
            ln_a = ln_a.clamp(prev - max, prev + max);
        }
        self.state.prev_ln_display = ln_a;
        (ln_a - target.ln()).exp().clamp(1e-6, 1e6)
    }

    /// The histogram the curve is built from: the frame's own (none), the
    /// shot's pool (shot), or the smoothed shape placed at the eye's level.
    fn histogram_shape(
        &mut self,
        h: &RangedHistogram,
        target: f64,
        ratio: f64,
        dt: f64,
        reset: bool,
    ) -> RangedHistogram {
        match (&self.pooled, self.config.adaptation.model) {
            (Some(p), Model::Shot) => {
                let k = p.iter().rposition(|(i, _)| *i <= self.index).unwrap_or(0);
                p[k].1.clone()
            }
            _ if !self.temporal() => h.clone(),
            _ => {
                let rel = h.shifted(-target.ln());
                let beta = -(-dt / self.config.adaptation.histogram_tau_s).exp_m1();
                match (&mut self.state.hist, reset) {
                    (Some(hs), false) => hs.blend(&rel, beta),
                    _ => self.state.hist = Some(rel.clone()),
                }
                self.state.hist.as_ref().unwrap_or(&rel).shifted((target * ratio).ln())
            }
        }
    }

    /// Colour loss and acuity decisions, from the 5th-percentile luminance
    /// as the cones (`l5_colour`) and the whole eye (`l5_acuity`) see it.
    fn decide_eye_effects(
        &mut self,
        l5_colour: f64,
        l5_acuity: f64,
        reset: bool,
        dt_s: f64,
    ) -> (EffectDecision, EffectDecision) {
        let scot = decide(
            &mut self.state.tracks.scotopic,
            self.config.effects.scotopic,
            true,
            |on| {
                let band = if reset { 0.0 } else { SCOTOPIC_BAND_LN };
                let lim = (PHOTOPIC_MIN_CD_M2 as f64).ln() + if on { band } else { -band };
                l5_colour.ln() < lim
            },
            reset,
            dt_s,
            Rule::ConeLuminance { l5_cd_m2: l5_colour },
        );
        let display_cpd = self.view.display_cycles_per_degree();
        let acuity_cpd = resolvable_cpd(l5_acuity);
        let acu = decide(
            &mut self.state.tracks.acuity,
            self.config.effects.acuity,
            true,
            |on| {
                let band = if reset { 0.0 } else { ACUITY_BAND };
                acuity_cpd < display_cpd * if on { 1.0 + band } else { 1.0 - band }
            },
            reset,
            dt_s,
            Rule::Resolution { eye_cpd: acuity_cpd, display_cpd },
        );
        (scot, acu)
    }

    /// The tone curve of the operator, for an eye at `a` in a frame whose
    /// log-mean is `g` (both cd/m²), from the histogram `smoothed` placed at
    /// the eye's level (`ratio` = A/G).
    fn curve(
        &mut self,
        smoothed: &RangedHistogram,
        a: f64,
        g: f64,
        ratio: f64,
        reset: bool,
        dt_s: f64,
    ) -> (ToneCurve, CurveMode) {
        let cfg = &self.config;
        match cfg.operator {
            Operator::Ward97 => {
                // Mal-adaptation within ±10 % counts as adapted (a dead zone,
                // continuous at its edge): a small light toggling or render
                // noise must not reshape the human ceiling every frame.
                let m = (a / g).ln();
                let a_pen = g * (m.signum() * (m.abs() - PENALTY_DEAD_ZONE_LN).max(0.0)).exp();
                // The histogram sits at the eye's level (bin `x` holds the
                // frame's luminance `x/ratio`); the penalty is that of the eye
                // at `a_pen` looking at that real luminance (Irawan et al. 2005).
                let thr = |x: f64| tvi_cd_m2(x) * maladapted_penalty(x / ratio, a_pen, g);
                let temporal = self.temporal();
                let w = ward97::build(&ward97::Ward97Input {
                    global: &smoothed.hist.bins,
                    ln_min: smoothed.ln_min,
                    ln_max: smoothed.ln_max,
                    lwa_cd_m2: a,
                    ceiling: cfg.ceiling,
                    display: cfg.display,
                    world_threshold: &thr,
                    // In a sequence the loop runs to its fixed point, a
                    // smooth function of the histogram (pcond's 2.5 % stops
                    // after a number of passes that flips as the scene
                    // drifts), and never gives up (see `blended`).
                    stop_fraction: if temporal { SEQUENCE_STOP_FRACTION } else { ward97::TOLERANCE },
                    may_give_up: !temporal,
                });
                if temporal {
                    // The blend's weight is the scene's, not the eye's: what the
                    // ceilings of a steadily adapted observer leave of the same
                    // shape placed at the frame's own level. Measured on the
                    // mal-adapted build it rose and fell again within a quarter
                    // second of a partial lights-off, swinging the bright end
                    // of the curve back and forth.
                    let remaining = if (ratio - 1.0).abs() > 1e-12 || a_pen != g {
                        let steady = smoothed.shifted(-ratio.ln());
                        let tvi = |x: f64| tvi_cd_m2(x);
                        ward97::build(&ward97::Ward97Input {
                            global: &steady.hist.bins,
                            ln_min: steady.ln_min,
                            ln_max: steady.ln_max,
                            lwa_cd_m2: g,
                            ceiling: cfg.ceiling,
                            display: cfg.display,
                            world_threshold: &tvi,
                            stop_fraction: SEQUENCE_STOP_FRACTION,
                            may_give_up: false,
                        })
                        .remaining_fraction
                    } else {
                        w.remaining_fraction
                    };
                    self.blended(w, remaining, a, reset, dt_s)
                } else {
                    (w.curve, CurveMode::Ward97(w.mode))
                }
            }
            Operator::Ward94 => (curve::ward94(a, &cfg.display), CurveMode::Ward94),
            Operator::Tumblin99 => (curve::tumblin99(a, &cfg.display), CurveMode::Tumblin99),
            Operator::Linear => (curve::log_mean_linear(a, &cfg.display), CurveMode::Linear),
        }
    }

    /// The curve of a sequence frame: the histogram curve, the linear
    /// fallback, or a blend of the two. pcond gives up on the histogram
    /// when the ceilings leave less than 2.5 % of it, a switch that lands
    /// on one frame and moves the whole curve at once (a mal-adapted eye
    /// recovering crosses it). Here the loop never gives up, and the
    /// histogram curve's weight is a smooth step of what the ceilings of a
    /// steadily adapted observer leave (`remaining`), 0 at pcond's 2.5 %
    /// and 1 from [`BLEND_FULL_FRACTION`] up. The weight moves at most 1 per
    /// [`EFFECT_FADE_S`], so a change of mode that no such fraction
    /// measures (the scene coming to fit the display) fades too.
    fn blended(
        &mut self,
        w: ward97::Ward97,
        remaining: f64,
        a: f64,
        reset: bool,
        dt_s: f64,
    ) -> (ToneCurve, CurveMode) {
        let hist = w.mode == ward97::Ward97Mode::Histogram;
        let target = if hist { histogram_weight(remaining) } else { 0.0 };
        let mode =
            if hist && remaining < ward97::TOLERANCE { ward97::Ward97Mode::LinearGaveUp } else { w.mode };
        let st = &mut self.state;
        // The weight moves toward its target at most 1 per EFFECT_FADE_S: the
        // two curves can differ by tens of L*.
        st.histogram_weight = if reset { target } else { fade(st.histogram_weight, target, dt_s) };
        if hist {
            st.last_histogram = Some(w.curve.clone());
        }
        let wt = st.histogram_weight;
        let linear = if hist {
            ward97::linear_fallback(a, self.config.ceiling, &self.config.display)
        } else {
            w.curve
        };
        match &st.last_histogram {
            Some(h) if wt >= 1.0 => (h.clone(), CurveMode::Ward97(mode)),
            Some(h) if wt > 0.0 => (
                ToneCurve::Blend { low: Box::new(linear), high: Box::new(h.clone()), weight: wt },
                CurveMode::Ward97Blend { mode, histogram_weight: wt },
            ),
            _ => (linear, CurveMode::Ward97(mode)),
        }
    }
}

/// The frame time of a run: `--fps`, else the first frame's `framesPerSecond`, else 24.
pub fn frame_time_s(fps_option: Option<f64>, file_fps: Option<f64>) -> f64 {
    1.0 / fps_option.or(file_fps).filter(|f| *f > 0.0).unwrap_or(24.0)
}

#[allow(dead_code)]
fn _assert_send(p: Planner) -> impl Send {
    let _ = adapt::Params::default();
    p
}
