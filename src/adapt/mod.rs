//! Temporal adaptation: how the eye's adaptation luminance follows the
//! scene through time (docs/science.md §5). Every model is integrated *exactly*
//! over the frame time `dt_s` with the target held constant for the frame,
//! so the same light change gives the same state at 24 and 120 fps.
//!
//! - [`Model::Pattanaik00`]: Pattanaik, Tumblin, Yee & Greenberg 2000 — a
//!   fast neural stage per receptor (cones 0.080 s, rods 0.150 s) and
//!   photopigment bleaching (cones τ 110 s, I0 2.2e8; rods τ 400 s, I0 16).
//!   The *effective* adaptation of a receptor is the steady-state luminance
//!   whose sensitivity `B∞(L)/L` equals the current `B/A_neural`: after a
//!   bright scene the bleached pigment keeps the eye light-adapted and it
//!   recovers with the bleaching time constant; an unbleached eye adapts in
//!   the neural time. Cones follow the frame's photopic level, rods its
//!   scotopic level. Rods and cones are blended in log by rod sensitivity
//!   `σ = 0.04/(0.04 + L)` (Krawczyk et al. 2005's weight) at the scene's
//!   level `L` ([`State::report_at`]).
//! - [`Model::Krawczyk05`]: Krawczyk, Myszkowski & Seidel 2005 — linear
//!   luminance filtered with `τ(A) = σ 0.4 s + (1 − σ) 0.1 s`. Because τ
//!   depends on the state, the step is solved exactly from the closed-form
//!   time integral (not Euler), see [`krawczyk_step`].
//! - [`Model::EvSpeed`]: game-engine style, separate brighten/darken speeds in
//!   EV/s, linear beyond 1.5 EV from the target and exponential within.
//! - [`Model::Shot`] and [`Model::None`]: no dynamics (one state per shot, or
//!   the frame's own steady state).

use serde::{Deserialize, Serialize};

/// Which adaptation model runs.
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Model {
    /// Pattanaik et al. 2000 (neural stage + bleaching).
    #[default]
    Pattanaik00,
    /// Krawczyk et al. 2005 (τ blended by rod sensitivity).
    Krawczyk05,
    /// Asymmetric EV-per-second speeds.
    EvSpeed,
    /// One histogram and adaptation for the whole shot.
    Shot,
    /// Every frame on its own.
    None,
}

/// Parameters of the models.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Params {
    /// The model.
    pub model: Model,
    /// Physiology speed-up (2 = adapt twice as fast).
    pub time_scale: f64,
    /// Brightening speed of `ev-speed`, EV/s.
    pub ev_up_per_s: f64,
    /// Darkening speed of `ev-speed`, EV/s.
    pub ev_down_per_s: f64,
    /// Time constant of the histogram-shape smoothing, s (see `plan`).
    pub histogram_tau_s: f64,
    /// An artistic limit on how fast the displayed adaptation level may
    /// move, EV/s; `None` (the default) shows the model's state as it is.
    /// A departure from the model, off unless asked for (see `plan`).
    #[serde(default)]
    pub max_speed_ev_per_s: Option<f64>,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            model: Model::Pattanaik00,
            time_scale: 1.0,
            ev_up_per_s: 3.0,
            ev_down_per_s: 1.0,
            histogram_tau_s: 1.0,
            max_speed_ev_per_s: None,
        }
    }
}

/// Neural time constant of cones, s (Pattanaik 2000).
pub const CONE_NEURAL_TAU_S: f64 = 0.080;
/// Neural time constant of rods, s.
pub const ROD_NEURAL_TAU_S: f64 = 0.150;
/// Cone photopigment regeneration time constant, s.
pub const CONE_BLEACH_TAU_S: f64 = 110.0;
/// Cone half-bleaching luminance constant I0, cd/m² (trolands in the paper).
pub const CONE_I0: f64 = 2.2e8;
/// Rod photopigment regeneration time constant, s.
pub const ROD_BLEACH_TAU_S: f64 = 400.0;
/// Rod I0.
pub const ROD_I0: f64 = 16.0;
/// Krawczyk 2005 rod and cone time constants, s.
pub const KRAWCZYK_TAU_ROD_S: f64 = 0.4;
/// See [`KRAWCZYK_TAU_ROD_S`].
pub const KRAWCZYK_TAU_CONE_S: f64 = 0.1;
/// Lowest luminance the models see (docs/science.md §0), cd/m².
const FLOOR: f64 = 1e-7;

