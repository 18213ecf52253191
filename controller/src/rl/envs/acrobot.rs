//! Acrobot-v1, as Gymnasium defines it (`gymnasium/envs/classic_control/acrobot.py`), in f64:
//! swing the tip of a two-link pendulum, actuated at the middle joint, above the bar. One RK4
//! step over 0.2 s with the "book" dynamics, reward −1 per step, 500-step limit, solved at a
//! mean return of −100. The observation is (cos θ1, sin θ1, cos θ2, sin θ2, θ̇1, θ̇2).

use std::f64::consts::PI;

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use crate::rl::env::{Environment, Obs, Step};

const DT: f64 = 0.2;
const LINK_LENGTH_1: f64 = 1.0;
const LINK_MASS_1: f64 = 1.0;
const LINK_MASS_2: f64 = 1.0;
const LINK_COM_POS_1: f64 = 0.5;
const LINK_COM_POS_2: f64 = 0.5;
const LINK_MOI: f64 = 1.0;
const MAX_VEL_1: f64 = 4.0 * PI;
const MAX_VEL_2: f64 = 9.0 * PI;
const TORQUES: [f64; 3] = [-1.0, 0.0, 1.0];
const G: f64 = 9.8;

/// The environment; `state` is (θ1, θ2, θ̇1, θ̇2).
#[derive(Clone, Debug, Default)]
pub struct Acrobot {
    /// Joint angles and velocities.
    pub state: [f64; 4],
    steps: usize,
}

fn dsdt(s: [f64; 5]) -> [f64; 5] {
    let (m1, m2, l1, lc1, lc2, i1, i2) =
        (LINK_MASS_1, LINK_MASS_2, LINK_LENGTH_1, LINK_COM_POS_1, LINK_COM_POS_2, LINK_MOI, LINK_MOI);
    let [theta1, theta2, dtheta1, dtheta2, a] = s;
    let d1 = m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * theta2.cos()) + i1 + i2;
    let d2 = m2 * (lc2 * lc2 + l1 * lc2 * theta2.cos()) + i2;
    let phi2 = m2 * lc2 * G * (theta1 + theta2 - PI / 2.0).cos();
    let phi1 = -m2 * l1 * lc2 * dtheta2 * dtheta2 * theta2.sin()
        - 2.0 * m2 * l1 * lc2 * dtheta2 * dtheta1 * theta2.sin()
        + (m1 * lc1 + m2 * l1) * G * (theta1 - PI / 2.0).cos()
        + phi2;
    let ddtheta2 = (a + d2 / d1 * phi1 - m2 * l1 * lc2 * dtheta1 * dtheta1 * theta2.sin() - phi2)
        / (m2 * lc2 * lc2 + i2 - d2 * d2 / d1);
    let ddtheta1 = -(d2 * ddtheta2 + phi1) / d1;
    [dtheta1, dtheta2, ddtheta1, ddtheta2, 0.0]
}

/// Gymnasium's `rk4(derivs, y0, [0, dt])`: one classical step.
fn rk4(y0: [f64; 5], dt: f64) -> [f64; 5] {
    let add = |a: [f64; 5], b: [f64; 5], k: f64| std::array::from_fn(|i| a[i] + k * b[i]);
    let k1 = dsdt(y0);
    let k2 = dsdt(add(y0, k1, dt / 2.0));
    let k3 = dsdt(add(y0, k2, dt / 2.0));
    let k4 = dsdt(add(y0, k3, dt));
    std::array::from_fn(|i| y0[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

/// Gymnasium's `wrap(x, m, M)`.
fn wrap(mut x: f64, m: f64, big_m: f64) -> f64 {
    let diff = big_m - m;
    while x > big_m {
        x -= diff;
    }
    while x < m {
        x += diff;
    }
    x
}

impl Acrobot {
    /// Sets the state directly (for replaying reference traces).
    pub fn set_state(&mut self, state: [f64; 4]) {
        self.state = state;
        self.steps = 0;
    }

    fn obs(&self) -> Obs {
        let [t1, t2, d1, d2] = self.state;
        Obs::new(&[t1.cos(), t1.sin(), t2.cos(), t2.sin(), d1, d2])
    }
}

impl Environment for Acrobot {
    fn name(&self) -> &'static str {
        "acrobot"
    }
    fn obs_dim(&self) -> usize {
        6
    }
    fn num_actions(&self) -> usize {
        3
    }
    fn obs_bounds(&self) -> (Obs, Obs) {
        (
            Obs::new(&[-1.0, -1.0, -1.0, -1.0, -MAX_VEL_1, -MAX_VEL_2]),
            Obs::new(&[1.0, 1.0, 1.0, 1.0, MAX_VEL_1, MAX_VEL_2]),
        )
    }
    fn gamma(&self) -> f64 {
        1.0
    }
    fn max_steps(&self) -> usize {
        500
    }
    fn solved_at(&self) -> f64 {
        -100.0
    }
    fn reset(&mut self, rng: &mut ChaCha8Rng) -> Obs {
        self.state = [0.0; 4].map(|_| rng.random_range(-0.1..0.1));
        self.steps = 0;
        self.obs()
    }
    fn step(&mut self, action: usize) -> Step {
        let [a, b, c, d] = self.state;
        let ns = rk4([a, b, c, d, TORQUES[action]], DT);
        self.state = [
            wrap(ns[0], -PI, PI),
            wrap(ns[1], -PI, PI),
            ns[2].clamp(-MAX_VEL_1, MAX_VEL_1),
            ns[3].clamp(-MAX_VEL_2, MAX_VEL_2),
        ];
        self.steps += 1;
        let [t1, t2, _, _] = self.state;
        let terminated = -t1.cos() - (t2 + t1).cos() > 1.0;
        Step {
            obs: self.obs(),
            reward: if terminated { 0.0 } else { -1.0 },
            terminated,
            truncated: self.steps >= self.max_steps(),
        }
    }
}
