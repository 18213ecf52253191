//! Extremely randomised trees for regression (Geurts, Ernst and Wehenkel 2006; thesis
//! Algorithm 3): M unpruned trees, each split chosen as the best of K random splits, each on a
//! random attribute at a cut-point drawn uniformly between the attribute's minimum and maximum
//! in the node; a node becomes a leaf below n_min samples, or when its attributes or outputs are
//! constant. The score is the relative variance reduction. Trees are built in parallel (rayon),
//! each from its own seed derived from the ensemble's, so that they differ and the same seed
//! gives the same ensemble.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Ensemble settings.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ExtraTreesParams {
    /// M: number of trees.
    pub trees: usize,
    /// K: random attributes tried per node (clamped to the number of attributes).
    pub k: usize,
    /// n_min: fewest samples a node needs to be split.
    pub n_min: usize,
}

/// A node in 16 bytes: a leaf (`attr == LEAF`, `value` its output) or a split on `attr` at
/// `value`, whose left child follows it and whose right child is at `right`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
struct Node {
    value: f64,
    attr: u32,
    right: u32,
}

const LEAF: u32 = u32::MAX;

/// One tree, its nodes in depth-first order (the root first, every left child right after its
/// parent), so that a descent mostly reads forward.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tree {
    nodes: Vec<Node>,
    /// The leaf each training sample fell in (kept only in memory, for [`ExtraTrees::refit_leaves`]).
    #[serde(skip)]
    leaf_of: Vec<u32>,
}

impl Tree {
    /// The prediction for `x`.
    pub fn predict(&self, x: &[f64]) -> f64 {
        let mut i = 0;
        loop {
            let n = self.nodes[i];
            if n.attr == LEAF {
                return n.value;
            }
            i = if x[n.attr as usize] < n.value { i + 1 } else { n.right as usize };
        }
    }

    /// Adds this tree's prediction for every action `a < out.len()` to `out[a]`, the action being
    /// attribute `action_attr` of `x` (its value in `x` is ignored). One descent serves all
    /// actions: it branches only where the tree splits on the action.
    pub fn add_for_actions(&self, x: &[f64], action_attr: usize, out: &mut [f64]) {
        let all: u32 = if out.len() >= 32 { u32::MAX } else { (1u32 << out.len()) - 1 };
        let mut stack = [(0u32, 0u32); 64];
        stack[0] = (0, all);
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let (i, mask) = stack[top];
            let n = self.nodes[i as usize];
            if n.attr == LEAF {
                let mut m = mask;
                while m != 0 {
                    out[m.trailing_zeros() as usize] += n.value;
                    m &= m - 1;
                }
            } else if n.attr as usize == action_attr {
                let below: u32 = (0..out.len().min(32)).filter(|a| (*a as f64) < n.value).fold(0, |m, a| m | (1 << a));
                for (child, m) in [(i + 1, mask & below), (n.right, mask & !below)] {
                    if m != 0 && top < stack.len() {
                        stack[top] = (child, m);
                        top += 1;
                    }
                }
            } else {
                stack[top] = (if x[n.attr as usize] < n.value { i + 1 } else { n.right }, mask);
                top += 1;
            }
        }
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether the tree has no node (never, once built).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }
}

/// A training set: `n` rows of `d` attributes, row-major, and one output per row.
#[derive(Clone, Copy, Debug)]
pub struct Samples<'a> {
    /// Attributes, `n × d`.
    pub x: &'a [f64],
    /// Outputs, `n`.
    pub y: &'a [f64],
    /// Attributes per row.
    pub d: usize,
}

/// The attributes column by column, so that a node's scan of one attribute reads one array.
struct Columns {
    values: Vec<f64>,
    n: usize,
}

impl Columns {
    fn new(data: Samples<'_>) -> Columns {
        let n = data.y.len();
        let mut values = vec![0.0; n * data.d];
        for i in 0..n {
            for a in 0..data.d {
                values[a * n + i] = data.x[i * data.d + a];
            }
        }
        Columns { values, n }
    }

    #[inline]
    fn get(&self, attr: usize, i: usize) -> f64 {
        self.values[attr * self.n + i]
    }
}

/// A fitted ensemble.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExtraTrees {
    trees: Vec<Tree>,
    d: usize,
}