/// Exact first-order step toward `g` held for `dt_s`: `A ← G + (A − G) e^(−dt/τ)`,
/// with `1 − e^(−dt/τ)` computed by `expm1` so small steps keep their digits.
#[inline]
pub fn first_order_step(a: f64, g: f64, dt_s: f64, tau_s: f64) -> f64 {
    let k = -(-dt_s / tau_s).exp_m1(); // 1 − exp(−dt/τ)
    a + (g - a) * k
}

/// Exact bleaching step (docs/science.md §5): `dB/dt = (1 − B)/τb − G B / I0`,
/// `λ = 1/τb + G/I0`, `B∞ = 1/(τb λ)`, `B ← B∞ + (B − B∞) e^(−λ dt)`.
/// Stays in (0, 1] for any `G ≥ 0` and `dt ≥ 0`.
#[inline]
pub fn bleach_step(b: f64, g: f64, dt_s: f64, tau_b_s: f64, i0: f64) -> f64 {
    let lambda = 1.0 / tau_b_s + g.max(0.0) / i0;
    let b_inf = 1.0 / (tau_b_s * lambda);
    let k = -(-lambda * dt_s).exp_m1();
    (b + (b_inf - b) * k).clamp(f64::MIN_POSITIVE, 1.0)
}

/// Steady-state unbleached fraction `B∞(L) = k/(k + L)`, `k = I0/τb`.
#[inline]
pub fn bleach_steady(l: f64, tau_b_s: f64, i0: f64) -> f64 {
    let k = i0 / tau_b_s;
    k / (k + l.max(0.0))
}

/// The luminance whose steady-state sensitivity `B∞(x)/x` equals `B / a_neural`:
/// the positive root of `x² + kx − k a/B = 0`, in a cancellation-free form.
pub fn effective_adaptation(a_neural: f64, b: f64, tau_b_s: f64, i0: f64) -> f64 {
    let k = i0 / tau_b_s;
    let c = k * a_neural.max(FLOOR) / b.max(f64::MIN_POSITIVE);
    2.0 * c / (k + (k * k + 4.0 * c).sqrt())
}

/// Rod share of vision at cone adaptation `a` (Krawczyk 2005): `0.04/(0.04 + a)`.
#[inline]
pub fn rod_sensitivity(a: f64) -> f64 {
    0.04 / (0.04 + a.max(0.0))
}

/// Exact step of Krawczyk 2005's `dA/dt = (G − A)/τ(A)`,
/// `τ(A) = τc + (τr − τc)·0.04/(0.04 + A)`. Separating variables gives
/// `t(A) = −τc ln|G − A| + K (ln(0.04 + A) − ln|G − A|)`,
/// `K = (τr − τc)·0.04/(G + 0.04)`; the new A solves `t(A) = t(A0) + dt`,
/// found by bisection on the remaining fraction (monotone, 200 halvings).
pub fn krawczyk_step(a0: f64, g: f64, dt_s: f64) -> f64 {
    let d0 = g - a0;
    if d0 == 0.0 || dt_s <= 0.0 {
        return a0;
    }
    let (tc, tr) = (KRAWCZYK_TAU_CONE_S, KRAWCZYK_TAU_ROD_S);
    let k = (tr - tc) * 0.04 / (g + 0.04);
    // Time to go from a0 to the point with remaining fraction s = (G − A)/(G − A0).
    let t_of = |s: f64| {
        let a = g - d0 * s;
        -(tc + k) * s.ln() + k * ((0.04 + a).ln() - (0.04 + a0).ln())
    };
    // Bisection on x = −ln s ∈ [0, hi].
    let mut lo = 0.0f64;
    let mut hi = dt_s / tc + 1.0;
    while t_of((-hi).exp()) < dt_s && hi < 1e6 {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if t_of((-mid).exp()) < dt_s {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-15 * hi.max(1.0) {
            break;
        }
    }
    g - d0 * (-(0.5 * (lo + hi))).exp()
}

/// The state of an adaptation model, f64 throughout.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "kebab-case")]
pub enum State {
    /// Pattanaik 2000.
    Pattanaik00 {
        /// Cone neural-stage adaptation luminance, cd/m².
        cone_neural_cd_m2: f64,
        /// Rod neural-stage adaptation luminance, cd/m².
        rod_neural_cd_m2: f64,
        /// Unbleached cone pigment fraction (0, 1].
        cone_bleach: f64,
        /// Unbleached rod pigment fraction (0, 1].
        rod_bleach: f64,
    },
    /// Krawczyk 2005, EV speeds, shot and none: one adaptation luminance.
    Scalar {
        /// Adaptation luminance, cd/m².
        lum_cd_m2: f64,
    },
}

/// What a state says about the eye, for reports.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EyeReport {
    /// Combined adaptation luminance, cd/m².
    pub adaptation_cd_m2: f64,
    /// Effective cone adaptation, cd/m².
    pub cone_cd_m2: f64,
    /// Effective rod adaptation, cd/m².
    pub rod_cd_m2: f64,
    /// Unbleached cone fraction.
    pub cone_bleach: f64,
    /// Unbleached rod fraction.
    pub rod_bleach: f64,
}

