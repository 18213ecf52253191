//! Learning the balance policy: the runs of the thesis's Table 4.1, on every core, deterministic
//! by seed.
//!
//! - SARSA(λ) with RBF features (runs 1, 2, 4): `actors` learners run one episode each, in
//!   parallel, from the same weights; each learns online within its episode, and at the end of
//!   the round the weight changes of all of them are added to the shared weights, in actor
//!   order. With one actor this is plain SARSA(λ).
//! - Fitted Q-iteration with Extra-Trees (run 3): rounds of episodes collected in parallel under
//!   the ε-greedy policy of the latest Q-function (random at first), then a fit on every tuple
//!   so far.
//!
//! Each episode k of actor j draws its randomness (sensor noise, exploration) from
//! [`episode_rng`]`(seed, k·actors + j)`, so a run repeats exactly.

use std::time::Instant;

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sim_backend::SimConfig;

use super::env::{BalanceEnv, StateKind, TaskConfig, episode_rng};
use super::policy::{BalancePolicy, SarsaPolicy};
use crate::pcpg::gait::Gait;
use crate::rl::agent_file::AnyFeatures;
use crate::rl::curve::Episode;
use crate::rl::env::Obs;
use crate::rl::extra_trees::ExtraTreesParams;
use crate::rl::fqi::{self, FittedQ, FqiParams, Transition};
use crate::rl::policy::Exploration;
use crate::rl::rbf::RbfGrid;
use crate::rl::sarsa::{Sarsa, SarsaParams, Traces};

/// The learning algorithm of a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Algo {
    /// SARSA(λ) over normalised RBFs.
    Sarsa,
    /// Fitted Q-iteration with Extra-Trees.
    Fqi,
}

/// One row of Table 4.1.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunSpec {
    /// Its number (1–4).
    pub run: u32,
    /// The algorithm.
    pub algo: Algo,
    /// The task.
    pub task: TaskConfig,
    /// The physics step (ms).
    pub physics_ms: f64,
    /// Training episodes by default.
    pub episodes: usize,
}

impl RunSpec {
    /// Run `run` of Table 4.1 on `task_of(state)`.
    pub fn table(run: u32, task_of: fn(StateKind) -> TaskConfig) -> Option<RunSpec> {
        let (algo, state, physics_ms, episodes) = match run {
            1 => (Algo::Sarsa, StateKind::Three, 1.0, 3000),
            2 => (Algo::Sarsa, StateKind::Four, 1.0, 3000),
            3 => (Algo::Fqi, StateKind::Four, 1.0, 1500),
            4 => (Algo::Sarsa, StateKind::Three, 8.0, 3000),
            _ => return None,
        };
        let mut task = task_of(state);
        if algo == Algo::Fqi {
            // The thesis's batch run: −50 on a fall.
            task.fall_reward = -50.0;
        }
        Some(RunSpec { run, algo, task, physics_ms, episodes })
    }
}

/// The RBF grid over the task's state: phase 12 (periodic) × tilt 9 × feedback 9 (× lateral
/// velocity 7), widths 0.7 spacings, truncated to the nearest centres.
pub fn rbf_features(task: &TaskConfig) -> AnyFeatures {
    let (lo, hi) = task.obs_bounds();
    let counts: &[usize] = match task.state {
        StateKind::Three => &[12, 9, 9],
        StateKind::Four | StateKind::FourEstimated => &[12, 9, 9, 7],
    };
    // The bounds come from the task and every hi exceeds its lo.
    let grid = RbfGrid::new(&lo, &hi, counts, 0.7).expect("valid grid").periodic(0).normalized(true).cutoff(1.4);
    AnyFeatures::Rbf(grid)
}

/// The SARSA(λ) constants of the balance runs.
pub fn sarsa_params() -> SarsaParams {
    SarsaParams {
        // α 0.1 did not learn in 1000 episodes (greedy 75 steps); 0.3 reached 455 in 1500.
        alpha: 0.3,
        lambda: 0.9,
        gamma: 0.99,
        traces: Traces::Replacing,
        exploration: Exploration::EpsilonGreedy { epsilon: 0.1, decay: 0.999, min: 0.01 },
        initial_weight: 0.0,
    }
}

/// Progress of a run, reported after every round.
#[derive(Clone, Debug)]
pub struct Progress {
    /// Episodes done.
    pub episodes: usize,
    /// Mean agent steps of the last 150 episodes.
    pub window_mean_steps: f64,
    /// Wall time so far (s).
    pub wall_s: f64,
    /// The greedy policy now, every 100 episodes (SARSA) or after every fit (FQI), for
    /// checkpoints.
    pub policy: Option<BalancePolicy>,
}

