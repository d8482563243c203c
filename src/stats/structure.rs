//! The structure grid for cut detection (docs/science.md §7): log
//! luminance on a grid twice as fine as the 1° cells, high-pass filtered so
//! that what is left is reflectance edges, which a change of illumination
//! leaves alone (lights going off or on, a flash, a sunrise), and a scene
//! cut does not.

use serde::{Deserialize, Serialize};

/// High-pass values are clamped to ± this many ln units, so that a single
/// firefly or the sun disk cannot dominate the correlation.
pub const CLAMP_LN: f32 = 2.0;
/// Quantisation step of the stored high-pass values, ln units.
const STEP_LN: f32 = CLAMP_LN / 127.0;
/// Largest shift, in grid blocks, over which two frames are aligned (a pan
/// of up to 3° a frame, 72°/s at 24 fps).
pub const MAX_SHIFT: i32 = 6;
/// A block holds an edge when its high-pass value is at least this, ln
/// (6 %: the fine texture of a photograph, not the flat of a sky or black).
const EDGE_LN: f32 = 0.06;
/// A cut replaces the edges of most of the frame: the change counts in full
/// when at least this fraction of the blocks holds an edge in either frame,
/// and in proportion below it (a small thing moving over a plain ground).
pub const FULL_COVERAGE: f64 = 0.3;

/// One frame's high-pass log-luminance grid, quantised to `i8` steps of
/// [`CLAMP_LN`]`/127` ln.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Structure {
    /// Blocks across.
    pub nx: usize,
    /// Blocks down.
    pub ny: usize,
    /// High-pass `ln L` per block, row-major.
    #[serde(with = "hex")]
    pub values: Vec<i8>,
}

impl Structure {
    /// From the mean luminance of each block (cd/m²): `ln` (floored at
    /// 1e-7), minus the mean of its 3 × 3 neighbourhood (cut at the
    /// border), clamped and quantised.
    pub fn from_block_means(nx: usize, ny: usize, mean_cd_m2: &[f64]) -> Structure {
        let ln: Vec<f32> = mean_cd_m2.iter().map(|&v| v.max(1e-7).ln() as f32).collect();
        let mut values = Vec::with_capacity(nx * ny);
        for y in 0..ny {
            for x in 0..nx {
                let (mut s, mut n) = (0.0f32, 0.0f32);
                for yy in y.saturating_sub(1)..(y + 2).min(ny) {
                    for xx in x.saturating_sub(1)..(x + 2).min(nx) {
                        s += ln[yy * nx + xx];
                        n += 1.0;
                    }
                }
                let h = (ln[y * nx + x] - s / n).clamp(-CLAMP_LN, CLAMP_LN);
                values.push((h / STEP_LN).round() as i8);
            }
        }
        Structure { nx, ny, values }
    }

    /// How much the structure changed from `prev` to `self`: `1 − r`, where
    /// `r` is the largest correlation of the two grids over shifts of up to
    /// [`MAX_SHIFT`] blocks each way (0 = the same edges, 1 = unrelated),
    /// times the share of the frame whose edges it is about ([`Structure::coverage`]
    /// over [`FULL_COVERAGE`], at most 1). Grids without edges, or of
    /// different sizes, score 0: there is nothing to compare, and a missed
    /// cut costs less than a false one.
    pub fn change_from(&self, prev: &Structure) -> f64 {
        if (self.nx, self.ny) != (prev.nx, prev.ny) || self.values.is_empty() {
            return 0.0;
        }
        let (nx, ny) = (self.nx as i32, self.ny as i32);
        // An edge-free frame (black, or flat): nothing to compare.
        let energy = |v: &[i8]| v.iter().map(|&a| (a as f64).powi(2)).sum::<f64>();
        let floor = 0.01 / (STEP_LN as f64).powi(2) * self.values.len() as f64; // 0.1 ln RMS
        if energy(&self.values) < floor || energy(&prev.values) < floor {
            return 0.0;
        }
        let mut best = f64::NEG_INFINITY;
        for dy in -MAX_SHIFT..=MAX_SHIFT {
            for dx in -MAX_SHIFT..=MAX_SHIFT {
                let (mut sab, mut saa, mut sbb) = (0.0f64, 0.0f64, 0.0f64);
                for y in 0.max(-dy)..ny.min(ny - dy) {
                    let (ra, rb) = ((y * nx) as usize, ((y + dy) * nx) as usize);
                    for x in 0.max(-dx)..nx.min(nx - dx) {
                        let a = prev.values[ra + x as usize] as f64;
                        let b = self.values[rb + (x + dx) as usize] as f64;
                        sab += a * b;
                        saa += a * a;
                        sbb += b * b;
                    }
                }
                if saa > 0.0 && sbb > 0.0 {
                    best = best.max(sab / (saa * sbb).sqrt());
                }
            }
        }
        if best.is_finite() {
            (1.0 - best).clamp(0.0, 2.0) * (self.coverage(prev) / FULL_COVERAGE).min(1.0)
        } else {
            0.0
        }
    }

