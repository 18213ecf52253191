//! Gaussian radial basis functions on a grid (thesis §3.2.2): centres on a regular grid over the
//! observation's bounds, a width per dimension, optionally normalised to sum to one, and
//! optionally periodic dimensions (an oscillator's phase).
//!
//! `Φ_i(s) = exp(−Σ_d (s_d − μ_{i,d})² / (2σ_d²))`. Centres further than `cutoff` widths away
//! in any dimension contribute nothing (truncated), which keeps the features sparse: a 4-D grid
//! activates at most `(2⌈cutoff·σ/spacing⌉ + 1)^4` of them.

use serde::{Deserialize, Serialize};

use super::features::{FeatureVec, Features};

/// An RBF grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RbfGrid {
    lo: Vec<f64>,
    hi: Vec<f64>,
    counts: Vec<usize>,
    sigma: Vec<f64>,
    periodic: Vec<bool>,
    normalized: bool,
    cutoff: f64,
}

/// A grid that cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid RBF grid: {0}")]
pub struct RbfError(String);

impl RbfGrid {
    /// Centres `counts[d]` per dimension from `lo[d]` to `hi[d]` (both ends included, or for a
    /// periodic dimension evenly around the period), width `width` grid spacings.
    pub fn new(lo: &[f64], hi: &[f64], counts: &[usize], width: f64) -> Result<RbfGrid, RbfError> {
        let d = lo.len();
        if d == 0 || hi.len() != d || counts.len() != d {
            return Err(RbfError("lo, hi and counts must have the same, non-zero length".into()));
        }
        if counts.iter().any(|c| *c < 2) {
            return Err(RbfError("every dimension needs at least 2 centres".into()));
        }
        if lo.iter().zip(hi).any(|(l, h)| h <= l || h.is_nan() || l.is_nan()) {
            return Err(RbfError("every hi must exceed its lo".into()));
        }
        if !(width > 0.0 && width.is_finite()) {
            return Err(RbfError(format!("width must be positive, got {width}")));
        }
        let sigma = (0..d).map(|i| width * (hi[i] - lo[i]) / (counts[i] - 1) as f64).collect();
        Ok(RbfGrid {
            lo: lo.to_vec(),
            hi: hi.to_vec(),
            counts: counts.to_vec(),
            sigma,
            periodic: vec![false; d],
            normalized: false,
            cutoff: 2.5,
        })
    }

    /// Makes dimension `d` periodic over [lo, hi) (its spacing becomes period / count).
    pub fn periodic(mut self, d: usize) -> Self {
        self.periodic[d] = true;
        // Same width in spacings, with the periodic spacing period / count.
        self.sigma[d] *= (self.counts[d] - 1) as f64 / self.counts[d] as f64;
        self
    }

    /// Normalised RBFs: the active features sum to one.
    pub fn normalized(mut self, on: bool) -> Self {
        self.normalized = on;
        self
    }

    /// Truncation distance in widths (default 2.5).
    pub fn cutoff(mut self, widths: f64) -> Self {
        self.cutoff = widths;
        self
    }

    fn spacing(&self, d: usize) -> f64 {
        if self.periodic[d] {
            (self.hi[d] - self.lo[d]) / self.counts[d] as f64
        } else {
            (self.hi[d] - self.lo[d]) / (self.counts[d] - 1) as f64
        }
    }

    fn window(&self, d: usize) -> usize {
        (self.cutoff * self.sigma[d] / self.spacing(d)).ceil() as usize
    }
}

/// Per-dimension active centres and their 1-D Gaussian factors.
const MAX_DIMS: usize = 8;
const MAX_WINDOW: usize = 16;

impl Features for RbfGrid {
    fn len(&self) -> usize {
        self.counts.iter().product()
    }

    fn max_active(&self) -> usize {
        (0..self.counts.len()).map(|d| (2 * self.window(d) + 1).min(self.counts[d])).product()
    }

    fn compute(&self, obs: &[f64], out: &mut FeatureVec) {
        out.clear();
        let dims = self.counts.len().min(MAX_DIMS);
        let mut idx = [[0usize; MAX_WINDOW]; MAX_DIMS];
        let mut fac = [[0f64; MAX_WINDOW]; MAX_DIMS];
        let mut n = [0usize; MAX_DIMS];
        for d in 0..dims {
            let spacing = self.spacing(d);
            let w = self.window(d).min(MAX_WINDOW / 2 - 1) as isize;
            let count = self.counts[d] as isize;
            let x = if self.periodic[d] {
                self.lo[d] + (obs[d] - self.lo[d]).rem_euclid(self.hi[d] - self.lo[d])
            } else {
                obs[d].clamp(self.lo[d], self.hi[d])
            };
            let u = (x - self.lo[d]) / spacing;
            let c = u.round() as isize;
            for k in (c - w)..=(c + w) {
                let (centre_index, centre) = if self.periodic[d] {
                    (k.rem_euclid(count), self.lo[d] + k as f64 * spacing)
                } else if (0..count).contains(&k) {
                    (k, self.lo[d] + k as f64 * spacing)
                } else {
                    continue;
                };
                let z = (x - centre) / self.sigma[d];
                idx[d][n[d]] = centre_index as usize;
                fac[d][n[d]] = (-0.5 * z * z).exp();
                n[d] += 1;
            }
        }
        // The cartesian product of the per-dimension windows (an odometer over them).
        let mut pos = [0usize; MAX_DIMS];
        let mut sum = 0.0;
        'outer: loop {
            let mut flat = 0;
            let mut value = 1.0;
            for d in 0..dims {
                flat = flat * self.counts[d] + idx[d][pos[d]];
                value *= fac[d][pos[d]];
            }
            out.push(flat, value);
            sum += value;
            for d in (0..dims).rev() {
                pos[d] += 1;
                if pos[d] < n[d] {
                    continue 'outer;
                }
                pos[d] = 0;
            }
            break;
        }
        if self.normalized && sum > 0.0 {
            for v in &mut out.val {
                *v /= sum;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_centre_on_the_observation_is_one_and_neighbours_follow_the_gaussian() {
        let g = RbfGrid::new(&[0.0, 0.0], &[1.0, 1.0], &[11, 11], 1.0).expect("grid");
        let mut f = FeatureVec::default();
        g.compute(&[0.5, 0.5], &mut f);
        let at = |i: usize| f.idx.iter().position(|j| *j == i).map(|p| f.val[p]);
        assert_eq!(at(5 * 11 + 5), Some(1.0));
        // One spacing away in one dimension with σ = one spacing: e^(−1/2).
        assert!((at(5 * 11 + 6).expect("active") - (-0.5f64).exp()).abs() < 1e-12);
        assert!(f.idx.len() <= g.max_active());
        let n = g.clone().normalized(true);
        n.compute(&[0.37, 0.81], &mut f);
        assert!((f.val.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn periodic_dimensions_wrap_around() {
        let g = RbfGrid::new(&[0.0], &[1.0], &[10], 1.0).expect("grid").periodic(0);
        let mut a = FeatureVec::default();
        let mut b = FeatureVec::default();
        g.compute(&[0.02], &mut a);
        g.compute(&[1.02], &mut b);
        assert_eq!(a.idx, b.idx);
        assert!(a.val.iter().zip(&b.val).all(|(x, y)| (x - y).abs() < 1e-12));
        assert!(a.idx.contains(&9), "the last centre neighbours the first");
    }
}