impl State {
    /// The steady state of `model` under luminance `g_cd_m2`.
    pub fn steady(model: Model, g_cd_m2: f64) -> State {
        let g = sanitise(g_cd_m2);
        match model {
            Model::Pattanaik00 => State::Pattanaik00 {
                cone_neural_cd_m2: g,
                rod_neural_cd_m2: g,
                cone_bleach: bleach_steady(g, CONE_BLEACH_TAU_S, CONE_I0),
                rod_bleach: bleach_steady(g, ROD_BLEACH_TAU_S, ROD_I0),
            },
            _ => State::Scalar { lum_cd_m2: g },
        }
    }

    /// Advances the state by `dt_s` (already time-scaled) toward `g_cd_m2`,
    /// rods and cones alike (a grey scene: [`State::step_receptors`]).
    pub fn step(&mut self, params: &Params, g_cd_m2: f64, dt_s: f64) {
        self.step_receptors(params, g_cd_m2, g_cd_m2, dt_s);
    }

    /// The steady state of `model` with cones under `g_cd_m2` and rods
    /// under the scotopic luminance `g_rod_cd_m2` (Pattanaik's rods; the
    /// one-luminance models take `g_cd_m2`).
    pub fn steady_receptors(model: Model, g_cd_m2: f64, g_rod_cd_m2: f64) -> State {
        let mut s = State::steady(model, g_cd_m2);
        if let State::Pattanaik00 { rod_neural_cd_m2, rod_bleach, .. } = &mut s {
            let g = sanitise(g_rod_cd_m2);
            *rod_neural_cd_m2 = g;
            *rod_bleach = bleach_steady(g, ROD_BLEACH_TAU_S, ROD_I0);
        }
        s
    }

    /// Advances the state by `dt_s` (already time-scaled): Pattanaik's
    /// cones toward the photopic `g_cd_m2`, its rods toward the scotopic
    /// `g_rod_cd_m2` (as in the paper and pfstmo); the one-luminance models
    /// follow `g_cd_m2`.
    pub fn step_receptors(&mut self, params: &Params, g_cd_m2: f64, g_rod_cd_m2: f64, dt_s: f64) {
        let g = sanitise(g_cd_m2);
        let dt = if dt_s.is_finite() { dt_s.max(0.0) } else { 0.0 };
        match self {
            State::Pattanaik00 { cone_neural_cd_m2, rod_neural_cd_m2, cone_bleach, rod_bleach } => {
                let g_rod = sanitise(g_rod_cd_m2);
                *cone_neural_cd_m2 = first_order_step(*cone_neural_cd_m2, g, dt, CONE_NEURAL_TAU_S);
                *rod_neural_cd_m2 = first_order_step(*rod_neural_cd_m2, g_rod, dt, ROD_NEURAL_TAU_S);
                *cone_bleach = bleach_step(*cone_bleach, g, dt, CONE_BLEACH_TAU_S, CONE_I0);
                *rod_bleach = bleach_step(*rod_bleach, g_rod, dt, ROD_BLEACH_TAU_S, ROD_I0);
            }
            State::Scalar { lum_cd_m2 } => {
                *lum_cd_m2 = match params.model {
                    Model::Krawczyk05 => krawczyk_step(*lum_cd_m2, g, dt),
                    Model::EvSpeed => ev_speed_step(*lum_cd_m2, g, dt, params),
                    Model::Shot | Model::None | Model::Pattanaik00 => g,
                }
                .max(FLOOR);
            }
        }
    }

    /// The eye's combined adaptation luminance and its parts, for a grey
    /// scene ([`State::report_at`] with ratio 1).
    pub fn report(&self) -> EyeReport {
        self.report_at(1.0, None)
    }

