//! `controller balance rounds`: learning from scratch in rounds of FQI and its linear fit
//! ([`controller::balance::rounds`]), the best candidate chosen on held-out episodes and then
//! evaluated on the standard ones.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use controller::balance::analysis::VelocitySource;
use controller::balance::eval::{self, EvalPlan, EvalReport};
use controller::balance::policy::{BalancePolicy, PolicyFile};
use controller::balance::rounds::{self, Candidate, Round, RoundsPlan};
use controller::balance::train::{self, Algo, RunSpec};
use serde::Serialize;
use sim_backend::engine::EngineKind;

use super::{DEFAULT_GAIT, TaskChoice, command_line, load_gait, progress_bar, sim_config, write_curve};

/// `balance rounds`.
#[derive(Args)]
pub struct RoundsArgs {
    /// Seed of everything random.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Rounds.
    #[arg(long, default_value_t = 3)]
    rounds: usize,
    /// Training episodes of the first round (from random actions).
    #[arg(long, default_value_t = 800)]
    first_episodes: usize,
    /// Training episodes of every later round (the first 100 under the previous fit).
    #[arg(long, default_value_t = 600)]
    episodes: usize,
    /// Evaluation episodes the linear fit is made on (seeds 0, 1, …).
    #[arg(long, default_value_t = 20)]
    fit_episodes: usize,
    /// Held-out episodes both candidates of a round are scored on.
    #[arg(long, default_value_t = 20)]
    select_episodes: usize,
    /// Seed of the first held-out episode (must not overlap the fit's seeds).
    #[arg(long, default_value_t = 1_000_000)]
    select_seed: u64,
    /// Standard evaluation episodes of the chosen policy at the end (seeds 0, 1, …, as `balance
    /// eval` runs them); 0 for none.
    #[arg(long, default_value_t = 100)]
    test_episodes: usize,
    /// The lateral velocity the agent and the fit read.
    #[arg(long, value_enum, default_value = "estimated")]
    velocity: VelocitySource,
    /// Physics engine.
    #[arg(long, value_enum, default_value = "mujoco")]
    engine: EngineKind,
    /// The gait file.
    #[arg(long, default_value = DEFAULT_GAIT)]
    gait: PathBuf,
    /// Step cap per episode (default: the task's 2500), for smoke runs.
    #[arg(long)]
    max_steps: Option<usize>,
    /// Where each round's curve and policies, and the chosen policy, go.
    #[arg(long, default_value = "runs/balance/rounds")]
    out: PathBuf,
}

/// One line per round.
#[derive(Serialize)]
struct RoundLine<'a> {
    round: usize,
    episodes: usize,
    best_window_mean_steps: f64,
    fqi_on_fit: &'a EvalReport,
    fqi_select: &'a EvalReport,
    fit_select: Option<&'a EvalReport>,
    /// The fit's coefficients.
    fit: Option<&'a controller::balance::policy::LinearPolicy>,
    /// The feedback the fit settles at, upright and still at mid-cycle (phase π).
    fit_settles_at: Option<f64>,
    wall_s: f64,
    total_wall_s: f64,
}

/// The last line.
#[derive(Serialize)]
struct Summary {
    seed: u64,
    engine: EngineKind,
    velocity: VelocitySource,
    rounds: usize,
    training_episodes: usize,
    best_round: usize,
    best_candidate: Candidate,
    best_select: EvalReport,
    test: Option<EvalReport>,
    total_wall_s: f64,
    /// Wall time to the end of the first round whose better candidate averaged the thesis's
    /// best window (1100 steps) on the held-out episodes.
    wall_s_to_1100: Option<f64>,
    policy: String,
}

