//! `controller rl bench-env`: trains an agent on a benchmark, evaluates its greedy policy over
//! 100 episodes, and writes the learning curve (JSON and SVG) and the agent file.
//!
//! The per-benchmark settings below are the ones the README's results table was measured with.

use std::path::{Path, PathBuf};
use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::agent_file::{self, Agent, AnyFeatures};
use super::curve::{self, Episode};
use super::env::{Environment, Obs};
use super::envs::EnvName;
use super::extra_trees::ExtraTreesParams;
use super::fqi::{self, FittedQ, FqiParams};
use super::policy::Exploration;
use super::rbf::RbfGrid;
use super::sarsa::{Sarsa, SarsaParams, Traces};
use super::tiles::TileCoder;

/// The learning algorithm.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Algo {
    /// Linear SARSA(λ): tile coding on MountainCar and Acrobot, RBFs otherwise.
    Sarsa,
    /// SARSA(λ) with RBF features on any benchmark.
    SarsaRbf,
    /// Fitted Q-iteration with Extra-Trees.
    Fqi,
}

/// What a benchmark run achieved.
#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    /// Environment.
    pub env: &'static str,
    /// Algorithm.
    pub algo: Algo,
    /// Training episodes.
    pub episodes: usize,
    /// Mean return of the greedy policy over the evaluation episodes.
    pub greedy_mean_return: f64,
    /// Its standard error.
    pub greedy_se: f64,
    /// The benchmark's threshold.
    pub threshold: f64,
    /// Whether the greedy mean of the final policy reached the threshold.
    pub solved: bool,
    /// Training episodes from which on the policy stayed solved: the first 20-episode greedy
    /// check after which every later check, and the final evaluation, reached the threshold.
    /// `None` when the final policy is not solved.
    pub episodes_to_solve: Option<usize>,
    /// Evaluation episodes.
    pub eval_episodes: usize,
    /// Seed.
    pub seed: u64,
    /// Wall-clock training time (s).
    pub train_s: f64,
    /// Car-on-the-hill only: Ernst et al.'s score and its optimum.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub car_on_the_hill: Option<CarScores>,
}

/// Car-on-the-hill as Ernst et al. (2005) score it: the greedy policy's discounted return
/// averaged over their 289 start states, beside value iteration's optimum over the same states.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct CarScores {
    /// Mean discounted return of the greedy policy over the start grid.
    pub grid_discounted_return: f64,
    /// Mean of the value-iteration optimum over the start grid.
    pub grid_optimal_return: f64,
    /// Steps from (−0.5, 0) to the top under the greedy policy (`None`: it never got there).
    pub steps_to_top: Option<usize>,
    /// Fewest steps from (−0.5, 0), from the value-iteration optimum V = γ^(k−1).
    pub optimal_steps_to_top: usize,
}

impl CarScores {
    /// Scores `policy` (state → action).
    pub fn measure(mut policy: impl FnMut(&[f64]) -> usize) -> CarScores {
        use super::envs::car_on_hill::{ValueGrid, discounted_return, start_grid};
        let grid_discounted_return = start_grid().map(|s| discounted_return(s, &mut policy).0).sum::<f64>() / 289.0;
        let (ret, steps) = discounted_return([-0.5, 0.0], &mut policy);
        let optimum = ValueGrid::solve(201, 201, 0.95, 1e-7);
        let v = optimum.value(-0.5, 0.0);
        CarScores {
            grid_discounted_return,
            grid_optimal_return: optimum.grid_mean(),
            steps_to_top: (ret > 0.0).then_some(steps),
            optimal_steps_to_top: (v.ln() / 0.95f64.ln()).round() as usize + 1,
        }
    }
}

/// Tracks the greedy checks during training: when the policy last became solved and stayed so.
#[derive(Clone, Copy, Debug, Default)]
struct SolvedSince(Option<usize>);

impl SolvedSince {
    fn check(&mut self, episodes: usize, passed: bool) {
        self.0 = match (passed, self.0) {
            (true, Some(k)) => Some(k),
            (true, None) => Some(episodes),
            (false, _) => None,
        };
    }

    /// The answer, given whether the final evaluation passed.
    fn finish(self, final_passed: bool, episodes: usize) -> Option<usize> {
        if final_passed { Some(self.0.unwrap_or(episodes)) } else { None }
    }
}

/// Evaluates `policy` greedily over `episodes` evaluation episodes; returns (mean, s.e.).
pub fn evaluate(
    env: &mut dyn Environment,
    episodes: usize,
    rng: &mut ChaCha8Rng,
    mut policy: impl FnMut(&Obs, &mut ChaCha8Rng) -> usize,
) -> (f64, f64) {
    let mut rets = Vec::with_capacity(episodes);
    for _ in 0..episodes {
        let mut obs = env.eval_reset(rng);
        let mut ret = 0.0;
        loop {
            let a = policy(&obs, rng);
            let s = env.step(a);
            ret += s.reward;
            if s.terminated || s.truncated {
                break;
            }
            obs = s.obs;
        }
        rets.push(ret);
    }
    let n = rets.len().max(1) as f64;
    let mean = rets.iter().sum::<f64>() / n;
    let var = rets.iter().map(|r| (r - mean) * (r - mean)).sum::<f64>() / (n - 1.0).max(1.0);
    (mean, (var / n).sqrt())
}

