//! Fitted Q-iteration (Ernst, Geurts and Wehenkel 2005; thesis Algorithm 2) with Extra-Trees.
//!
//! From a set of transitions (s, a, r, s′), iteration N fits Q_N to the targets
//! `r + γ max_a Q_{N−1}(s′, a)` (just r when s′ is terminal), with Q_0 = 0. The regression
//! input is (s, a), the action as one more attribute, as in Algorithm 2.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::env::{Environment, Obs};
use super::extra_trees::{ExtraTrees, ExtraTreesParams, Samples};
use super::policy::greedy;

/// One experienced transition.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition {
    /// State.
    pub s: Obs,
    /// Action taken.
    pub a: usize,
    /// Reward received.
    pub r: f64,
    /// Next state.
    pub s2: Obs,
    /// Whether `s2` is terminal.
    pub terminal: bool,
    /// Whether the episode ended after this transition (terminal or truncated).
    pub last: bool,
}

/// Settings of fitted Q-iteration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FqiParams {
    /// The regressor.
    pub trees: ExtraTreesParams,
    /// Iterations N per fit.
    pub iterations: usize,
    /// Discount γ.
    pub gamma: f64,
    /// After this many iterations, keep the trees' structures and only refit their leaves
    /// (Ernst et al. 2005): an iteration then costs one prediction pass. `None`: rebuild always.
    pub freeze_after: Option<usize>,
}

/// Where one iteration's time went.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct IterationTime {
    /// The targets: `max_a Q_{N−1}(s′, a)` for every tuple (s).
    pub targets_s: f64,
    /// The regression: growing the trees, or refitting frozen leaves (s).
    pub regression_s: f64,
}

impl IterationTime {
    /// Both parts (s).
    pub fn total_s(&self) -> f64 {
        self.targets_s + self.regression_s
    }
}

/// A Q-function learnt by fitted Q-iteration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FittedQ {
    params: FqiParams,
    actions: usize,
    obs_dim: usize,
    model: Option<ExtraTrees>,
}

impl FittedQ {
    /// Q = 0 for `actions` actions over `obs_dim`-dimensional states.
    pub fn new(actions: usize, obs_dim: usize, params: FqiParams) -> Self {
        FittedQ { params, actions, obs_dim, model: None }
    }

    /// The settings.
    pub fn params(&self) -> &FqiParams {
        &self.params
    }

    /// Number of actions.
    pub fn actions(&self) -> usize {
        self.actions
    }

    /// Number of state values it reads.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// Q(s, a) for every action, into `out` (length = actions), in one descent per tree.
    pub fn q_all(&self, s: &[f64], out: &mut [f64]) {
        let Some(m) = &self.model else {
            out.iter_mut().for_each(|v| *v = 0.0);
            return;
        };
        let mut x = [0.0; super::env::MAX_OBS + 1];
        x[..self.obs_dim].copy_from_slice(&s[..self.obs_dim]);
        m.predict_actions(&x[..=self.obs_dim], self.obs_dim, out);
    }

    /// max_a Q(s, a).
    pub fn value(&self, s: &[f64]) -> f64 {
        let mut q = [0.0; 16];
        self.q_all(s, &mut q[..self.actions]);
        q[..self.actions].iter().copied().fold(f64::NEG_INFINITY, f64::max)
    }

    /// The greedy action (ties at random).
    pub fn greedy(&self, s: &[f64], rng: &mut ChaCha8Rng) -> usize {
        let mut q = [0.0; 16];
        self.q_all(s, &mut q[..self.actions]);
        greedy(&q[..self.actions], rng)
    }

    /// Runs the iterations on `data`; `progress(iteration, time)` after each.
    pub fn fit(&mut self, data: &[Transition], seed: u64, mut progress: impl FnMut(usize, IterationTime)) {
        let d = self.obs_dim + 1;
        let mut x = Vec::with_capacity(data.len() * d);
        for t in data {
            x.extend_from_slice(&t.s.as_slice()[..self.obs_dim]);
            x.push(t.a as f64);
        }
        let mut y = vec![0.0; data.len()];
        // The successor states as regression inputs (the action slot is ignored).
        let mut x2 = Vec::with_capacity(data.len() * d);
        for t in data {
            x2.extend_from_slice(&t.s2.as_slice()[..self.obs_dim]);
            x2.push(0.0);
        }
        let mut q2 = vec![0.0; data.len() * self.actions];
        self.model = None;
        for n in 1..=self.params.iterations {
            let t0 = std::time::Instant::now();
            match &self.model {
                Some(m) => m.predict_actions_batch(&x2, self.obs_dim, self.actions, &mut q2),
                None => q2.iter_mut().for_each(|v| *v = 0.0),
            }
            let (gamma, actions) = (self.params.gamma, self.actions);
            y.par_iter_mut().zip(data.par_iter()).zip(q2.par_chunks(actions)).for_each(|((yi, t), q)| {
                let best = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                *yi = t.r + if t.terminal { 0.0 } else { gamma * best };
            });
            let targets_s = t0.elapsed().as_secs_f64();
            let frozen = self.params.freeze_after.is_some_and(|k| n > k);
            let refitted = frozen && self.model.as_mut().is_some_and(|m| m.refit_leaves(&y));
            if !refitted {
                self.model =
                    Some(ExtraTrees::fit(Samples { x: &x, y: &y, d }, self.params.trees, seed.wrapping_add(n as u64)));
            }
            progress(n, IterationTime { targets_s, regression_s: t0.elapsed().as_secs_f64() - targets_s });
        }
    }
}

/// A behaviour policy for collecting transitions.
pub type Behaviour<'a> = &'a mut dyn FnMut(&Obs, &mut ChaCha8Rng) -> usize;

/// Collects `episodes` episodes from `env`, choosing actions with `policy` (None: uniformly
/// at random), and returns their transitions.
pub fn collect(
    env: &mut dyn Environment,
    episodes: usize,
    rng: &mut ChaCha8Rng,
    mut policy: Option<Behaviour<'_>>,
) -> Vec<Transition> {
    let mut out = Vec::new();
    for _ in 0..episodes {
        let mut s = env.reset(rng);
        loop {
            let a = match policy.as_mut() {
                Some(p) => p(&s, rng),
                None => rng.random_range(0..env.num_actions()),
            };
            let step = env.step(a);
            let last = step.terminated || step.truncated;
            out.push(Transition { s, a, r: step.reward, s2: step.obs, terminal: step.terminated, last });
            if step.terminated || step.truncated {
                break;
            }
            s = step.obs;
        }
    }
    out
}
