//! Tile coding (Sutton and Barto, 2nd ed., §9.5.4): `tilings` grids of `tiles` tiles per
//! dimension over the observation's bounds, each shifted by a fraction of a tile along the
//! asymmetric displacement (1, 3, 5, …). Every observation activates exactly one tile per
//! tiling, with value 1.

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
                let shift = (t * (2 * d + 1)) as f64 / self.tilings as f64;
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
}