/// What a run learnt and how fast.
#[derive(Clone, Debug)]
pub struct Trained {
    /// The greedy policy at the end.
    pub policy: BalancePolicy,
    /// Every training episode.
    pub history: Vec<Episode>,
    /// Wall time of the episode that ended each entry of `history` (s).
    pub wall_s: Vec<f64>,
}

fn make_envs(
    gait: &Gait,
    sim: &SimConfig,
    task: &TaskConfig,
    n: usize,
) -> Result<Vec<BalanceEnv>, sim_backend::SimError> {
    (0..n).map(|_| BalanceEnv::new(gait.clone(), sim.clone(), task.clone())).collect()
}

/// Trains SARSA(λ) with `params` for `episodes` episodes with `actors` parallel learners.
#[allow(clippy::too_many_arguments)] // The run's settings, each used once.
pub fn train_sarsa(
    gait: &Gait,
    sim: &SimConfig,
    task: &TaskConfig,
    params: SarsaParams,
    episodes: usize,
    actors: usize,
    seed: u64,
    mut progress: impl FnMut(Progress),
) -> Result<Trained, sim_backend::SimError> {
    let actors = actors.max(1);
    let mut envs = make_envs(gait, sim, task, actors)?;
    let features = rbf_features(task);
    let mut shared = Sarsa::new(features.clone(), task.actions.len(), params);
    let mut learners: Vec<_> = (0..actors).map(|_| shared.clone()).collect();
    let (mut history, mut wall) = (Vec::with_capacity(episodes), Vec::with_capacity(episodes));
    let t0 = Instant::now();
    let mut done = 0;
    while done < episodes {
        let n = actors.min(episodes - done);
        let results: Vec<(f64, usize)> = learners[..n]
            .par_iter_mut()
            .zip(envs[..n].par_iter_mut())
            .enumerate()
            .map(|(j, (agent, env))| {
                let mut rng = episode_rng(seed, (done + j) as u64);
                agent.train_episode(env, &mut rng)
            })
            .collect();
        // Merge: the shared weights take every learner's change, in actor order.
        let base = shared.weights().to_vec();
        let mut merged = base.clone();
        for agent in &learners[..n] {
            for ((m, w), b) in merged.iter_mut().zip(agent.weights()).zip(&base) {
                *m += w - b;
            }
        }
        shared.set_weights(&merged);
        for agent in &mut learners {
            agent.set_weights(&merged);
            agent.set_episode(done + n);
        }
        for (ret, steps) in results {
            history.push(Episode { ret, steps });
            wall.push(t0.elapsed().as_secs_f64());
        }
        let checkpoint = (done + n) / 100 != done / 100;
        done += n;
        progress(Progress {
            episodes: done,
            window_mean_steps: window_mean(&history, 150),
            wall_s: t0.elapsed().as_secs_f64(),
            policy: checkpoint.then(|| {
                BalancePolicy::Sarsa(SarsaPolicy { features: features.clone(), weights: shared.weights().to_vec() })
            }),
        });
    }
    let policy = BalancePolicy::Sarsa(SarsaPolicy { features, weights: shared.weights().to_vec() });
    Ok(Trained { policy, history, wall_s: wall })
}

/// Fitted Q-iteration's constants for the balance run.
pub fn fqi_params(state: StateKind) -> FqiParams {
    let dims = state.dims();
    FqiParams {
        trees: ExtraTreesParams { trees: 20, k: dims + 1, n_min: 4 },
        iterations: 60,
        gamma: 0.95,
        freeze_after: Some(5),
    }
}

