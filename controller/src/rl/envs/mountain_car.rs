//! MountainCar-v0, as Gymnasium defines it (`gymnasium/envs/classic_control/mountain_car.py`),
//! in f64: an underpowered car must rock itself up a hill. Reward −1 per step, 200-step limit,
//! solved at a mean return of −110.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use crate::rl::env::{Environment, Obs, Step};

const MIN_POSITION: f64 = -1.2;
const MAX_POSITION: f64 = 0.6;
const MAX_SPEED: f64 = 0.07;
const GOAL_POSITION: f64 = 0.5;
const GOAL_VELOCITY: f64 = 0.0;
const FORCE: f64 = 0.001;
const GRAVITY: f64 = 0.0025;

/// The environment; `state` is (position, velocity).
#[derive(Clone, Debug, Default)]
pub struct MountainCar {
    /// Position and velocity.
    pub state: [f64; 2],
    steps: usize,
}

impl MountainCar {
    /// Sets the state directly (for replaying reference traces).
    pub fn set_state(&mut self, state: [f64; 2]) {
        self.state = state;
        self.steps = 0;
    }
}

impl Environment for MountainCar {
    fn name(&self) -> &'static str {
        "mountaincar"
    }
    fn obs_dim(&self) -> usize {
        2
    }
    fn num_actions(&self) -> usize {
        3
    }
    fn obs_bounds(&self) -> (Obs, Obs) {
        (Obs::new(&[MIN_POSITION, -MAX_SPEED]), Obs::new(&[MAX_POSITION, MAX_SPEED]))
    }
    fn gamma(&self) -> f64 {
        1.0
    }
    fn max_steps(&self) -> usize {
        200
    }
    fn solved_at(&self) -> f64 {
        -110.0
    }
    fn reset(&mut self, rng: &mut ChaCha8Rng) -> Obs {
        self.state = [rng.random_range(-0.6..-0.4), 0.0];
        self.steps = 0;
        Obs::new(&self.state)
    }
    fn step(&mut self, action: usize) -> Step {
        let [mut position, mut velocity] = self.state;
        velocity += (action as f64 - 1.0) * FORCE + (3.0 * position).cos() * (-GRAVITY);
        velocity = velocity.clamp(-MAX_SPEED, MAX_SPEED);
        position += velocity;
        position = position.clamp(MIN_POSITION, MAX_POSITION);
        if position == MIN_POSITION && velocity < 0.0 {
            velocity = 0.0;
        }
        self.state = [position, velocity];
        self.steps += 1;
        let terminated = position >= GOAL_POSITION && velocity >= GOAL_VELOCITY;
        Step { obs: Obs::new(&self.state), reward: -1.0, terminated, truncated: self.steps >= self.max_steps() }
    }
}