pub fn run(a: RoundsArgs) -> Result<()> {
    // Rounds train run 3 of Table 4.1 on this project's task.
    let spec = RunSpec::table(3, TaskChoice::Project.make()).context("run 3 is in the table")?;
    let mut task = spec.task.clone();
    task.state = a.velocity.state();
    if let Some(m) = a.max_steps {
        if !(1..=100_000).contains(&m) {
            anyhow::bail!("--max-steps must be 1..=100000, got {m}");
        }
        task.max_steps = m;
    }
    let plan = RoundsPlan {
        rounds: a.rounds,
        first_episodes: a.first_episodes,
        episodes: a.episodes,
        per_fit: 100,
        fit: EvalPlan::standard(a.fit_episodes, 0),
        select: EvalPlan::standard(a.select_episodes, a.select_seed),
        velocity: a.velocity,
        seed: a.seed,
    };
    plan.validate(&task)?;
    if a.test_episodes > 100_000 {
        anyhow::bail!("--test-episodes must be 0..=100000, got {}", a.test_episodes);
    }
    let gait = load_gait(&a.gait)?;
    let sim = sim_config(a.engine, spec.physics_ms);
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let made_by = command_line();
    let save = |policy: &BalancePolicy, path: PathBuf, what: &str| -> Result<()> {
        let file = PolicyFile { task: task.clone(), policy: policy.clone(), made_by: format!("{made_by} ({what})") };
        Ok(file.save(&path)?)
    };

    let bar = progress_bar(a.first_episodes, "round 1".into());
    let hidden = bar.is_hidden();
    let mut total_wall_s = 0.0;
    let mut failure: Option<anyhow::Error> = None;
    let mut finished = |r: &Round| {
        total_wall_s += r.wall_s;
        let dir = a.out.join(format!("round{}", r.round));
        let written = (|| -> Result<()> {
            std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
            #[derive(Serialize)]
            struct Meta {
                run: u32,
                algo: Algo,
                engine: EngineKind,
                seed: u64,
                round: usize,
            }
            let meta = Meta { run: 3, algo: Algo::Fqi, engine: a.engine, seed: a.seed, round: r.round };
            let title = format!("Round {} (FQI, {:?}), seed {}: steps per episode", r.round, a.engine, a.seed);
            write_curve(&dir.join("fqi"), meta, &r.trained.history, &title)?;
            save(&r.trained.policy, dir.join("fqi.policy"), &format!("round {}, greedy FQI", r.round))?;
            let linear = r.fit.as_ref().map(|(_, l)| l);
            if let Some(l) = linear {
                let fit = BalancePolicy::Linear(l.clone());
                save(&fit, dir.join("fit.policy"), &format!("round {}, relative fit", r.round))?;
            }
            let (best, _, _) = train::window_stats(&r.trained.history, &r.trained.wall_s, 150, 250.0);
            let line = RoundLine {
                round: r.round,
                episodes: r.trained.history.len(),
                best_window_mean_steps: best,
                fqi_on_fit: &r.fqi_on_fit,
                fqi_select: &r.fqi_select,
                fit_select: r.fit_select.as_ref(),
                fit: linear,
                fit_settles_at: linear.and_then(|l| l.settles_at(std::f64::consts::PI)),
                wall_s: r.wall_s,
                total_wall_s,
            };
            println!("{}", serde_json::to_string(&line)?);
            Ok(())
        })();
        if let Err(e) = written {
            failure.get_or_insert(e);
        }
        bar.reset();
        bar.set_length(a.episodes as u64);
        bar.set_message(format!("round {}", r.round + 1));
    };
    let progress = |round: usize, p: train::Progress| {
        bar.set_position(p.episodes as u64);
        bar.set_message(format!("round {round} mean {:.0} steps", p.window_mean_steps));
        if hidden {
            // Not a terminal (a log file): one line per fit.
            eprintln!(
                "round {round}: {} episodes, last-150 mean {:.0} steps, {:.0} s",
                p.episodes, p.window_mean_steps, p.wall_s
            );
        }
    };
    let all = rounds::run(&gait, &sim, &task, &plan, progress, &mut finished)?;
    bar.finish_and_clear();
    if let Some(e) = failure {
        return Err(e);
    }
    let (index, candidate) = rounds::best(&all).context("at least one round ran")?;
    let chosen = &all[index];
    let policy = &chosen.policy(candidate);
    let path = a.out.join("best.policy");
    save(policy, path.clone(), &format!("round {}, {candidate:?}", chosen.round))?;
    let t0 = std::time::Instant::now();
    let test = (a.test_episodes > 0)
        .then(|| eval::evaluate(&gait, &sim, &task, policy, &EvalPlan::standard(a.test_episodes, 0)).map(|r| r.0))
        .transpose()?;
    let summary = Summary {
        seed: a.seed,
        engine: a.engine,
        velocity: a.velocity,
        rounds: all.len(),
        training_episodes: all.iter().map(|r| r.trained.history.len()).sum(),
        best_round: chosen.round,
        best_candidate: candidate,
        best_select: chosen.best().1.clone(),
        test,
        // The test is not part of learning; it is reported, not counted.
        total_wall_s: all.iter().map(|r| r.wall_s).sum(),
        wall_s_to_1100: all
            .iter()
            .scan(0.0, |wall, r| {
                *wall += r.wall_s;
                Some((*wall, r.best().1.mean_steps))
            })
            .find(|(_, steps)| *steps >= 1100.0)
            .map(|(wall, _)| wall),
        policy: path.display().to_string(),
    };
    eprintln!(
        "wrote every round to {} and the chosen policy to {} ({:.0} s of test)",
        a.out.display(),
        path.display(),
        t0.elapsed().as_secs_f64()
    );
    println!("{}", serde_json::to_string(&summary)?);
    Ok(())
}
