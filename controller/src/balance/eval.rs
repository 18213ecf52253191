//! Evaluating a balance policy greedily over seeded episodes, in parallel.
//!
//! Every episode differs: it draws its sensor noise from its seed, and one small random lateral
//! push (as `sim-walk` does). The summary has the thesis's measure (agent steps per episode) and
//! what a reader asks next: how many episodes reached the cap, how far the robot walked, how many
//! fell.

use rayon::prelude::*;
use serde::Serialize;
use sim_backend::SimConfig;

use super::env::{BalanceEnv, EpisodeOutcome, PushPlan, TaskConfig, TraceRow, episode_rng};
use super::policy::{Actor, BalancePolicy};
use crate::pcpg::gait::Gait;
use crate::rl::env::Environment;

/// What to evaluate on.
#[derive(Clone, Debug)]
pub struct EvalPlan {
    /// Episodes.
    pub episodes: usize,
    /// Seed of the first; episode k uses `seed + k`.
    pub seed: u64,
    /// The push each episode gets (none: `None`).
    pub push: Option<PushPlan>,
    /// Gyro noise per sample (rad/s).
    pub gyro_noise_rad_s: f64,
    /// A speed to switch to after `switch_at_s` seconds, if any.
    pub speed_change: Option<(f64, f64)>,
}

impl EvalPlan {
    /// The standard evaluation: noise of 0.005 rad/s per gyro sample and a push of up to 5 N
    /// for 0.1 s at a random time between 5 and 20 s.
    pub fn standard(episodes: usize, seed: u64) -> EvalPlan {
        EvalPlan {
            episodes,
            seed,
            push: Some(PushPlan { max_force_n: 5.0, duration_s: 0.1, window_s: (5.0, 20.0) }),
            gyro_noise_rad_s: 0.005,
            speed_change: None,
        }
    }

    /// The simulation and task an episode of this plan runs in: `sim` with the plan's gyro
    /// noise, `task` with its push.
    pub fn configure(&self, sim: &SimConfig, task: &TaskConfig) -> (SimConfig, TaskConfig) {
        let mut sim = sim.clone();
        sim.imu.gyro_noise_rad_s = self.gyro_noise_rad_s;
        (sim, TaskConfig { push: self.push, ..task.clone() })
    }

    /// An environment for episodes of this plan ([`Self::configure`]).
    pub fn env(&self, gait: &Gait, sim: &SimConfig, task: &TaskConfig) -> Result<BalanceEnv, sim_backend::SimError> {
        let (sim, task) = self.configure(sim, task);
        BalanceEnv::new(gait.clone(), sim, task)
    }
}

/// An evaluation's summary (the last line of `controller balance eval`).
#[derive(Clone, Debug, Serialize)]
pub struct EvalReport {
    /// Episodes run.
    pub episodes: usize,
    /// Mean agent steps per episode (64 ms each).
    pub mean_steps: f64,
    /// Its standard error.
    pub se_steps: f64,
    /// Fraction of episodes that reached the step cap.
    pub cap_fraction: f64,
    /// Mean forward travel (m).
    pub mean_walked_m: f64,
    /// Episodes that ended in a fall.
    pub falls: usize,
    /// Mean time walked (s).
    pub mean_walked_s: f64,
}

/// Runs one greedy episode `k` of `plan`; returns its outcome (and its trace if `trace`).
pub fn episode(
    env: &mut BalanceEnv,
    policy: &BalancePolicy,
    plan: &EvalPlan,
    k: u64,
    trace: bool,
) -> (EpisodeOutcome, Vec<TraceRow>) {
    episode_watched(env, policy, plan, k, trace, |_, _| {})
}

