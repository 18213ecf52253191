//! `controller balance analyse`: a policy traced into Figs 4.8–4.11 and the two linear
//! regressions of §4.3.1, fitted and evaluated.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use controller::balance::env::TaskConfig;
use controller::balance::eval::{self, EvalPlan, EvalReport};
use controller::balance::policy::{BalancePolicy, LinearPolicy, PolicyFile};
use serde::Serialize;
use sim_backend::engine::EngineKind;

use super::{DEFAULT_GAIT, DEFAULT_POLICY, command_line, load_gait, sim_config};

/// `balance analyse`.
#[derive(Args)]
pub struct AnalyseArgs {
    /// The policy file (default: the shipped one).
    #[arg(long)]
    policy: Option<PathBuf>,
    /// The gait file.
    #[arg(long, default_value = DEFAULT_GAIT)]
    gait: PathBuf,
    /// Where the figures and the two linear policies (relative.policy, absolute.policy) go.
    #[arg(long, default_value = "runs/balance/analysis")]
    out: PathBuf,
    /// Physics engine.
    #[arg(long, value_enum, default_value = "mujoco")]
    engine: EngineKind,
    /// Seed of the traced episode.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Episodes to evaluate each regression policy on.
    #[arg(long, default_value_t = 20)]
    episodes: usize,
    /// Evaluation episodes the regressions are fitted to (the thesis: 1); the figures show the
    /// first.
    #[arg(long, default_value_t = 1)]
    fit_episodes: usize,
    /// The lateral velocity the regressions read: the simulator's truth, or the robot's own
    /// estimate (then the fitted policies can run on the robot).
    #[arg(long, value_enum, default_value = "truth")]
    velocity: controller::balance::analysis::VelocitySource,
}

pub fn run(a: AnalyseArgs) -> Result<()> {
    use controller::balance::analysis;
    use controller::balance::walker::Walker;
    let path = a.policy.clone().unwrap_or_else(|| PathBuf::from(DEFAULT_POLICY));
    let file = PolicyFile::load(&path)?;
    let gait = load_gait(&a.gait)?;
    let sim = sim_config(a.engine, 1.0);
    let plan = EvalPlan::standard(a.episodes, a.seed);
    let task = &file.task;
    if !(1..=1000).contains(&a.fit_episodes) {
        bail!("--fit-episodes must be 1..=1000, got {}", a.fit_episodes);
    }
    // The episodes the fit reads, traced; the first is the one the figures show.
    let (outcomes, traces) = eval::traced(&gait, &sim, task, &file.policy, &plan, a.fit_episodes)?;
    let (outcome, trace) = (outcomes[0], &traces[0]);
    // The same walker without feedback, tick by tick, for Fig. 4.8.
    let mut open = Walker::new(gait.clone(), task.speed, task.start_phase_rad, task.feedback);
    let ticks = task.feedback.ticks_per_step;
    let mut open_loop = Vec::with_capacity(trace.len());
    for row in trace {
        for _ in 0..ticks {
            open.tick();
        }
        open_loop.push((row.t_s, open.gait().network.output(1)));
    }
    let fitted_steps: usize = traces.iter().map(Vec::len).sum();
    let on_fit_episodes = eval::summarise(&outcomes, task.max_steps, task.feedback.ticks_per_step);
    let (relative, absolute) = analysis::regressions(&traces, a.velocity);
    // The fitted policies read the velocity they were fitted on.
    let fitted_task = TaskConfig { state: a.velocity.state(), ..file.task.clone() };
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let write = |name: &str, chart: &controller::plot::Chart| -> Result<()> {
        let p = a.out.join(name);
        std::fs::write(&p, chart.to_svg(900.0, 450.0)).with_context(|| format!("writing {}", p.display()))
    };
    write("fig-4-8-pcpg-output.svg", &analysis::fig_4_8(trace, &open_loop))?;
    write("fig-4-9-feedback-phase.svg", &analysis::fig_4_9(trace, absolute.as_ref(), a.velocity))?;
    let [tilt, vel] = analysis::fig_4_10(trace, absolute.as_ref(), a.velocity);
    write("fig-4-10-feedback-tilt.svg", &tilt)?;
    write("fig-4-10-feedback-velocity.svg", &vel)?;
    write("fig-4-11-time-series.svg", &analysis::fig_4_11(trace))?;
    let evaluate = |l: LinearPolicy| -> Result<EvalReport> {
        Ok(eval::evaluate(&gait, &sim, &fitted_task, &BalancePolicy::Linear(l), &plan)?.0)
    };
    let relative_eval = relative.as_ref().map(|r| evaluate(analysis::relative_policy(r))).transpose()?;
    let absolute_eval = absolute.as_ref().map(|r| evaluate(analysis::absolute_policy(r))).transpose()?;
    // The two linear policies as policy files, for `balance eval --policy` in either engine.
    let made_by = command_line();
    for (name, policy) in [
        ("relative.policy", relative.as_ref().map(analysis::relative_policy)),
        ("absolute.policy", absolute.as_ref().map(analysis::absolute_policy)),
    ] {
        if let Some(l) = policy {
            let file =
                PolicyFile { task: fitted_task.clone(), policy: BalancePolicy::Linear(l), made_by: made_by.clone() };
            file.save(&a.out.join(name))?;
        }
    }
    #[derive(Serialize)]
    struct Analysis {
        policy: String,
        engine: EngineKind,
        velocity: analysis::VelocitySource,
        traced_steps: usize,
        traced_fell: bool,
        fit_episodes: usize,
        fitted_steps: usize,
        /// The analysed policy itself over the fitted episodes.
        policy_on_fit_episodes: EvalReport,
        relative_regression: Option<analysis::Regression>,
        absolute_regression: Option<analysis::Regression>,
        relative_policy: Option<EvalReport>,
        absolute_policy: Option<EvalReport>,
        figures: String,
    }
    eprintln!("wrote the figures and the linear policies to {}", a.out.display());
    println!(
        "{}",
        serde_json::to_string(&Analysis {
            policy: path.display().to_string(),
            engine: a.engine,
            velocity: a.velocity,
            traced_steps: outcome.steps,
            traced_fell: outcome.fell,
            fit_episodes: a.fit_episodes,
            fitted_steps,
            policy_on_fit_episodes: on_fit_episodes,
            relative_regression: relative,
            absolute_regression: absolute,
            relative_policy: relative_eval,
            absolute_policy: absolute_eval,
            figures: a.out.display().to_string(),
        })?
    );
    Ok(())
}
