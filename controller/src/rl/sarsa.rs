//! Linear gradient-descent SARSA(λ) (thesis Algorithm 1; Sutton and Barto, 2nd ed., §12.7):
//! one weight vector per action over shared features, accumulating or replacing eligibility
//! traces, and an exploration policy.
//!
//! `δ = r + γ Q(s′, a′) − Q(s, a)` (no bootstrap from a terminal s′), `e ← γλe + ∇Q(s, a)`,
//! `θ ← θ + αδe`. Traces are kept sparse: a trace that decays below 10⁻² is dropped, so a step
//! touches only the weights of recently active features.

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::env::{Environment, Obs};
use super::features::{FeatureVec, Features};
use super::policy::{Exploration, greedy};

/// How a trace grows when its feature is active.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Traces {
    /// `e ← γλe + φ`.
    Accumulating,
    /// `e ← max(γλe, φ)` for the active features.
    Replacing,
}

/// Learning constants.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SarsaParams {
    /// Step size α.
    pub alpha: f64,
    /// Trace decay λ.
    pub lambda: f64,
    /// Discount γ.
    pub gamma: f64,
    /// Trace kind.
    pub traces: Traces,
    /// Exploration.
    pub exploration: Exploration,
    /// Initial weight (0 is optimistic when rewards are negative).
    pub initial_weight: f64,
}

/// Traces below this are dropped: with γλ = 0.9 a trace of 1 lives 44 steps (0.9⁴⁴ < 10⁻²).
const TRACE_FLOOR: f64 = 1e-2;

/// A SARSA(λ) agent over features `F`.
#[derive(Clone, Debug)]
pub struct Sarsa<F: Features> {
    features: F,
    params: SarsaParams,
    actions: usize,
    weights: Vec<f64>,
    trace: Vec<f64>,
    active: Vec<usize>,
    phi: FeatureVec,
    phi_next: FeatureVec,
    q: Vec<f64>,
    episode: usize,
}

impl<F: Features> Sarsa<F> {
    /// A fresh agent for `actions` actions.
    pub fn new(features: F, actions: usize, params: SarsaParams) -> Self {
        let n = features.len() * actions;
        let cap = features.max_active();
        Sarsa {
            weights: vec![params.initial_weight; n],
            trace: vec![0.0; n],
            active: Vec::with_capacity(4 * cap * actions),
            phi: FeatureVec::with_capacity(cap),
            phi_next: FeatureVec::with_capacity(cap),
            q: vec![0.0; actions],
            features,
            params,
            actions,
            episode: 0,
        }
    }

    /// The features.
    pub fn features(&self) -> &F {
        &self.features
    }

    /// The constants.
    pub fn params(&self) -> &SarsaParams {
        &self.params
    }

    /// The weights (`actions × features`, action-major).
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// Replaces the weights (after loading); false if the length is wrong.
    pub fn set_weights(&mut self, w: &[f64]) -> bool {
        if w.len() != self.weights.len() {
            return false;
        }
        self.weights.copy_from_slice(w);
        true
    }

    /// Episodes started so far (drives the exploration schedule).
    pub fn episode(&self) -> usize {
        self.episode
    }

    /// Sets the episode count (parallel learners that share one schedule).
    pub fn set_episode(&mut self, episode: usize) {
        self.episode = episode;
    }

    fn fill_q(&mut self, next: bool) {
        let n = self.features.len();
        let phi = if next { &self.phi_next } else { &self.phi };
        for a in 0..self.actions {
            self.q[a] = phi.dot(&self.weights, a * n);
        }
    }

    /// The action values of `obs`.
    pub fn q_values(&mut self, obs: &Obs) -> &[f64] {
        self.features.compute(obs.as_slice(), &mut self.phi_next);
        self.fill_q(true);
        &self.q
    }

    /// The greedy action in `obs`.
    pub fn greedy(&mut self, obs: &Obs, rng: &mut ChaCha8Rng) -> usize {
        self.q_values(obs);
        greedy(&self.q, rng)
    }

    /// Starts an episode in `obs`: clears the traces and picks the first action.
    pub fn begin(&mut self, obs: &Obs, rng: &mut ChaCha8Rng) -> usize {
        for i in self.active.drain(..) {
            self.trace[i] = 0.0;
        }
        self.features.compute(obs.as_slice(), &mut self.phi);
        self.fill_q(false);
        let a = self.params.exploration.choose(&self.q, self.episode, rng);
        self.episode += 1;
        a
    }

    /// Learns from taking `action` (in the state `begin` or the last `step` saw), receiving
    /// `reward` and arriving in `next` (`None` if terminal); returns the next action.
    pub fn step(&mut self, action: usize, reward: f64, next: Option<&Obs>, rng: &mut ChaCha8Rng) -> usize {
        let n = self.features.len();
        let q_sa = self.phi.dot(&self.weights, action * n);
        let (target, next_action) = match next {
            Some(obs) => {
                self.features.compute(obs.as_slice(), &mut self.phi_next);
                self.fill_q(true);
                let a = self.params.exploration.choose(&self.q, self.episode.saturating_sub(1), rng);
                (reward + self.params.gamma * self.q[a], a)
            }
            None => (reward, 0),
        };
        let delta = target - q_sa;
        // e ← e + ∇Q(s, a) (or the replacing version), on top of the decay applied at the end
        // of the previous step.
        for (i, v) in self.phi.idx.iter().zip(&self.phi.val) {
            let w = action * n + i;
            if self.trace[w] == 0.0 {
                self.active.push(w);
            }
            self.trace[w] = match self.params.traces {
                Traces::Accumulating => self.trace[w] + v,
                Traces::Replacing => self.trace[w].max(*v),
            };
        }
        // θ ← θ + αδe, then e ← γλe for the next step, dropping traces that have faded; one
        // pass over the active traces.
        let step = self.params.alpha * delta;
        let decay = self.params.gamma * self.params.lambda;
        let (trace, weights) = (&mut self.trace, &mut self.weights);
        self.active.retain(|&i| {
            weights[i] += step * trace[i];
            trace[i] *= decay;
            if trace[i].abs() < TRACE_FLOOR {
                trace[i] = 0.0;
                false
            } else {
                true
            }
        });
        std::mem::swap(&mut self.phi, &mut self.phi_next);
        next_action
    }

    /// Runs one learning episode in `env`; returns (return, steps).
    pub fn train_episode(&mut self, env: &mut dyn Environment, rng: &mut ChaCha8Rng) -> (f64, usize) {
        let obs = env.reset(rng);
        let mut a = self.begin(&obs, rng);
        let mut ret = 0.0;
        let mut steps = 0;
        loop {
            let s = env.step(a);
            ret += s.reward;
            steps += 1;
            if s.terminated {
                self.step(a, s.reward, None, rng);
                return (ret, steps);
            }
            a = self.step(a, s.reward, Some(&s.obs), rng);
            if s.truncated {
                return (ret, steps);
            }
        }
    }
}