/// Trains fitted Q-iteration: the first round's episodes at random (or, given a `prior`
/// policy, under that policy with the nearest action of the set and 20% random actions, as the
/// thesis loaded earlier runs' episodes), then rounds of `per_round` episodes under ε-greedy
/// (ε 0.1) on the latest Q, a fit after each.
#[allow(clippy::too_many_arguments)] // The run's settings, each used once.
pub fn train_fqi(
    gait: &Gait,
    sim: &SimConfig,
    task: &TaskConfig,
    episodes: usize,
    per_round: usize,
    seed: u64,
    prior: Option<&BalancePolicy>,
    mut progress: impl FnMut(Progress),
) -> Result<Trained, sim_backend::SimError> {
    let threads = rayon::current_num_threads().max(1);
    let envs = std::sync::Mutex::new(make_envs(gait, sim, task, threads)?);
    let params = fqi_params(task.state);
    let mut q = FittedQ::new(task.actions.len(), task.state.dims(), params);
    let mut data: Vec<Transition> = Vec::new();
    let (mut history, mut wall) = (Vec::with_capacity(episodes), Vec::with_capacity(episodes));
    let t0 = Instant::now();
    let mut done = 0;
    let mut fitted = false;
    while done < episodes {
        let n = per_round.max(1).min(episodes - done);
        // Episodes in parallel, each on an environment taken from the pool.
        let q_ref = &q;
        let rounds: Vec<Vec<Transition>> = (done..done + n)
            .into_par_iter()
            .map(|k| {
                let mut env = envs.lock().map(|mut e| e.pop()).ok().flatten();
                let mut rng = episode_rng(seed, k as u64);
                let out = match env.as_mut() {
                    Some(env) if !fitted && prior.is_some() => {
                        prior.map(|p| collect_with_prior(env, p, &mut rng)).unwrap_or_default()
                    }
                    Some(env) => {
                        let mut policy = |o: &Obs, r: &mut ChaCha8Rng| {
                            if !fitted || r.random::<f64>() < 0.1 {
                                r.random_range(0..q_ref.actions())
                            } else {
                                q_ref.greedy(o.as_slice(), r)
                            }
                        };
                        fqi::collect(env, 1, &mut rng, Some(&mut policy))
                    }
                    None => Vec::new(),
                };
                if let (Some(e), Ok(mut pool)) = (env, envs.lock()) {
                    pool.push(e);
                }
                out
            })
            .collect();
        for episode in rounds {
            let ret = episode.iter().map(|t| t.r).sum();
            history.push(Episode { ret, steps: episode.len() });
            wall.push(t0.elapsed().as_secs_f64());
            data.extend(episode);
        }
        done += n;
        q.fit(&data, seed.wrapping_add(done as u64), |_, _| {});
        fitted = true;
        progress(Progress {
            episodes: done,
            window_mean_steps: window_mean(&history, 150),
            wall_s: t0.elapsed().as_secs_f64(),
            policy: Some(BalancePolicy::Fqi(q.clone())),
        });
    }
    Ok(Trained { policy: BalancePolicy::Fqi(q), history, wall_s: wall })
}

/// One episode under `prior`, its feedback change rounded to the nearest action, with 20% random
/// actions; its transitions.
fn collect_with_prior(env: &mut BalanceEnv, prior: &BalancePolicy, rng: &mut ChaCha8Rng) -> Vec<Transition> {
    use crate::rl::env::Environment;
    let mut actor = super::policy::Actor::new(prior.clone(), env.config());
    let actions = env.config().actions.clone();
    let mut out = Vec::new();
    let mut s = env.reset(rng);
    loop {
        let delta = actor.act(env.walker(), &env.sensed(), rng);
        let a = if rng.random::<f64>() < 0.2 {
            rng.random_range(0..actions.len())
        } else {
            (0..actions.len())
                .min_by(|&i, &j| (actions[i] - delta).abs().total_cmp(&(actions[j] - delta).abs()))
                .unwrap_or(0)
        };
        let step = env.step(a);
        let last = step.terminated || step.truncated;
        out.push(Transition { s, a, r: step.reward, s2: step.obs, terminal: step.terminated, last });
        if last {
            return out;
        }
        s = step.obs;
    }
}

/// Mean steps of the last `width` episodes.
pub fn window_mean(history: &[Episode], width: usize) -> f64 {
    let tail = &history[history.len().saturating_sub(width)..];
    if tail.is_empty() { 0.0 } else { tail.iter().map(|e| e.steps as f64).sum::<f64>() / tail.len() as f64 }
}

/// The best mean of any `width` consecutive episodes, and the first episode (1-based) at which
/// the mean of the `width` episodes ending there reached `goal` (and the wall time then).
pub fn window_stats(history: &[Episode], wall_s: &[f64], width: usize, goal: f64) -> (f64, Option<usize>, Option<f64>) {
    let mut best = 0.0f64;
    let mut reached = None;
    let mut sum = 0.0;
    for (k, e) in history.iter().enumerate() {
        sum += e.steps as f64;
        if k >= width {
            sum -= history[k - width].steps as f64;
        }
        let n = (k + 1).min(width) as f64;
        let mean = sum / n;
        if k + 1 >= width.min(history.len()) {
            best = best.max(mean);
            if reached.is_none() && mean >= goal {
                reached = Some(k + 1);
            }
        }
    }
    (best, reached, reached.and_then(|k| wall_s.get(k - 1).copied()))
}
