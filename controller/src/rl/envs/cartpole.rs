//! CartPole-v1, as Gymnasium defines it (`gymnasium/envs/classic_control/cartpole.py`), in
//! f64 with explicit Euler at τ = 0.02 s: balance a pole on a cart. Reward +1 per step
//! (including the last), 500-step limit, solved at a mean return of 475.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use crate::rl::env::{Environment, Obs, Step};

const GRAVITY: f64 = 9.8;
const MASS_CART: f64 = 1.0;
const MASS_POLE: f64 = 0.1;
const TOTAL_MASS: f64 = MASS_CART + MASS_POLE;
const LENGTH: f64 = 0.5;
const POLE_MASS_LENGTH: f64 = MASS_POLE * LENGTH;
const FORCE_MAG: f64 = 10.0;
const TAU: f64 = 0.02;
const THETA_THRESHOLD: f64 = 12.0 * 2.0 * std::f64::consts::PI / 360.0;
const X_THRESHOLD: f64 = 2.4;

/// The environment; `state` is (x, ẋ, θ, θ̇).
#[derive(Clone, Debug, Default)]
pub struct CartPole {
    /// Cart position and velocity, pole angle and angular velocity.
    pub state: [f64; 4],
    steps: usize,
}

impl CartPole {
    /// Sets the state directly (for replaying reference traces).
    pub fn set_state(&mut self, state: [f64; 4]) {
        self.state = state;
        self.steps = 0;
    }
}

impl Environment for CartPole {
    fn name(&self) -> &'static str {
        "cartpole"
    }
    fn obs_dim(&self) -> usize {
        4
    }
    fn num_actions(&self) -> usize {
        2
    }
    fn obs_bounds(&self) -> (Obs, Obs) {
        // Velocities are unbounded in principle; these cover what balancing episodes visit.
        (Obs::new(&[-X_THRESHOLD, -3.0, -THETA_THRESHOLD, -3.5]), Obs::new(&[X_THRESHOLD, 3.0, THETA_THRESHOLD, 3.5]))
    }
    fn gamma(&self) -> f64 {
        0.99
    }
    fn max_steps(&self) -> usize {
        500
    }
    fn solved_at(&self) -> f64 {
        475.0
    }
    fn reset(&mut self, rng: &mut ChaCha8Rng) -> Obs {
        self.state = [0.0; 4].map(|_| rng.random_range(-0.05..0.05));
        self.steps = 0;
        Obs::new(&self.state)
    }
    fn step(&mut self, action: usize) -> Step {
        let [x, x_dot, theta, theta_dot] = self.state;
        let force = if action == 1 { FORCE_MAG } else { -FORCE_MAG };
        let (sin, cos) = theta.sin_cos();
        let temp = (force + POLE_MASS_LENGTH * (theta_dot * theta_dot) * sin) / TOTAL_MASS;
        let theta_acc = (GRAVITY * sin - cos * temp) / (LENGTH * (4.0 / 3.0 - MASS_POLE * (cos * cos) / TOTAL_MASS));
        let x_acc = temp - POLE_MASS_LENGTH * theta_acc * cos / TOTAL_MASS;
        self.state = [x + TAU * x_dot, x_dot + TAU * x_acc, theta + TAU * theta_dot, theta_dot + TAU * theta_acc];
        self.steps += 1;
        let [x, _, theta, _] = self.state;
        let terminated =
            !(-X_THRESHOLD..=X_THRESHOLD).contains(&x) || !(-THETA_THRESHOLD..=THETA_THRESHOLD).contains(&theta);
        Step { obs: Obs::new(&self.state), reward: 1.0, terminated, truncated: self.steps >= self.max_steps() }
    }
}