/// The SARSA settings for a benchmark: features and constants.
pub fn sarsa_setup(env: EnvName, rbf: bool) -> (AnyFeatures, SarsaParams) {
    let e = env.make();
    let (lo, hi) = e.obs_bounds();
    let (lo, hi) = (lo.as_slice().to_vec(), hi.as_slice().to_vec());
    let greedy = Exploration::EpsilonGreedy { epsilon: 0.0, decay: 1.0, min: 0.0 };
    let decaying = Exploration::EpsilonGreedy { epsilon: 0.1, decay: 0.99, min: 0.0 };
    let base = SarsaParams {
        alpha: 0.1,
        lambda: 0.9,
        gamma: e.gamma(),
        traces: Traces::Replacing,
        exploration: greedy,
        initial_weight: 0.0,
    };
    let grid = |counts: &[usize], width: f64| {
        // The bounds are valid by construction (every environment's hi exceeds its lo).
        AnyFeatures::Rbf(RbfGrid::new(&lo, &hi, counts, width).expect("valid grid").normalized(true))
    };
    match (env, rbf) {
        // Sutton and Barto, 2nd ed., §10.1 and §12.7: 8 tilings of 8 × 8, α = 0.5/8, λ = 0.9,
        // optimistic zero initial values and no other exploration.
        (EnvName::Mountaincar, false) => {
            (AnyFeatures::Tiles(TileCoder::new(&lo, &hi, 8, 8)), SarsaParams { alpha: 0.5 / 8.0, ..base })
        }
        (EnvName::Mountaincar, true) => (grid(&[18, 18], 0.7), SarsaParams { alpha: 0.5, ..base }),
        (EnvName::Acrobot, false) => {
            (AnyFeatures::Tiles(TileCoder::new(&lo, &hi, 5, 8)), SarsaParams { alpha: 0.2 / 8.0, ..base })
        }
        (EnvName::Acrobot, true) => (grid(&[4, 4, 4, 4, 6, 6], 0.7), SarsaParams { alpha: 0.3, ..base }),
        // Optimistic: Q starts at the largest discounted return, 1/(1 − γ) = 100, so that every
        // untried action looks best and gets tried.
        (EnvName::Cartpole, _) => (grid(&[5, 7, 9, 9], 0.7), SarsaParams { alpha: 0.2, initial_weight: 100.0, ..base }),
        (EnvName::CarOnTheHill, _) => (grid(&[15, 15], 0.7), SarsaParams { alpha: 0.5, exploration: decaying, ..base }),
    }
}

/// Fitted Q-iteration settings: Ernst et al.'s M = 50, K = all attributes, n_min = 2, the tree
/// structures frozen after 10 iterations.
pub fn fqi_setup(env: &dyn Environment) -> FqiParams {
    FqiParams {
        trees: ExtraTreesParams { trees: 50, k: env.obs_dim() + 1, n_min: 2 },
        iterations: if env.gamma() < 1.0 { 50 } else { 100 },
        gamma: env.gamma().min(0.99),
        // Grow new trees for the first 10 iterations, then refit their leaves (Ernst et al.).
        freeze_after: Some(10),
    }
}

/// Files written by a run.
#[derive(Clone, Debug)]
pub struct Outputs {
    /// Learning curve, JSON.
    pub curve_json: PathBuf,
    /// Learning curve, SVG.
    pub curve_svg: PathBuf,
    /// The agent.
    pub agent: PathBuf,
}

