//! The displays' transfer functions: sRGB's is in the parent module; here
//! SMPTE ST 2084 (PQ) and ARIB STD-B67 / BT.2100 hybrid log-gamma (HLG).

/// A display's transfer function (how its codes give light).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Transfer {
    /// The sRGB curve, relative to the display's peak.
    Srgb,
    /// SMPTE ST 2084 of absolute light, 1.0 = 10,000 cd/m².
    Pq,
    /// The HLG OETF of scene light (the display's OOTF inverted first).
    Hlg,
}

/// PQ's reference peak, cd/m².
pub const PQ_PEAK_CD_M2: f64 = 10_000.0;

// SMPTE ST 2084's constants.
const M1: f64 = 2610.0 / 16384.0;

pub(super) const M2: f64 = 2523.0 / 4096.0 * 128.0;

pub(super) const C1: f64 = 3424.0 / 4096.0;

pub(super) const C2: f64 = 2413.0 / 4096.0 * 32.0;

pub(super) const C3: f64 = 2392.0 / 4096.0 * 32.0;

/// The SMPTE ST 2084 (PQ) inverse EOTF: code value in [0, 1] of light `l`
/// relative to 10,000 cd/m².
pub fn pq_encode(l: f64) -> f64 {
    let y = l.clamp(0.0, 1.0).powf(M1);
    ((C1 + C2 * y) / (1.0 + C3 * y)).powf(M2)
}

/// The PQ EOTF: light relative to 10,000 cd/m² of a code value in [0, 1].
pub fn pq_decode(e: f64) -> f64 {
    let p = e.clamp(0.0, 1.0).powf(1.0 / M2);
    ((p - C1).max(0.0) / (C2 - C3 * p)).powf(1.0 / M1)
}

pub(super) const HLG_A: f64 = 0.178_832_77;

pub(super) const HLG_B: f64 = 1.0 - 4.0 * HLG_A;

pub(super) const HLG_C: f64 = 0.559_910_73; // 0.5 − a ln(4a)

/// The HLG OETF (Rec. BT.2100): code value of scene light `e` in [0, 1].
pub fn hlg_oetf(e: f64) -> f64 {
    let e = e.clamp(0.0, 1.0);
    if e <= 1.0 / 12.0 {
        (3.0 * e).sqrt()
    } else {
        HLG_A * (12.0 * e - HLG_B).ln() + HLG_C
    }
}

/// The inverse HLG OETF: scene light of a code value in [0, 1].
pub fn hlg_inverse_oetf(v: f64) -> f64 {
    let v = v.clamp(0.0, 1.0);
    if v <= 0.5 {
        v * v / 3.0
    } else {
        (((v - HLG_C) / HLG_A).exp() + HLG_B) / 12.0
    }
}

/// The HLG system gamma of a display of peak `lw_cd_m2` (BT.2100 note 5e,
/// extended form: 1.2 at 1000 cd/m²).
pub fn hlg_gamma(lw_cd_m2: f64) -> f64 {
    1.2 + 0.42 * (lw_cd_m2.max(1.0) / 1000.0).log10()
}
