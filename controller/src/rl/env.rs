//! The environment and agent interfaces, shaped after Gymnasium: `reset(seed) → observation`,
//! `step(action) → (observation, reward, terminated, truncated)`: a small continuous state and
//! a discrete action set, as the classic benchmarks and the thesis's balance task have.
//!
//! "Terminated" (the task ended: a goal, a fall) and "truncated" (the step cap) are kept apart:
//! learning bootstraps from a truncated state but not from a terminated one. As in Gymnasium's
//! `TimeLimit`, an episode that terminates on its last allowed step reports both.

use rand_chacha::ChaCha8Rng;

/// Largest observation an environment here produces.
pub const MAX_OBS: usize = 8;

/// An observation: up to [`MAX_OBS`] values, stored inline (no allocation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Obs {
    values: [f64; MAX_OBS],
    len: usize,
}

impl Obs {
    /// An observation of `values` (at most [`MAX_OBS`]; extra values are dropped).
    pub fn new(values: &[f64]) -> Obs {
        let mut v = [0.0; MAX_OBS];
        let len = values.len().min(MAX_OBS);
        v[..len].copy_from_slice(&values[..len]);
        Obs { values: v, len }
    }

    /// The values.
    pub fn as_slice(&self) -> &[f64] {
        &self.values[..self.len]
    }
}

/// What one step returned.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// The next observation.
    pub obs: Obs,
    /// The reward for the transition.
    pub reward: f64,
    /// The episode ended in a terminal state (no bootstrapping from `obs`).
    pub terminated: bool,
    /// The episode reached its step limit. Both flags are set when it also terminated on that
    /// step; `terminated` decides whether `obs` is terminal.
    pub truncated: bool,
}

/// An episodic task with a continuous observation and `num_actions` discrete actions.
pub trait Environment {
    /// Its name, e.g. `"mountaincar"`.
    fn name(&self) -> &'static str;
    /// Number of observation values.
    fn obs_dim(&self) -> usize;
    /// Number of discrete actions.
    fn num_actions(&self) -> usize;
    /// Lower and upper bound of each observation value, for feature construction.
    fn obs_bounds(&self) -> (Obs, Obs);
    /// Discount factor of the task.
    fn gamma(&self) -> f64;
    /// Step limit of an episode (truncation).
    fn max_steps(&self) -> usize;
    /// Score above which the benchmark counts as solved (mean return of the greedy policy).
    fn solved_at(&self) -> f64;
    /// Starts an episode, drawing the initial state from `rng`.
    fn reset(&mut self, rng: &mut ChaCha8Rng) -> Obs;
    /// Starts an evaluation episode: the benchmark's published start state, if it has one.
    fn eval_reset(&mut self, rng: &mut ChaCha8Rng) -> Obs {
        self.reset(rng)
    }
    /// Applies `action` (< `num_actions`).
    fn step(&mut self, action: usize) -> Step;
}
