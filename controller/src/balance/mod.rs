//! Learnt lateral balance (thesis §3.3, §4.2, §4.3): the walking controller and the balance task.
//!
//! - [`walker`]: the PCPG gait with its lateral feedback, sensor readings in, joint targets out,
//!   whatever the plant;
//! - [`env`]: the task on the in-process simulation, as an [`crate::rl::env::Environment`];
//! - [`velocity`]: the upper body's lateral velocity estimated from joint angles, tilt and foot
//!   forces, for policies that must run on the robot;
//! - [`policy`]: what sets the feedback (none, linear, learnt agents) and its versioned file;
//! - [`train`]: the learning runs of Table 4.1, parallel and seeded;
//! - [`rounds`]: learning from scratch in rounds of FQI and its linear fit, the best chosen on
//!   held-out episodes;
//! - [`eval`]: greedy evaluation over seeded, pushed, noisy episodes;
//! - [`analysis`]: the thesis's Figs 4.8–4.11 and §4.3.1 regressions of a policy.

pub mod analysis;
pub mod env;
pub mod eval;
pub mod policy;
pub mod rounds;
pub mod train;
pub mod velocity;
pub mod walker;