/// [`episode`], calling `watch(env, t)` after every agent step (at time `t` s since the start).
pub fn episode_watched(
    env: &mut BalanceEnv,
    policy: &BalancePolicy,
    plan: &EvalPlan,
    k: u64,
    trace: bool,
    mut watch: impl FnMut(&BalanceEnv, f64),
) -> (EpisodeOutcome, Vec<TraceRow>) {
    let mut actor = Actor::new(policy.clone(), env.config());
    let mut rng = episode_rng(plan.seed.wrapping_add(k), 0xE7A1);
    env.record_trace(trace);
    env.reset(&mut rng);
    actor.reset();
    let tick_s = super::walker::TICK_S * f64::from(env.config().feedback.ticks_per_step);
    let mut t = 0.0;
    loop {
        if let Some((speed, at)) = plan.speed_change
            && t >= at
            && (env.walker().speed() - speed).abs() > 1e-12
        {
            env.set_speed(speed);
        }
        let delta = actor.act(env.walker(), &env.sensed(), &mut rng);
        let s = env.step_feedback(delta);
        t += tick_s;
        watch(env, t);
        if s.terminated || s.truncated {
            break;
        }
    }
    (env.outcome(), env.trace().to_vec())
}

/// Evaluates `policy` on `task` in `sim` over `plan`'s episodes, on every core.
pub fn evaluate(
    gait: &Gait,
    sim: &SimConfig,
    task: &TaskConfig,
    policy: &BalancePolicy,
    plan: &EvalPlan,
) -> Result<(EvalReport, Vec<EpisodeOutcome>), sim_backend::SimError> {
    let (sim, task) = plan.configure(sim, task);
    // One environment up front, so that a model that does not build says why.
    drop(BalanceEnv::new(gait.clone(), sim.clone(), task.clone())?);
    let outcomes: Vec<Option<EpisodeOutcome>> = (0..plan.episodes as u64)
        .into_par_iter()
        .map_init(
            || BalanceEnv::new(gait.clone(), sim.clone(), task.clone()).ok(),
            |env, k| env.as_mut().map(|env| episode(env, policy, plan, k, false).0),
        )
        .collect();
    // Every environment builds once the first did: same configuration.
    let outcomes: Vec<EpisodeOutcome> = outcomes.into_iter().flatten().collect();
    Ok((summarise(&outcomes, task.max_steps, task.feedback.ticks_per_step), outcomes))
}

/// Episodes `0..n` of `plan` under `policy`, traced, on every core: their outcomes and traces in
/// episode order.
pub fn traced(
    gait: &Gait,
    sim: &SimConfig,
    task: &TaskConfig,
    policy: &BalancePolicy,
    plan: &EvalPlan,
    n: usize,
) -> Result<(Vec<EpisodeOutcome>, Vec<Vec<TraceRow>>), sim_backend::SimError> {
    // One environment up front, so that a model that does not build says why.
    drop(plan.env(gait, sim, task)?);
    Ok((0..n as u64)
        .into_par_iter()
        .map_init(
            // Every environment builds once the first did: same configuration.
            || plan.env(gait, sim, task).ok(),
            |env, k| env.as_mut().map(|env| episode(env, policy, plan, k, true)),
        )
        .flatten()
        .unzip())
}

/// The summary of `outcomes`.
pub fn summarise(outcomes: &[EpisodeOutcome], max_steps: usize, ticks_per_step: u32) -> EvalReport {
    let n = outcomes.len().max(1) as f64;
    let steps: Vec<f64> = outcomes.iter().map(|o| o.steps as f64).collect();
    let mean = steps.iter().sum::<f64>() / n;
    let var = steps.iter().map(|s| (s - mean) * (s - mean)).sum::<f64>() / (n - 1.0).max(1.0);
    EvalReport {
        episodes: outcomes.len(),
        mean_steps: mean,
        se_steps: (var / n).sqrt(),
        cap_fraction: outcomes.iter().filter(|o| o.steps >= max_steps && !o.fell).count() as f64 / n,
        mean_walked_m: outcomes.iter().map(|o| o.walked_m).sum::<f64>() / n,
        falls: outcomes.iter().filter(|o| o.fell).count(),
        mean_walked_s: mean * super::walker::TICK_S * f64::from(ticks_per_step),
    }
}
