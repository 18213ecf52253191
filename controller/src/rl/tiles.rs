//! Tile coding (Sutton and Barto, 2nd ed., §9.5.4): `tilings` grids of `tiles` tiles per
//! dimension over the observation's bounds, each shifted by a fraction of a tile along the
//! asymmetric displacement (1, 3, 5, …), taken modulo one tile so that every tiling resolves
//! every dimension into `tiles` (or `tiles + 1`) cells. Every observation activates exactly one
//! tile per tiling, with value 1.

use serde::{Deserialize, Serialize};

use super::features::{FeatureVec, Features};

/// A tile coder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TileCoder {
    lo: Vec<f64>,
    hi: Vec<f64>,
    tiles: usize,
    tilings: usize,
}

impl TileCoder {
    /// `tilings` tilings of `tiles` per dimension over [lo, hi].
    pub fn new(lo: &[f64], hi: &[f64], tiles: usize, tilings: usize) -> TileCoder {
        TileCoder { lo: lo.to_vec(), hi: hi.to_vec(), tiles: tiles.max(1), tilings: tilings.max(1) }
    }

    /// Tiles per tiling: one extra per dimension, to cover the shifted grids.
    fn per_tiling(&self) -> usize {
        (self.tiles + 1).pow(self.lo.len() as u32)
    }
}

impl Features for TileCoder {
    fn len(&self) -> usize {
        self.tilings * self.per_tiling()
    }

    fn max_active(&self) -> usize {
        self.tilings
    }

    fn compute(&self, obs: &[f64], out: &mut FeatureVec) {
        out.clear();
        let per = self.per_tiling();
        for t in 0..self.tilings {
            let mut flat = 0;
            for (d, x) in obs.iter().enumerate().take(self.lo.len()) {
                let width = (self.hi[d] - self.lo[d]) / self.tiles as f64;
                let u = (x.clamp(self.lo[d], self.hi[d]) - self.lo[d]) / width;
                // Tiling t is displaced by t·(2d + 1)/tilings of a tile in dimension d, wrapped
                // to less than one tile: an offset beyond a tile would push the top of the range
                // past the last cell and lump it into one.
                let shift = ((t * (2 * d + 1)) % self.tilings) as f64 / self.tilings as f64;
                let cell = ((u + shift).floor() as usize).min(self.tiles);
                flat = flat * (self.tiles + 1) + cell;
            }
            out.push(t * per + flat, 1.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_tile_per_tiling_and_nearby_points_share_most() {
        let c = TileCoder::new(&[-1.2, -0.07], &[0.6, 0.07], 8, 8);
        assert_eq!(c.len(), 8 * 81);
        let (mut a, mut b) = (FeatureVec::default(), FeatureVec::default());
        c.compute(&[-0.5, 0.0], &mut a);
        c.compute(&[-0.49, 0.0], &mut b);
        assert_eq!(a.idx.len(), 8);
        let shared = a.idx.iter().filter(|i| b.idx.contains(i)).count();
        assert!((5..8).contains(&shared), "{shared}");
        c.compute(&[0.4, 0.06], &mut b);
        assert_eq!(a.idx.iter().filter(|i| b.idx.contains(i)).count(), 0);
    }

    /// Sweeps dimension `d` over [lo, hi) in 10 000 samples, the other dimensions at their
    /// middle, and returns for tiling `t` the number of distinct cells and the widest run of
    /// samples that share one cell, as a fraction of the range.
    fn cells_along(c: &TileCoder, t: usize, d: usize) -> (usize, f64) {
        const N: usize = 10_000;
        let mut seen = std::collections::BTreeSet::new();
        let (mut run, mut widest, mut last) = (0usize, 0usize, usize::MAX);
        let mut f = FeatureVec::default();
        let dims = c.lo.len();
        for k in 0..N {
            let mut obs: Vec<f64> = (0..dims).map(|i| 0.5 * (c.lo[i] + c.hi[i])).collect();
            obs[d] = c.lo[d] + (c.hi[d] - c.lo[d]) * k as f64 / N as f64;
            c.compute(&obs, &mut f);
            let cell = f.idx[t];
            run = if cell == last { run + 1 } else { 1 };
            widest = widest.max(run);
            last = cell;
            seen.insert(cell);
        }
        (seen.len(), widest as f64 / N as f64)
    }

    #[test]
    fn every_tiling_resolves_every_dimension_into_all_its_tiles() {
        // MountainCar (8 tilings of 8 × 8), Acrobot (8 tilings of 5⁶) and an odd case. A tiling
        // shifted by a fraction f of a tile cuts a dimension into `tiles` cells when f = 0 and
        // `tiles + 1` otherwise (a part-cell at each end), and no cell is wider than a tile.
        for (dims, tiles, tilings) in [(2, 8, 8), (6, 5, 8), (4, 3, 5)] {
            let c = TileCoder::new(&vec![-1.0; dims], &vec![1.0; dims], tiles, tilings);
            for t in 0..tilings {
                for d in 0..dims {
                    let shifted = (t * (2 * d + 1)) % tilings != 0;
                    let (cells, widest) = cells_along(&c, t, d);
                    let where_ = format!("{tiles} tiles, tiling {t}, dimension {d}");
                    assert_eq!(cells, tiles + usize::from(shifted), "{where_}");
                    assert!(widest <= 1.0 / tiles as f64 + 1e-4, "{where_}: a cell spans {widest} of the range");
                }
            }
        }
    }
}