impl ExtraTrees {
    /// Fits an ensemble to `data`, the trees in parallel.
    pub fn fit(data: Samples<'_>, params: ExtraTreesParams, seed: u64) -> ExtraTrees {
        let cols = Columns::new(data);
        let cols = &cols;
        let trees = (0..params.trees.max(1))
            .into_par_iter()
            .map(|t| {
                // Distinct, reproducible seeds per tree.
                let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (0x9E37_79B9_7F4A_7C15u64.wrapping_mul(t as u64 + 1)));
                build_tree(data, cols, params, &mut rng)
            })
            .collect();
        ExtraTrees { trees, d: data.d }
    }

    /// The ensemble's prediction: the mean of its trees'.
    pub fn predict(&self, x: &[f64]) -> f64 {
        self.trees.iter().map(|t| t.predict(x)).sum::<f64>() / self.trees.len() as f64
    }

    /// Keeps every tree's structure and sets each leaf to the mean of the new outputs `y` of the
    /// training samples that fell in it (the same samples, in the same order, as at `fit`).
    /// Ernst et al. (2005) freeze the structures this way once FQI's iterations have settled.
    /// False if the trees were loaded from a file (no memberships) or `y` has another length.
    pub fn refit_leaves(&mut self, y: &[f64]) -> bool {
        if self.trees.iter().any(|t| t.leaf_of.len() != y.len()) {
            return false;
        }
        self.trees.par_iter_mut().for_each(|t| {
            let mut sum = vec![0.0; t.nodes.len()];
            let mut count = vec![0u32; t.nodes.len()];
            for (leaf, v) in t.leaf_of.iter().zip(y) {
                sum[*leaf as usize] += v;
                count[*leaf as usize] += 1;
            }
            for (i, node) in t.nodes.iter_mut().enumerate() {
                if node.attr == LEAF && count[i] > 0 {
                    node.value = sum[i] / f64::from(count[i]);
                }
            }
        });
        true
    }

    /// The ensemble's prediction for every action (see [`Tree::add_for_actions`]).
    pub fn predict_actions(&self, x: &[f64], action_attr: usize, out: &mut [f64]) {
        out.iter_mut().for_each(|v| *v = 0.0);
        for t in &self.trees {
            t.add_for_actions(x, action_attr, out);
        }
        let m = self.trees.len() as f64;
        out.iter_mut().for_each(|v| *v /= m);
    }

    /// [`ExtraTrees::predict_actions`] for `n` rows of `x` at once (row-major, the ensemble's
    /// attribute count per row), into `out` (`n × actions`). Tree by tree, so that each tree
    /// stays in cache while every row descends it; the trees are shared out among threads.
    pub fn predict_actions_batch(&self, x: &[f64], action_attr: usize, actions: usize, out: &mut [f64]) {
        let n = x.len() / self.d;
        let sum = self
            .trees
            .par_iter()
            .fold(
                || vec![0.0; n * actions],
                |mut acc, tree| {
                    for (row, q) in x.chunks_exact(self.d).zip(acc.chunks_exact_mut(actions)) {
                        tree.add_for_actions(row, action_attr, q);
                    }
                    acc
                },
            )
            .reduce(
                || vec![0.0; n * actions],
                |mut a, b| {
                    a.iter_mut().zip(&b).for_each(|(x, y)| *x += y);
                    a
                },
            );
        let m = self.trees.len() as f64;
        out.iter_mut().zip(&sum).for_each(|(o, s)| *o = s / m);
    }

    /// The trees.
    pub fn trees(&self) -> &[Tree] {
        &self.trees
    }

    /// Attributes per input.
    pub fn dims(&self) -> usize {
        self.d
    }
}

fn mean(ys: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = ys.fold((0.0, 0usize), |(s, n), y| (s + y, n + 1));
    if n == 0 { 0.0 } else { s / n as f64 }
}

fn build_tree(data: Samples<'_>, cols: &Columns, params: ExtraTreesParams, rng: &mut ChaCha8Rng) -> Tree {
    let n = data.y.len();
    let mut idx: Vec<usize> = (0..n).collect();
    let mut nodes: Vec<Node> = Vec::new();
    // (start, end) ranges of `idx` still to grow, and the split whose right child each one is.
    let mut stack: Vec<(usize, usize, Option<usize>)> = vec![(0, n, None)];
    let mut attrs: Vec<usize> = (0..data.d).collect();
    let mut leaf_of = vec![0u32; n];
    while let Some((start, end, right_of)) = stack.pop() {
        let here = nodes.len();
        if let Some(parent) = right_of {
            nodes[parent].right = here as u32;
        }
        let s = &mut idx[start..end];
        match split_node(data, cols, params, s, &mut attrs, rng) {
            None => {
                for &i in s.iter() {
                    leaf_of[i] = here as u32;
                }
                nodes.push(Node { value: mean(s.iter().map(|&i| data.y[i])), attr: LEAF, right: 0 });
            }
            Some((attr, cut)) => {
                // Partition: rows below the cut first.
                let mut lo = 0;
                for k in 0..s.len() {
                    if cols.get(attr, s[k]) < cut {
                        s.swap(lo, k);
                        lo += 1;
                    }
                }
                nodes.push(Node { value: cut, attr: attr as u32, right: 0 });
                // The left child is grown next, so it lands right after this node.
                stack.push((start + lo, end, Some(here)));
                stack.push((start, start + lo, None));
            }
        }
    }
    Tree { nodes, leaf_of }
}

