//! `controller balance train`: one run of Table 4.1, its curve, plot, policy and summary.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use controller::balance::env::{StateKind, TaskConfig};
use controller::balance::policy::PolicyFile;
use controller::balance::train::{self, Algo, RunSpec};
use serde::Serialize;
use sim_backend::engine::EngineKind;

use super::{DEFAULT_GAIT, TaskChoice, load_gait, progress_bar, sim_config, write_curve};

/// `balance train`.
#[derive(Args)]
pub struct TrainArgs {
    /// The run of Table 4.1: 1 SARSA 3 states, 2 SARSA 4 states, 3 FQI 4 states, 4 SARSA 3 states
    /// at an 8 ms physics step.
    #[arg(long)]
    run: u32,
    /// Seed of everything random.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Where the curve, its plot and the policy go.
    #[arg(long, default_value = "runs/balance")]
    out: PathBuf,
    /// Training episodes (default: the run's).
    #[arg(long)]
    episodes: Option<usize>,
    /// Parallel SARSA learners (default: one per core); FQI collects on every core.
    #[arg(long)]
    actors: Option<usize>,
    /// Physics engine.
    #[arg(long, value_enum, default_value = "mujoco")]
    engine: EngineKind,
    /// The gait file.
    #[arg(long, default_value = DEFAULT_GAIT)]
    gait: PathBuf,
    /// The task definition.
    #[arg(long, value_enum, default_value = "project")]
    task: TaskChoice,
    /// FQI: collect the first round's episodes under this policy (with 20% random actions), as
    /// the thesis loaded earlier runs' episodes.
    #[arg(long)]
    prior: Option<PathBuf>,
    /// Runs 2 and 3: the lateral velocity the agent reads, the simulator's truth (the thesis) or
    /// the robot's own estimate (then the policy can run on the robot).
    #[arg(long, value_enum, default_value = "truth")]
    velocity: controller::balance::analysis::VelocitySource,
}

#[derive(Serialize)]
struct TrainSummary {
    run: u32,
    algo: Algo,
    task: TaskChoice,
    engine: EngineKind,
    physics_ms: f64,
    seed: u64,
    episodes: usize,
    best_window_mean_steps: f64,
    episodes_to_250: Option<usize>,
    minutes_to_1100: Option<f64>,
    wall_s: f64,
    policy: String,
}

pub fn run(a: TrainArgs) -> Result<()> {
    let Some(mut spec) = RunSpec::table(a.run, a.task.make()) else {
        bail!("--run must be 1, 2, 3 or 4, got {}", a.run)
    };
    if let Some(e) = a.episodes {
        if !(1..=1_000_000).contains(&e) {
            bail!("--episodes must be 1..=1000000, got {e}");
        }
        spec.episodes = e;
    }
    if spec.task.state != StateKind::Three {
        spec.task.state = a.velocity.state();
    } else if a.velocity != controller::balance::analysis::VelocitySource::Truth {
        bail!("--velocity: run {} reads no lateral velocity", a.run);
    }
    let gait = load_gait(&a.gait)?;
    let sim = sim_config(a.engine, spec.physics_ms);
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let stem = a.out.join(format!("run{}-seed{}", a.run, a.seed));
    let bar = progress_bar(spec.episodes, format!("run {} ({:?})", a.run, spec.algo));
    let hidden = bar.is_hidden();
    let report = |p: train::Progress| {
        bar.set_position(p.episodes as u64);
        bar.set_message(format!("run {} mean {:.0} steps", a.run, p.window_mean_steps));
        if hidden {
            // Not a terminal (a log file): one line per round.
            eprintln!(
                "run {}: {} episodes, last-150 mean {:.0} steps, {:.0} s",
                a.run, p.episodes, p.window_mean_steps, p.wall_s
            );
        }
    };
    let actors = a.actors.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let trained = match spec.algo {
        Algo::Sarsa => {
            train::train_sarsa(&gait, &sim, &spec.task, train::sarsa_params(), spec.episodes, actors, a.seed, report)?
        }
        Algo::Fqi => {
            let prior = a.prior.as_ref().map(|p| PolicyFile::load(p)).transpose()?;
            train::train_fqi(
                &gait,
                &sim,
                &spec.task,
                spec.episodes,
                100,
                a.seed,
                prior.as_ref().map(|p| &p.policy),
                report,
            )?
        }
    };
    bar.finish_and_clear();
    let (best, to_250, _) = train::window_stats(&trained.history, &trained.wall_s, 150, 250.0);
    let (_, _, wall_1100) = train::window_stats(&trained.history, &trained.wall_s, 150, 1100.0);
    #[derive(Serialize)]
    struct Run<'a> {
        run: u32,
        algo: Algo,
        engine: EngineKind,
        seed: u64,
        task: &'a TaskConfig,
    }
    let title = format!(
        "Run {} ({:?}, {:?}), seed {}: steps per episode, 150-episode windows",
        a.run, spec.algo, a.engine, a.seed
    );
    let run = Run { run: a.run, algo: spec.algo, engine: a.engine, seed: a.seed, task: &spec.task };
    let (curve_json, curve_svg) = write_curve(&stem, run, &trained.history, &title)?;
    let policy_path = stem.with_extension("policy");
    let made_by = format!(
        "controller balance train --run {} --seed {} --episodes {} --engine {:?} --task {:?}{}{}",
        a.run,
        a.seed,
        spec.episodes,
        a.engine,
        a.task,
        if spec.task.state == StateKind::FourEstimated { " --velocity estimated" } else { "" },
        a.prior.as_ref().map(|p| format!(" --prior {}", p.display())).unwrap_or_default()
    )
    .to_lowercase();
    PolicyFile { task: spec.task.clone(), policy: trained.policy, made_by }.save(&policy_path)?;
    eprintln!("wrote {}, {} and {}", curve_json.display(), curve_svg.display(), policy_path.display());
    let summary = TrainSummary {
        run: a.run,
        algo: spec.algo,
        task: a.task,
        engine: a.engine,
        physics_ms: spec.physics_ms,
        seed: a.seed,
        episodes: trained.history.len(),
        best_window_mean_steps: best,
        episodes_to_250: to_250,
        minutes_to_1100: wall_1100.map(|s| s / 60.0),
        wall_s: trained.wall_s.last().copied().unwrap_or(0.0),
        policy: policy_path.display().to_string(),
    };
    println!("{}", serde_json::to_string(&summary)?);
    Ok(())
}