    /// The eye's combined adaptation luminance (photopic cd/m²) and its
    /// parts, in a scene of level `scene_cd_m2` whose scotopic luminance is
    /// `scotopic_ratio` times its photopic one. The rods' adaptation
    /// (scotopic cd/m²) enters the blend divided by that ratio, so in the
    /// steady state the combined level is the photopic target whatever the
    /// scene's colour. The blend's rod weight `σ = 0.04/(0.04 + L)` is
    /// taken at the scene's level (which receptors see this light), or at
    /// the cones' without one: weighted by a receptor's own state, the
    /// weight moves toward the still-bleached rods as the cones adapt after
    /// a lights-off, and the level rises again for a second.
    pub fn report_at(&self, scotopic_ratio: f64, scene_cd_m2: Option<f64>) -> EyeReport {
        let scene = scene_cd_m2.filter(|v| v.is_finite() && *v > 0.0);
        let sr = if scotopic_ratio.is_finite() && scotopic_ratio > 0.0 { scotopic_ratio } else { 1.0 };
        match *self {
            State::Pattanaik00 { cone_neural_cd_m2, rod_neural_cd_m2, cone_bleach, rod_bleach } => {
                let cone = effective_adaptation(cone_neural_cd_m2, cone_bleach, CONE_BLEACH_TAU_S, CONE_I0);
                let rod = effective_adaptation(rod_neural_cd_m2, rod_bleach, ROD_BLEACH_TAU_S, ROD_I0);
                let s = rod_sensitivity(scene.unwrap_or(cone));
                let a = ((1.0 - s) * cone.ln() + s * (rod / sr).ln()).exp();
                EyeReport { adaptation_cd_m2: a, cone_cd_m2: cone, rod_cd_m2: rod, cone_bleach, rod_bleach }
            }
            State::Scalar { lum_cd_m2 } => EyeReport {
                adaptation_cd_m2: lum_cd_m2,
                cone_cd_m2: lum_cd_m2,
                rod_cd_m2: lum_cd_m2,
                cone_bleach: bleach_steady(lum_cd_m2, CONE_BLEACH_TAU_S, CONE_I0),
                rod_bleach: bleach_steady(lum_cd_m2, ROD_BLEACH_TAU_S, ROD_I0),
            },
        }
    }

    /// The combined adaptation luminance, cd/m².
    pub fn adaptation_cd_m2(&self) -> f64 {
        self.report().adaptation_cd_m2
    }
}

fn sanitise(l: f64) -> f64 {
    if l.is_finite() {
        l.clamp(FLOOR, 1e7)
    } else if l == f64::INFINITY {
        1e7
    } else {
        FLOOR
    }
}

