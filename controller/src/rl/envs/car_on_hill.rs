//! Car-on-the-hill (Ernst, Geurts and Wehenkel, 2005, appendix A.2): a car on the hill
//! H(p) = p² + p for p < 0 and p/√(1 + 5p²) otherwise must reach p > 1 with |s| ≤ 3, pushing
//! with u = ±4:
//!
//! ```text
//! ṗ = s,   ṡ = u / (m (1 + H′²)) − g H′ / (1 + H′²) − s² H′ H″ / (1 + H′²)
//! ```
//!
//! m = 1, g = 9.81; each 0.1 s step integrates the dynamics with Euler at 1 ms; γ = 0.95.
//! Reward +1 on reaching the top, −1 on leaving at the bottom (p < −1) or too fast (|s| > 3),
//! 0 otherwise; the episode ends then. Ernst et al. score a policy by its discounted return
//! averaged over a 17 × 17 grid of start states ([`start_grid`]).

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use crate::rl::env::{Environment, Obs, Step};

const M: f64 = 1.0;
const G: f64 = 9.81;
const CONTROL_STEP: f64 = 0.1;
const EULER_STEP: f64 = 0.001;
const ACTIONS: [f64; 2] = [-4.0, 4.0];

/// First and second derivative of the hill.
fn hill_slopes(p: f64) -> (f64, f64) {
    if p < 0.0 {
        (2.0 * p + 1.0, 2.0)
    } else {
        let q = 1.0 + 5.0 * p * p;
        (q.powf(-1.5), -15.0 * p * q.powf(-2.5))
    }
}

/// The hill's height at p.
pub fn hill(p: f64) -> f64 {
    if p < 0.0 { p * p + p } else { p / (1.0 + 5.0 * p * p).sqrt() }
}

/// One 0.1 s control step from (p, s) with force u: 100 Euler steps.
pub fn transition(mut p: f64, mut s: f64, u: f64) -> (f64, f64) {
    let n = (CONTROL_STEP / EULER_STEP).round() as usize;
    for _ in 0..n {
        let (h1, h2) = hill_slopes(p);
        let q = 1.0 + h1 * h1;
        let acc = u / (M * q) - G * h1 / q - s * s * h1 * h2 / q;
        p += EULER_STEP * s;
        s += EULER_STEP * acc;
    }
    (p, s)
}

/// The reward of arriving in (p, s), and whether the state is terminal.
pub fn reward(p: f64, s: f64) -> (f64, bool) {
    if p < -1.0 || s.abs() > 3.0 {
        (-1.0, true)
    } else if p > 1.0 {
        (1.0, true)
    } else {
        (0.0, false)
    }
}

/// The environment; `state` is (p, s).
#[derive(Clone, Debug, Default)]
pub struct CarOnTheHill {
    /// Position and speed.
    pub state: [f64; 2],
    steps: usize,
}

impl CarOnTheHill {
    /// Sets the state directly.
    pub fn set_state(&mut self, state: [f64; 2]) {
        self.state = state;
        self.steps = 0;
    }
}

impl Environment for CarOnTheHill {
    fn name(&self) -> &'static str {
        "car-on-the-hill"
    }
    fn obs_dim(&self) -> usize {
        2
    }
    fn num_actions(&self) -> usize {
        2
    }
    fn obs_bounds(&self) -> (Obs, Obs) {
        (Obs::new(&[-1.0, -3.0]), Obs::new(&[1.0, 3.0]))
    }
    fn gamma(&self) -> f64 {
        0.95
    }
    fn max_steps(&self) -> usize {
        // Ernst et al. bound trajectories at 100 steps (10 s) in their evaluations.
        100
    }
    fn solved_at(&self) -> f64 {
        // Evaluation starts at (−0.5, 0) and the return is +1 only on reaching the top: solved
        // means every evaluation episode got there (a timeout scores 0).
        1.0
    }
    fn reset(&mut self, rng: &mut ChaCha8Rng) -> Obs {
        // Episodes for collecting tuples start anywhere in the state space (Ernst et al.).
        self.state = [rng.random_range(-1.0..1.0), rng.random_range(-3.0..3.0)];
        self.steps = 0;
        Obs::new(&self.state)
    }
    fn eval_reset(&mut self, _rng: &mut ChaCha8Rng) -> Obs {
        // Ernst et al. evaluate from the bottom of the hill: (p, s) = (−0.5, 0).
        self.set_state([-0.5, 0.0]);
        Obs::new(&self.state)
    }
    fn step(&mut self, action: usize) -> Step {
        let (p, s) = transition(self.state[0], self.state[1], ACTIONS[action]);
        self.state = [p, s];
        self.steps += 1;
        let (r, terminated) = reward(p, s);
        Step { obs: Obs::new(&self.state), reward: r, terminated, truncated: self.steps >= self.max_steps() }
    }
}