impl Outputs {
    /// `<dir>/<env>-<algo>-seed<seed>.{curve.json, curve.svg, agent}`.
    pub fn in_dir(dir: &Path, env: &str, algo: Algo, seed: u64) -> Outputs {
        let stem = format!("{env}-{algo:?}-seed{seed}").to_lowercase();
        Outputs {
            curve_json: dir.join(format!("{stem}.curve.json")),
            curve_svg: dir.join(format!("{stem}.curve.svg")),
            agent: dir.join(format!("{stem}.agent")),
        }
    }
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// Writing an output failed.
    #[error("cannot write {path}")]
    Write {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The agent file could not be written.
    #[error(transparent)]
    Agent(#[from] agent_file::AgentFileError),
    /// The curve did not serialise.
    #[error("cannot serialise the learning curve")]
    Json(#[source] serde_json::Error),
}

fn write(path: &Path, text: &str) -> Result<(), BenchError> {
    std::fs::write(path, text).map_err(|source| BenchError::Write { path: path.display().to_string(), source })
}

/// Trains `algo` on `env` for `episodes` episodes with `seed`, evaluates it, and writes the
/// outputs; `progress(done, total)` now and then.
pub fn run(
    env_name: EnvName,
    algo: Algo,
    seed: u64,
    episodes: usize,
    out: Option<&Outputs>,
    mut progress: impl FnMut(usize, usize),
) -> Result<BenchReport, BenchError> {
    let mut env = env_name.make();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut eval_rng = ChaCha8Rng::seed_from_u64(seed ^ 0xE7A1);
    let threshold = env.solved_at();
    let t0 = Instant::now();
    let mut history = Vec::with_capacity(episodes);
    let mut since = SolvedSince::default();
    let eval_every = (episodes / 20).max(10);
    let mut car = None;
    let (agent, (mean, se)) = match algo {
        Algo::Sarsa | Algo::SarsaRbf => {
            let (features, params) = sarsa_setup(env_name, algo == Algo::SarsaRbf);
            let mut agent = Sarsa::new(features, env.num_actions(), params);
            for k in 1..=episodes {
                let (ret, steps) = agent.train_episode(env.as_mut(), &mut rng);
                history.push(Episode { ret, steps });
                if k % eval_every == 0 {
                    let (m, _) = evaluate(env.as_mut(), 20, &mut eval_rng, |o, r| agent.greedy(o, r));
                    since.check(k, m >= threshold);
                }
                if k % 10 == 0 {
                    progress(k, episodes);
                }
            }
            let score = evaluate(env.as_mut(), 100, &mut eval_rng, |o, r| agent.greedy(o, r));
            if env_name == EnvName::CarOnTheHill {
                car = Some(CarScores::measure(|s| agent.greedy(&Obs::new(s), &mut eval_rng)));
            }
            let weights = agent.weights().to_vec();
            (
                Agent::Sarsa {
                    features: agent.features().clone(),
                    params: *agent.params(),
                    actions: env.num_actions(),
                    weights,
                },
                score,
            )
        }
        Algo::Fqi => {
            let params = fqi_setup(env.as_ref());
            let mut q = FittedQ::new(env.num_actions(), env.obs_dim(), params);
            // Half the episodes at random, then rounds under the ε-greedy policy of the latest Q.
            let rounds = 4;
            let first = episodes.div_ceil(2);
            let mut data = fqi::collect(env.as_mut(), first, &mut rng, None);
            record(&data, &mut history);
            q.fit(&data, seed, |_, _| {});
            progress(first, episodes);
            let per_round = (episodes - first).div_ceil(rounds);
            let mut done = first;
            while done < episodes {
                let n = per_round.min(episodes - done);
                let more = {
                    let current = &q;
                    let mut policy = |o: &Obs, r: &mut ChaCha8Rng| {
                        if rand::RngExt::random::<f64>(r) < 0.1 {
                            rand::RngExt::random_range(r, 0..current.actions())
                        } else {
                            current.greedy(o.as_slice(), r)
                        }
                    };
                    fqi::collect(env.as_mut(), n, &mut rng, Some(&mut policy))
                };
                record(&more, &mut history);
                data.extend(more);
                q.fit(&data, seed.wrapping_add(done as u64), |_, _| {});
                done += n;
                progress(done, episodes);
                let (m, _) = evaluate(env.as_mut(), 20, &mut eval_rng, |o, r| q.greedy(o.as_slice(), r));
                since.check(done, m >= threshold);
            }
            let score = evaluate(env.as_mut(), 100, &mut eval_rng, |o, r| q.greedy(o.as_slice(), r));
            if env_name == EnvName::CarOnTheHill {
                car = Some(CarScores::measure(|s| q.greedy(s, &mut eval_rng)));
            }
            (Agent::Fqi(q), score)
        }
    };
    let train_s = t0.elapsed().as_secs_f64();
    if let Some(o) = out {
        let windows = curve::windows(&history, (history.len() / 50).max(1));
        #[derive(Serialize)]
        struct Run {
            env: &'static str,
            algo: Algo,
            seed: u64,
        }
        let file = curve::CurveFile { run: Run { env: env.name(), algo, seed }, episodes: &history, windows: &windows };
        let json = serde_json::to_string(&file).map_err(BenchError::Json)?;
        write(&o.curve_json, &json)?;
        let title = format!("{} — {:?}, seed {seed}", env.name(), algo);
        write(&o.curve_svg, &curve::chart(&title, &windows).to_svg(900.0, 450.0))?;
        agent_file::save(&o.agent, env.name(), &agent)?;
    }
    Ok(BenchReport {
        env: env.name(),
        algo,
        episodes,
        greedy_mean_return: mean,
        greedy_se: se,
        threshold,
        solved: mean >= threshold,
        episodes_to_solve: since.finish(mean >= threshold, episodes),
        eval_episodes: 100,
        seed,
        train_s,
        car_on_the_hill: car,
    })
}

/// Adds one history entry per collected episode.
fn record(data: &[fqi::Transition], history: &mut Vec<Episode>) {
    let (mut ret, mut steps) = (0.0, 0);
    for t in data {
        ret += t.r;
        steps += 1;
        if t.last {
            history.push(Episode { ret, steps });
            ret = 0.0;
            steps = 0;
        }
    }
}
