//! The fixed global log-luminance grid every frame's histogram lives on
//! (docs/science.md §3.3): 1/64 ln unit from ln 1e-7 to ln 1e7, fine enough
//! that re-binning into Ward 97's 100 bins over a frame's own range moves
//! the curve by well under 0.1 L*. A leaf: the luminance range every stage
//! clamps to, and the bins histograms share so that they blend bin by bin
//! through time.

/// Lowest luminance the grid holds, cd/m² (docs/science.md §0 visible range).
pub const LUM_MIN_CD_M2: f64 = 1e-7;
/// Highest luminance the grid holds, cd/m².
pub const LUM_MAX_CD_M2: f64 = 1e7;
/// Bins per natural-log unit.
pub const BINS_PER_LN: f64 = 64.0;

/// `ln` of [`LUM_MIN_CD_M2`].
pub fn grid_ln_min() -> f64 {
    LUM_MIN_CD_M2.ln()
}

/// `ln` of [`LUM_MAX_CD_M2`].
pub fn grid_ln_max() -> f64 {
    LUM_MAX_CD_M2.ln()
}

/// Number of bins on the global grid.
pub fn grid_bins() -> usize {
    ((grid_ln_max() - grid_ln_min()) * BINS_PER_LN).ceil() as usize
}

/// Lower edge (ln cd/m²) of global bin `i`.
pub fn bin_lower_ln(i: usize) -> f64 {
    grid_ln_min() + i as f64 / BINS_PER_LN
}

/// Global bin of `ln L`, clamped to the grid.
#[inline]
pub fn bin_of_ln(ln_l: f64) -> usize {
    let b = ((ln_l - grid_ln_min()) * BINS_PER_LN).floor();
    (b.max(0.0) as usize).min(grid_bins() - 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_covers_visible_range() {
        assert_eq!(bin_of_ln(grid_ln_min()), 0);
        assert_eq!(bin_of_ln(grid_ln_max() + 5.0), grid_bins() - 1);
        assert_eq!(bin_of_ln(f64::NEG_INFINITY), 0);
        let b = bin_of_ln(0.0);
        assert!(bin_lower_ln(b) <= 0.0 && bin_lower_ln(b + 1) > 0.0);
    }
}