/// Ernst et al.'s start states for scoring a policy: p ∈ {−1, −0.875, …, 1} × s ∈ {−3, −2.625,
/// …, 3}, 289 in all.
pub fn start_grid() -> impl Iterator<Item = [f64; 2]> {
    (0..17).flat_map(|i| (0..17).map(move |j| [-1.0 + 0.125 * f64::from(i), -3.0 + 0.375 * f64::from(j)]))
}

/// A policy's discounted return from `start`, over at most 100 steps (γ¹⁰⁰ < 0.006), and the
/// steps it took.
pub fn discounted_return(start: [f64; 2], mut policy: impl FnMut(&[f64]) -> usize) -> (f64, usize) {
    let mut env = CarOnTheHill::default();
    env.set_state(start);
    let (mut ret, mut discount) = (0.0, 1.0);
    for k in 1..=env.max_steps() {
        let s = env.step(policy(&env.state));
        ret += discount * s.reward;
        discount *= env.gamma();
        if s.terminated || s.truncated {
            return (ret, k);
        }
    }
    (ret, env.max_steps())
}

/// The optimal value function of car-on-the-hill, by value iteration on a grid over
/// p ∈ [−1, 1], s ∈ [−3, 3] with bilinear interpolation: the baseline FQI is judged against.
#[derive(Clone, Debug)]
pub struct ValueGrid {
    n_p: usize,
    n_s: usize,
    v: Vec<f64>,
}

impl ValueGrid {
    /// Iterates `V(x) = max_u [r + γ V(x′)]` (V = 0 beyond a terminal arrival) on an
    /// `n_p × n_s` grid until the largest change is below `tolerance`.
    pub fn solve(n_p: usize, n_s: usize, gamma: f64, tolerance: f64) -> ValueGrid {
        let mut grid = ValueGrid { n_p, n_s, v: vec![0.0; n_p * n_s] };
        // Precompute each grid point's successors.
        let mut next = Vec::with_capacity(n_p * n_s * ACTIONS.len());
        for i in 0..n_p {
            for j in 0..n_s {
                let (p, s) = grid.point(i, j);
                for u in ACTIONS {
                    let (p2, s2) = transition(p, s, u);
                    let (r, terminal) = reward(p2, s2);
                    next.push((p2, s2, r, terminal));
                }
            }
        }
        loop {
            let mut change = 0.0f64;
            let mut v2 = grid.v.clone();
            for (k, v) in v2.iter_mut().enumerate() {
                let best = next[k * ACTIONS.len()..(k + 1) * ACTIONS.len()]
                    .iter()
                    .map(|&(p2, s2, r, terminal)| if terminal { r } else { r + gamma * grid.value(p2, s2) })
                    .fold(f64::NEG_INFINITY, f64::max);
                change = change.max((best - *v).abs());
                *v = best;
            }
            grid.v = v2;
            if change < tolerance {
                return grid;
            }
        }
    }

    fn point(&self, i: usize, j: usize) -> (f64, f64) {
        (-1.0 + 2.0 * i as f64 / (self.n_p - 1) as f64, -3.0 + 6.0 * j as f64 / (self.n_s - 1) as f64)
    }

    /// The mean of V over [`start_grid`]: the best score a policy can reach there.
    pub fn grid_mean(&self) -> f64 {
        start_grid().map(|[p, s]| self.value(p, s)).sum::<f64>() / 289.0
    }

    /// V(p, s), bilinearly interpolated.
    pub fn value(&self, p: f64, s: f64) -> f64 {
        let x = ((p + 1.0) / 2.0 * (self.n_p - 1) as f64).clamp(0.0, (self.n_p - 1) as f64);
        let y = ((s + 3.0) / 6.0 * (self.n_s - 1) as f64).clamp(0.0, (self.n_s - 1) as f64);
        let (i, j) = ((x as usize).min(self.n_p - 2), (y as usize).min(self.n_s - 2));
        let (fx, fy) = (x - i as f64, y - j as f64);
        let at = |i: usize, j: usize| self.v[i * self.n_s + j];
        (1.0 - fx) * (1.0 - fy) * at(i, j)
            + fx * (1.0 - fy) * at(i + 1, j)
            + (1.0 - fx) * fy * at(i, j + 1)
            + fx * fy * at(i + 1, j + 1)
    }
}
