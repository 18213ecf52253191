//! Linear features of an observation: the interface shared by RBF grids and tile coding.
//!
//! Features are sparse: each observation activates a few of them. [`FeatureVec`] holds the
//! active ones as (index, value) pairs in buffers allocated once, so computing them in the
//! learning loop allocates nothing.

/// The active features of one observation.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FeatureVec {
    /// Indices of the active features.
    pub idx: Vec<usize>,
    /// Their values.
    pub val: Vec<f64>,
}

impl FeatureVec {
    /// Empty, with room for `capacity` active features.
    pub fn with_capacity(capacity: usize) -> Self {
        FeatureVec { idx: Vec::with_capacity(capacity), val: Vec::with_capacity(capacity) }
    }

    /// Removes every feature (keeps the capacity).
    pub fn clear(&mut self) {
        self.idx.clear();
        self.val.clear();
    }

    /// Adds one active feature.
    pub fn push(&mut self, idx: usize, val: f64) {
        self.idx.push(idx);
        self.val.push(val);
    }

    /// `Σ w[offset + i] · φ_i`.
    pub fn dot(&self, weights: &[f64], offset: usize) -> f64 {
        self.idx.iter().zip(&self.val).map(|(i, v)| weights[offset + i] * v).sum()
    }
}

/// A feature map from observations to sparse feature vectors.
pub trait Features: Send + Sync {
    /// Number of features (per action).
    fn len(&self) -> usize;
    /// Whether there are no features.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Most features one observation activates.
    fn max_active(&self) -> usize;
    /// Writes the active features of `obs` into `out` (cleared first).
    fn compute(&self, obs: &[f64], out: &mut FeatureVec);
}