/// EV-speed step: in EV (log2) the distance `d` to the target shrinks at
/// `v` EV/s while `|d| > 1.5`, then exponentially with `τ = 1.5/v` (the speed
/// is continuous at the knee). Integrated exactly.
pub fn ev_speed_step(a: f64, g: f64, dt_s: f64, p: &Params) -> f64 {
    const KNEE_EV: f64 = 1.5;
    let d = g.log2() - a.log2();
    let v = if d > 0.0 { p.ev_up_per_s } else { p.ev_down_per_s }.max(1e-9);
    let mut m = d.abs();
    let mut t = dt_s;
    if m > KNEE_EV {
        let t_lin = (m - KNEE_EV) / v;
        if t <= t_lin {
            m -= v * t;
            t = 0.0;
        } else {
            m = KNEE_EV;
            t -= t_lin;
        }
    }
    if t > 0.0 {
        m *= (-t * v / KNEE_EV).exp();
    }
    (g.log2() - d.signum() * m).exp2()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_tau_step_response_is_exact() {
        // (A(n dt) − A0)/(G − A0) = 1 − exp(−n dt/τ) within 1e-9.
        let (a0, g, tau) = (100.0, 0.1, CONE_NEURAL_TAU_S);
        for fps in [24.0, 30.0, 60.0, 120.0] {
            let dt = 1.0 / fps;
            let mut s = State::steady(Model::Pattanaik00, a0);
            for n in 1..=(2.0 * fps) as usize {
                s.step(&Params::default(), g, dt);
                let a = match s {
                    State::Pattanaik00 { cone_neural_cd_m2, .. } => cone_neural_cd_m2,
                    _ => unreachable!(),
                };
                let got = (a - a0) / (g - a0);
                let want = 1.0 - (-(n as f64) * dt / tau).exp();
                assert!((got - want).abs() < 1e-9, "fps {fps} n {n}: {got} vs {want}");
            }
        }
    }

    #[test]
    fn bleaching_stays_in_unit_interval() {
        for &g in &[0.0, 1e-7, 1.0, 1e3, 1e5, 1e7] {
            for &dt in &[1e-6, 1.0 / 24.0, 0.5, 1.0] {
                for (tau, i0) in [(CONE_BLEACH_TAU_S, CONE_I0), (ROD_BLEACH_TAU_S, ROD_I0)] {
                    let mut b = 1.0;
                    for _ in 0..1000 {
                        b = bleach_step(b, g, dt, tau, i0);
                        assert!(b > 0.0 && b <= 1.0, "B {b} at G {g} dt {dt}");
                    }
                    // Converges to the steady state.
                    let lambda = 1.0 / tau + g / i0;
                    if 1000.0 * dt * lambda > 30.0 {
                        assert!((b - bleach_steady(g, tau, i0)).abs() < 1e-4, "{b} {g} {tau}");
                    }
                }
            }
        }
        assert!((bleach_steady(1.0, CONE_BLEACH_TAU_S, CONE_I0) - 2e6 / (2e6 + 1.0)).abs() < 1e-12);
        assert!((bleach_steady(1.0, ROD_BLEACH_TAU_S, ROD_I0) - 0.04 / 1.04).abs() < 1e-12);
    }

    #[test]
    fn steady_state_is_a_fixed_point_and_effective_adaptation_inverts() {
        for &g in &[1e-6, 1e-3, 0.04, 1.0, 100.0, 1e5] {
            let mut s = State::steady(Model::Pattanaik00, g);
            let a = s.adaptation_cd_m2();
            assert!((a / g - 1.0).abs() < 1e-9, "{a} vs {g}");
            s.step(&Params::default(), g, 1.0);
            assert!((s.adaptation_cd_m2() / g - 1.0).abs() < 1e-9);
        }
    }

    #[test]
    fn frame_rate_invariance() {
        // A step from 100 to 0.1 cd/m² at t = 0; compare at t = 0.5, 1, 2 s.
        for model in [Model::Pattanaik00, Model::Krawczyk05, Model::EvSpeed] {
            let p = Params { model, ..Params::default() };
            let mut at = Vec::new();
            for fps in [24.0, 30.0, 60.0, 120.0] {
                let mut s = State::steady(model, 100.0);
                let mut v = Vec::new();
                let n = (2.0 * fps) as usize;
                for k in 1..=n {
                    s.step(&p, 0.1, 1.0 / fps);
                    let t = k as f64 / fps;
                    if [0.5, 1.0, 2.0].iter().any(|&c| (t - c).abs() < 1e-9) {
                        v.push(s.adaptation_cd_m2());
                    }
                }
                at.push(v);
            }
            for v in &at[1..] {
                for (a, b) in v.iter().zip(&at[0]) {
                    assert!((a / b - 1.0).abs() < 1e-6, "{model:?}: {a} vs {b}");
                }
            }
        }
    }

    #[test]
    fn krawczyk_is_slow_in_the_dark_and_fast_in_the_light() {
        let dark = krawczyk_step(1e-3, 2e-3, 0.1);
        let light = krawczyk_step(100.0, 200.0, 0.1);
        let fd = (dark - 1e-3) / 1e-3;
        let fl = (light - 100.0) / 100.0;
        assert!(fl > fd, "{fl} {fd}");
        // Light: τ ≈ 0.1 s.
        assert!((fl - (1.0 - (-1.0f64).exp())).abs() < 0.01);
    }

    #[test]
    fn ev_speed_moves_linearly_then_exponentially() {
        let p = Params { model: Model::EvSpeed, ..Params::default() };
        // 10 EV below the target, brightening at 3 EV/s: after 1 s, 3 EV closer.
        let a = ev_speed_step(1.0, 1024.0, 1.0, &p);
        assert!((a.log2() - 3.0).abs() < 1e-12);
        // Darkening at 1 EV/s.
        let a = ev_speed_step(1024.0, 1.0, 1.0, &p);
        assert!((a.log2() - 9.0).abs() < 1e-12);
        // Never overshoots.
        let a = ev_speed_step(1.0, 2.0, 100.0, &p);
        assert!(a <= 2.0 && a > 1.999);
    }

    #[test]
    fn hostile_targets_keep_the_state_finite() {
        for model in [Model::Pattanaik00, Model::Krawczyk05, Model::EvSpeed] {
            let p = Params { model, ..Params::default() };
            let mut s = State::steady(model, f64::NAN);
            for g in [0.0, f64::NAN, f64::INFINITY, -5.0, 1e300, 1e-300] {
                s.step(&p, g, 1.0 / 24.0);
                let r = s.report();
                assert!(r.adaptation_cd_m2.is_finite() && r.adaptation_cd_m2 > 0.0, "{model:?} {g}");
            }
        }
    }
}