    /// The fraction of blocks that hold an edge (high-pass at least 0.06 ln) in `self` or
    /// in `prev` (grids of one size).
    pub fn coverage(&self, prev: &Structure) -> f64 {
        let edge = (EDGE_LN / STEP_LN).round() as i32;
        let n = self
            .values
            .iter()
            .zip(&prev.values)
            .filter(|(&a, &b)| (a as i32).abs().max((b as i32).abs()) >= edge)
            .count();
        n as f64 / self.values.len().max(1) as f64
    }
}

/// Quantised values as text: two hex digits a value (small in JSON).
pub(crate) mod hex {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &[i8], s: S) -> Result<S::Ok, S::Error> {
        use std::fmt::Write as _;
        let mut t = String::with_capacity(2 * v.len());
        for &b in v {
            let _ = write!(t, "{:02x}", b as u8);
        }
        s.serialize_str(&t)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<i8>, D::Error> {
        let t = String::deserialize(d)?;
        if t.len() % 2 != 0 {
            return Err(serde::de::Error::custom("odd number of hex digits"));
        }
        (0..t.len() / 2)
            .map(|i| {
                u8::from_str_radix(t.get(2 * i..2 * i + 2).unwrap_or("zz"), 16)
                    .map(|b| b as i8)
                    .map_err(|_| serde::de::Error::custom("not hex"))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(nx: usize, ny: usize, seed: u64) -> Vec<f64> {
        (0..nx * ny)
            .map(|i| {
                let h = (i as u64 ^ seed).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40;
                1.0 + (h % 1000) as f64 / 10.0
            })
            .collect()
    }

    #[test]
    fn illumination_leaves_structure_alone_and_a_new_scene_does_not() {
        let (nx, ny) = (40, 24);
        let a = scene(nx, ny, 1);
        let s = Structure::from_block_means(nx, ny, &a);
        // 1000× darker, with a smooth gradient of light across the frame.
        let dim: Vec<f64> =
            a.iter().enumerate().map(|(i, v)| v * 1e-3 * (1.0 + (i % nx) as f64 / 20.0)).collect();
        assert!(Structure::from_block_means(nx, ny, &dim).change_from(&s) < 0.1);
        // Shifted by one block (a pan).
        let pan: Vec<f64> = (0..nx * ny).map(|i| a[(i / nx) * nx + (i % nx).saturating_sub(1)]).collect();
        assert!(Structure::from_block_means(nx, ny, &pan).change_from(&s) < 0.2);
        let other = Structure::from_block_means(nx, ny, &scene(nx, ny, 99));
        assert!(other.change_from(&s) > 0.8, "{}", other.change_from(&s));
        // A flat frame has nothing to compare.
        let flat = Structure::from_block_means(nx, ny, &vec![1e-9; nx * ny]);
        assert_eq!(flat.change_from(&s), 0.0);
    }
}