/// The best of K random splits of the samples `s`, or `None` for a leaf.
fn split_node(
    data: Samples<'_>,
    cols: &Columns,
    params: ExtraTreesParams,
    s: &[usize],
    attrs: &mut [usize],
    rng: &mut ChaCha8Rng,
) -> Option<(usize, f64)> {
    if s.len() < params.n_min.max(2) {
        return None;
    }
    let y0 = data.y[s[0]];
    if s.iter().all(|&i| data.y[i] == y0) {
        return None;
    }
    let (sum, sum_sq) = s.iter().fold((0.0, 0.0), |(a, b), &i| (a + data.y[i], b + data.y[i] * data.y[i]));
    let n = s.len() as f64;
    let var = sum_sq / n - (sum / n) * (sum / n);
    // Draw attributes without replacement until K non-constant ones are found.
    let mut best: Option<(f64, usize, f64)> = None;
    let mut tried = 0;
    let mut remaining = attrs.len();
    while tried < params.k.max(1) && remaining > 0 {
        let pick = rng.random_range(0..remaining);
        attrs.swap(pick, remaining - 1);
        let attr = attrs[remaining - 1];
        remaining -= 1;
        let (min, max) = s.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &i| {
            let v = cols.get(attr, i);
            (lo.min(v), hi.max(v))
        });
        if max <= min || max.is_nan() {
            continue; // constant in this node: not a candidate
        }
        tried += 1;
        let cut = rng.random_range(min..max);
        let (mut nl, mut sl, mut ql) = (0.0, 0.0, 0.0);
        for &i in s {
            if cols.get(attr, i) < cut {
                let y = data.y[i];
                nl += 1.0;
                sl += y;
                ql += y * y;
            }
        }
        let nr = n - nl;
        if nl == 0.0 || nr == 0.0 {
            continue;
        }
        let (sr, qr) = (sum - sl, sum_sq - ql);
        let var_l = ql / nl - (sl / nl) * (sl / nl);
        let var_r = qr / nr - (sr / nr) * (sr / nr);
        let score = (var - nl / n * var_l - nr / n * var_r) / var;
        if best.is_none_or(|(b, _, _)| score > b) {
            best = Some((score, attr, cut));
        }
    }
    best.map(|(_, attr, cut)| (attr, cut))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line() -> (Vec<f64>, Vec<f64>) {
        let x: Vec<f64> = (0..200).map(|i| f64::from(i) / 200.0).collect();
        let y = x.iter().map(|v| 3.0 * v).collect();
        (x, y)
    }

    #[test]
    fn trees_differ_and_the_same_seed_repeats() {
        let (x, y) = line();
        let data = Samples { x: &x, y: &y, d: 1 };
        let p = ExtraTreesParams { trees: 10, k: 1, n_min: 2 };
        let a = ExtraTrees::fit(data, p, 7);
        let b = ExtraTrees::fit(data, p, 7);
        assert_eq!(a, b, "same seed, same ensemble");
        let distinct: std::collections::HashSet<String> = a.trees().iter().map(|t| format!("{t:?}")).collect();
        assert_eq!(distinct.len(), 10, "every tree is different");
        assert_ne!(a, ExtraTrees::fit(data, p, 8));
    }

    #[test]
    fn fully_grown_trees_fit_the_training_set() {
        let (x, y) = line();
        let e = ExtraTrees::fit(Samples { x: &x, y: &y, d: 1 }, ExtraTreesParams { trees: 5, k: 1, n_min: 2 }, 1);
        for (xi, yi) in x.iter().zip(&y) {
            assert!((e.predict(&[*xi]) - yi).abs() < 1e-9);
        }
        // Between samples, a piecewise-constant fit of a line is within one sample step.
        assert!((e.predict(&[0.5025]) - 1.5075).abs() < 0.02);
    }
}
