//! A log-luminance histogram on the global grid ([`crate::grid`]).

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::grid::{bin_lower_ln, bin_of_ln, grid_bins, BINS_PER_LN};

/// A weighted histogram of `ln L` on the global grid (weights in f64).
#[derive(Debug, Clone, PartialEq)]
pub struct LogHistogram {
    /// Weight per global bin.
    pub bins: Vec<f64>,
}

impl Default for LogHistogram {
    fn default() -> Self {
        LogHistogram { bins: vec![0.0; grid_bins()] }
    }
}

impl LogHistogram {
    /// Adds `weight` at luminance `ln_l`.
    #[inline]
    pub fn add(&mut self, ln_l: f64, weight: f64) {
        self.bins[bin_of_ln(ln_l)] += weight;
    }

    /// Sum of all weights.
    pub fn total(&self) -> f64 {
        self.bins.iter().sum()
    }

    /// `self += other · w`.
    pub fn add_scaled(&mut self, other: &LogHistogram, w: f64) {
        for (a, b) in self.bins.iter_mut().zip(&other.bins) {
            *a += b * w;
        }
    }

    /// Index of the first and last non-empty bin.
    pub fn occupied(&self) -> Option<(usize, usize)> {
        let lo = self.bins.iter().position(|&v| v > 0.0)?;
        let hi = self.bins.iter().rposition(|&v| v > 0.0)?;
        Some((lo, hi))
    }

    /// Luminance (cd/m², bin centre) at which the cumulative weight first reaches `q` of the total.
    pub fn quantile_cd_m2(&self, q: f64) -> Option<f64> {
        let total = self.total();
        if total <= 0.0 {
            return None;
        }
        let mut acc = 0.0;
        for (i, v) in self.bins.iter().enumerate() {
            acc += v;
            if acc >= q * total {
                return Some((bin_lower_ln(i) + 0.5 / BINS_PER_LN).exp());
            }
        }
        None
    }
}

/// Stored sparsely: the first occupied bin and the weights up to the last.
#[derive(Serialize, Deserialize)]
struct Sparse {
    first: usize,
    weights: Vec<f64>,
}

impl Serialize for LogHistogram {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let sparse = match self.occupied() {
            Some((lo, hi)) => Sparse { first: lo, weights: self.bins[lo..=hi].to_vec() },
            None => Sparse { first: 0, weights: vec![] },
        };
        sparse.serialize(s)
    }
}

impl<'de> Deserialize<'de> for LogHistogram {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let sparse = Sparse::deserialize(d)?;
        let mut h = LogHistogram::default();
        if sparse.first + sparse.weights.len() > h.bins.len() {
            return Err(serde::de::Error::custom("histogram longer than the global grid"));
        }
        if sparse.weights.iter().any(|w| !w.is_finite() || *w < 0.0) {
            return Err(serde::de::Error::custom("histogram weight not finite or negative"));
        }
        h.bins[sparse.first..sparse.first + sparse.weights.len()].copy_from_slice(&sparse.weights);
        Ok(h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sparse_round_trip() {
        let mut h = LogHistogram::default();
        h.add(1.0, 2.0);
        h.add(3.0, 0.5);
        let s = serde_json::to_string(&h).unwrap();
        let back: LogHistogram = serde_json::from_str(&s).unwrap();
        assert_eq!(h, back);
        assert!(s.len() < 2000);
    }
}
