//! `controller balance …`: train, evaluate, search and regress balance policies.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand, ValueEnum};
use controller::balance::env::{BalanceEnv, EpisodeOutcome, PushPlan, StateKind, TaskConfig, TraceRow};
use controller::balance::eval::{self, EvalPlan, EvalReport};
use controller::balance::policy::{BalancePolicy, LinearPolicy, PolicyFile};
use controller::balance::train::{self, Algo, RunSpec};
use controller::pcpg::gait::Gait;
use controller::rl::curve;
use serde::Serialize;
use sim_backend::SimConfig;
use sim_backend::engine::EngineKind;

/// The shipped gait and policy.
pub const DEFAULT_GAIT: &str = "config/hoap2/gait.json";
/// The shipped balance policy.
pub const DEFAULT_POLICY: &str = "config/hoap2/balance-policy.bin";

/// Which task definition a run uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TaskChoice {
    /// This project's task (`docs/decisions.md` §36–37).
    Project,
    /// The thesis's task read literally (radius feedback with the side factor, g = 1, full steps).
    Thesis,
}

impl TaskChoice {
    fn make(self) -> fn(StateKind) -> TaskConfig {
        match self {
            TaskChoice::Project => TaskConfig::project,
            TaskChoice::Thesis => TaskConfig::thesis,
        }
    }
}

/// The balance subcommands.
#[derive(Subcommand)]
pub enum BalanceCommand {
    /// Train one run of Table 4.1 and write its curve, plot and policy.
    Train(TrainArgs),
    /// Evaluate a policy greedily over seeded, pushed, noisy episodes.
    Eval(EvalArgs),
    /// Search a linear feedback (bias, tilt and tilt-rate gains) on a grid; write the best.
    Search(SearchArgs),
    /// The measurements behind the task's design (docs/decisions.md §36): open-loop time to a
    /// fall from 16 start phases, for the literal thesis task, with start ramps, and this
    /// project's task.
    Probe(ProbeArgs),
    /// A policy analysed as the thesis does: one evaluation episode traced into Figs 4.8–4.11,
    /// the two linear regressions of §4.3.1, and those linear policies evaluated.
    Analyse(AnalyseArgs),
}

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

/// `balance probe`.
#[derive(Args)]
pub struct ProbeArgs {
    /// The gait file.
    #[arg(long, default_value = DEFAULT_GAIT)]
    gait: PathBuf,
    /// Physics engine.
    #[arg(long, value_enum, default_value = "mujoco")]
    engine: EngineKind,
}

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

/// `balance eval`.
#[derive(Args)]
pub struct EvalArgs {
    /// The policy file (default: the shipped one).
    #[arg(long)]
    policy: Option<PathBuf>,
    /// No feedback at all (the open-loop baseline), on the policy file's task.
    #[arg(long)]
    no_feedback: bool,
    /// The gait file.
    #[arg(long, default_value = DEFAULT_GAIT)]
    gait: PathBuf,
    /// Episodes.
    #[arg(long, default_value_t = 100)]
    episodes: usize,
    /// Seed of the first episode.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Walking speed (default: the task's).
    #[arg(long)]
    speed: Option<f64>,
    /// Physics step (ms).
    #[arg(long, default_value_t = 1.0)]
    physics_ms: f64,
    /// Physics engine.
    #[arg(long, value_enum, default_value = "rapier")]
    engine: EngineKind,
    /// Largest lateral push per episode (N); 0 for none.
    #[arg(long, default_value_t = 5.0)]
    push_n: f64,
    /// Ground tilt sideways (degrees; positive lowers the right side).
    #[arg(long, default_value_t = 0.0)]
    ground_roll_deg: f64,
    /// Mass added to the left hand (kg).
    #[arg(long, default_value_t = 0.0)]
    hand_mass_kg: f64,
    /// Constant gyro bias on the roll axis (rad/s).
    #[arg(long, default_value_t = 0.0)]
    gyro_bias: f64,
    /// Gyro noise per sample (rad/s).
    #[arg(long, default_value_t = 0.005)]
    gyro_noise: f64,
    /// Start at this speed and switch to --speed after --switch-at-s seconds.
    #[arg(long)]
    start_speed: Option<f64>,
    /// When to switch speed (s).
    #[arg(long, default_value_t = 20.0)]
    switch_at_s: f64,
    /// Step cap per episode (default: the task's 2500).
    #[arg(long)]
    max_steps: Option<usize>,
    /// Which lateral velocity a four-value policy reads: the simulator's truth, or the robot's
    /// own estimate (default: what the policy was made on). Tells whether a policy learnt on
    /// the truth could run on the robot.
    #[arg(long, value_enum)]
    velocity: Option<controller::balance::analysis::VelocitySource>,
    /// rapier: move the robot back to the origin once the torso is this far from it (m); 0:
    /// never, as before docs/decisions.md §47.
    #[arg(long, default_value_t = SimConfig::default().recentre_m)]
    recentre_m: f64,
    /// Record episode 0 into this MCAP file: frames every 8 ms, the commands, the robot in 3D
    /// (open it in Foxglove).
    #[arg(long, value_name = "FILE.mcap")]
    record: Option<PathBuf>,
    /// Draw episode 0 as evenly spaced snapshots into this SVG file (rapier only).
    #[arg(long)]
    figure: Option<PathBuf>,
    /// The first snapshot's time (s).
    #[arg(long, default_value_t = 20.0)]
    figure_from_s: f64,
    /// Time between snapshots (s).
    #[arg(long, default_value_t = 0.128)]
    figure_every_s: f64,
    /// Snapshots (a fall before the last adds one at the fall).
    #[arg(long, default_value_t = 10)]
    figure_frames: usize,
}

/// `balance search`.
#[derive(Args)]
pub struct SearchArgs {
    /// Where the best linear policy goes.
    #[arg(long, default_value = "runs/balance/linear-search.policy")]
    out: PathBuf,
    /// The gait file.
    #[arg(long, default_value = DEFAULT_GAIT)]
    gait: PathBuf,
    /// Physics engine.
    #[arg(long, value_enum, default_value = "mujoco")]
    engine: EngineKind,
    /// Episodes per grid point.
    #[arg(long, default_value_t = 4)]
    episodes: usize,
    /// Step cap per episode (470 = 30 s).
    #[arg(long, default_value_t = 470)]
    max_steps: usize,
    /// Correct the tilt towards the accelerometer with this time constant (s); without it the
    /// gyro alone is integrated, as in the thesis.
    #[arg(long)]
    tilt_time_constant_s: Option<f64>,
    /// Largest lateral push per episode (N), at a random time between 5 and 20 s; 0 for none.
    #[arg(long, default_value_t = 0.0)]
    push_n: f64,
}

fn load_gait(path: &Path) -> Result<Gait> {
    Gait::load(path, None).with_context(|| format!("loading the gait {}", path.display()))
}

fn sim_config(engine: EngineKind, physics_ms: f64) -> SimConfig {
    SimConfig { engine, step_ms: physics_ms, ..SimConfig::default() }
}

/// Runs a balance subcommand.
pub fn run(command: BalanceCommand) -> Result<()> {
    match command {
        BalanceCommand::Train(a) => train_cmd(a),
        BalanceCommand::Eval(a) => eval_cmd(a),
        BalanceCommand::Search(a) => search_cmd(a),
        BalanceCommand::Probe(a) => probe_cmd(a),
        BalanceCommand::Analyse(a) => analyse_cmd(a),
    }
}

fn analyse_cmd(a: AnalyseArgs) -> Result<()> {
    use controller::balance::analysis;
    use controller::balance::walker::Walker;
    use rayon::prelude::*;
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
    drop(plan.env(&gait, &sim, task)?);
    let (outcomes, traces): (Vec<EpisodeOutcome>, Vec<Vec<TraceRow>>) = (0..a.fit_episodes as u64)
        .into_par_iter()
        .map_init(
            // Every environment builds once the first did: same configuration.
            || plan.env(&gait, &sim, task).ok(),
            |env, k| env.as_mut().map(|env| eval::episode(env, &file.policy, &plan, k, true)),
        )
        .flatten()
        .unzip();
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
    let made_by = std::env::args().collect::<Vec<_>>().join(" ");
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
            relative_regression: relative,
            absolute_regression: absolute,
            relative_policy: relative_eval,
            absolute_policy: absolute_eval,
            figures: a.out.display().to_string(),
        })?
    );
    Ok(())
}

fn probe_cmd(a: ProbeArgs) -> Result<()> {
    use rayon::prelude::*;
    let gait = load_gait(&a.gait)?;
    let sim = sim_config(a.engine, 1.0);
    #[derive(Serialize)]
    struct Row {
        variant: &'static str,
        speed: f64,
        start_ramp_s: f64,
        feedback: f64,
        median_s: f64,
        max_s: f64,
        phases_to_30_s: usize,
    }
    let thesis = |ramp: f64| {
        let mut t = TaskConfig::thesis(StateKind::Three);
        t.feedback.start_ramp_s = ramp;
        t
    };
    let project = TaskConfig::project(StateKind::Three);
    let cases: Vec<(&'static str, TaskConfig, f64, f64)> = vec![
        ("thesis", thesis(0.0), 1.0, 0.0),
        ("thesis", thesis(0.0), 1.5, 0.0),
        ("thesis", thesis(4.0), 1.0, 0.0),
        ("thesis", thesis(4.0), 1.5, 0.0),
        ("thesis", thesis(8.0), 1.5, 0.0),
        ("project", project.clone(), 1.5, 0.0),
        ("project", project, 1.5, -0.5),
    ];
    for (variant, mut task, speed, f) in cases {
        task.speed = speed;
        task.max_steps = 470;
        let policy = if f == 0.0 {
            BalancePolicy::None
        } else {
            BalancePolicy::Linear(LinearPolicy { bias: f, ..LinearPolicy::default() })
        };
        drop(BalanceEnv::new(gait.clone(), sim.clone(), task.clone())?);
        let mut times: Vec<f64> = (0..16)
            .into_par_iter()
            .filter_map(|k| {
                let mut t = task.clone();
                t.start_phase_rad = f64::from(k) * std::f64::consts::TAU / 16.0;
                let plan = EvalPlan { push: None, gyro_noise_rad_s: 0.0, ..EvalPlan::standard(1, 0) };
                eval::evaluate(&gait, &sim, &t, &policy, &plan).ok().map(|(r, _)| r.mean_walked_s)
            })
            .collect();
        times.sort_by(f64::total_cmp);
        let row = Row {
            variant,
            speed,
            start_ramp_s: task.feedback.start_ramp_s,
            feedback: f,
            median_s: times.get(times.len() / 2).copied().unwrap_or(0.0),
            max_s: times.last().copied().unwrap_or(0.0),
            phases_to_30_s: times.iter().filter(|t| **t >= 30.0).count(),
        };
        println!("{}", serde_json::to_string(&row)?);
    }
    Ok(())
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

fn progress_bar(total: usize, message: String) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(total as u64).with_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} episodes ({elapsed}, eta {eta})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_message(message);
    bar
}

fn train_cmd(a: TrainArgs) -> Result<()> {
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
    let windows = curve::windows(&trained.history, 150);
    #[derive(Serialize)]
    struct Run<'a> {
        run: u32,
        algo: Algo,
        engine: EngineKind,
        seed: u64,
        task: &'a TaskConfig,
    }
    let file = curve::CurveFile {
        run: Run { run: a.run, algo: spec.algo, engine: a.engine, seed: a.seed, task: &spec.task },
        episodes: &trained.history,
        windows: &windows,
    };
    let curve_json = stem.with_extension("curve.json");
    std::fs::write(&curve_json, serde_json::to_string(&file)?)
        .with_context(|| format!("writing {}", curve_json.display()))?;
    let title = format!(
        "Run {} ({:?}, {:?}), seed {}: steps per episode, 150-episode windows",
        a.run, spec.algo, a.engine, a.seed
    );
    let curve_svg = stem.with_extension("curve.svg");
    std::fs::write(&curve_svg, curve::chart(&title, &windows).to_svg(900.0, 450.0))
        .with_context(|| format!("writing {}", curve_svg.display()))?;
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

#[derive(Serialize)]
struct EvalSummary<'a> {
    policy: String,
    engine: EngineKind,
    physics_ms: f64,
    speed: f64,
    #[serde(flatten)]
    report: &'a EvalReport,
}

fn eval_cmd(a: EvalArgs) -> Result<()> {
    if !(1..=100_000).contains(&a.episodes) {
        bail!("--episodes must be 1..=100000, got {}", a.episodes);
    }
    if !(a.physics_ms > 0.0 && a.physics_ms <= 8.0) {
        bail!("--physics-ms must be in (0, 8], got {}", a.physics_ms);
    }
    for (name, v) in [("--speed", a.speed), ("--start-speed", a.start_speed)] {
        if let Some(s) = v
            && !(s > 0.1 && s <= 3.0)
        {
            bail!("{name} must be in (0.1, 3], got {s}");
        }
    }
    if !(0.0..=100.0).contains(&a.push_n) {
        bail!("--push-n must be in [0, 100] N, got {}", a.push_n);
    }
    let path = a.policy.clone().unwrap_or_else(|| PathBuf::from(DEFAULT_POLICY));
    let file = PolicyFile::load(&path)?;
    let gait = load_gait(&a.gait)?;
    let mut task = file.task.clone();
    let policy = if a.no_feedback { BalancePolicy::None } else { file.policy.clone() };
    if let Some(m) = a.max_steps {
        task.max_steps = m;
    }
    if let Some(v) = a.velocity {
        if task.state == StateKind::Three {
            bail!("--velocity: the policy in {} reads no lateral velocity", path.display());
        }
        task.state = v.state();
    }
    let final_speed = a.speed.unwrap_or(task.speed);
    if let Some(s) = a.start_speed {
        task.speed = s;
    } else {
        task.speed = final_speed;
    }
    let mut sim = sim_config(a.engine, a.physics_ms);
    sim.perturbation.ground_roll_rad = a.ground_roll_deg.to_radians();
    sim.perturbation.left_hand_mass_kg = a.hand_mass_kg;
    sim.imu.gyro_bias_rad_s = [a.gyro_bias, 0.0, 0.0];
    sim.recentre_m = a.recentre_m;
    sim.validate()?;
    let mut plan = EvalPlan::standard(a.episodes, a.seed);
    plan.gyro_noise_rad_s = a.gyro_noise;
    plan.push = (a.push_n > 0.0).then_some(PushPlan { max_force_n: a.push_n, duration_s: 0.1, window_s: (5.0, 20.0) });
    plan.speed_change = a.start_speed.map(|_| (final_speed, a.switch_at_s));
    if let Some(out) = &a.figure {
        draw_episode(out, &a, &gait, &sim, &task, &policy, &plan)?;
    }
    if let Some(out) = &a.record {
        record_episode(out, &gait, &sim, &task, &policy, &plan)?;
    }
    let (report, _) = eval::evaluate(&gait, &sim, &task, &policy, &plan)?;
    let summary = EvalSummary {
        policy: if a.no_feedback { "none".into() } else { path.display().to_string() },
        engine: a.engine,
        physics_ms: a.physics_ms,
        speed: final_speed,
        report: &report,
    };
    println!("{}", serde_json::to_string(&summary)?);
    Ok(())
}

/// Episode 0 of `plan`, drawn as the thesis's Fig. 4.13 draws a gait.
fn draw_episode(
    out: &Path,
    a: &EvalArgs,
    gait: &Gait,
    sim: &SimConfig,
    task: &TaskConfig,
    policy: &BalancePolicy,
    plan: &EvalPlan,
) -> Result<()> {
    use controller::balance::walker::TICK_S;
    use sim_backend::figure::{SnapshotPlan, gait_svg};
    if a.engine != EngineKind::Rapier {
        bail!("--figure draws rapier's collision boxes; use --engine rapier");
    }
    let mut shots = SnapshotPlan::checked(a.figure_from_s, a.figure_every_s, a.figure_frames)
        .map_err(|why| anyhow::anyhow!("--figure-from-s, --figure-every-s, --figure-frames: {why}"))?;
    let mut env = plan.env(gait, sim, task)?;
    let (outcome, _) = eval::episode_watched(&mut env, policy, plan, 0, false, |env, t| shots.watch(env.sim(), t));
    let what = if a.no_feedback { "no feedback" } else { "the shipped gait and policy" };
    let title = format!(
        "PCPG walk at {:.0}% with {what}, rapier: {} after {:.1} s, {:.2} m",
        env.walker().speed() * 100.0,
        if outcome.fell { "fell" } else { "walking" },
        outcome.steps as f64 * TICK_S * f64::from(env.config().feedback.ticks_per_step),
        outcome.walked_m
    );
    std::fs::write(out, gait_svg(&shots.finish(), &title)).with_context(|| format!("writing {}", out.display()))?;
    eprintln!("wrote {}", out.display());
    Ok(())
}

/// Episode 0 of `plan`, recorded as MCAP.
fn record_episode(
    out: &Path,
    gait: &Gait,
    sim: &SimConfig,
    task: &TaskConfig,
    policy: &BalancePolicy,
    plan: &EvalPlan,
) -> Result<()> {
    let mut env = plan.env(gait, sim, task)?;
    env.record_to(sim_backend::recording::SimRecorder::create(out, 8)?);
    let (outcome, _) = eval::episode(&mut env, policy, plan, 0, false);
    let frames = env.finish_recording()?;
    eprintln!(
        "recorded episode 0 ({} agent steps, {}) into {}: {frames} frames",
        outcome.steps,
        if outcome.fell { "fell" } else { "did not fall" },
        out.display()
    );
    Ok(())
}

fn search_cmd(a: SearchArgs) -> Result<()> {
    use rayon::prelude::*;
    let gait = load_gait(&a.gait)?;
    let mut task = TaskConfig::project(StateKind::Three);
    task.max_steps = a.max_steps;
    task.tilt_time_constant_s = a.tilt_time_constant_s;
    if let Err(why) = task.tilt_filter().validate() {
        bail!("--tilt-time-constant-s: {why}");
    }
    let sim = sim_config(a.engine, 1.0);
    if !(0.0..=100.0).contains(&a.push_n) {
        bail!("--push-n must be in [0, 100] N, got {}", a.push_n);
    }
    let push = (a.push_n > 0.0).then_some(PushPlan { max_force_n: a.push_n, duration_s: 0.1, window_s: (5.0, 20.0) });
    let mut grid = Vec::new();
    for bias in [-0.6, -0.5, -0.4, -0.3, 0.0] {
        for tilt in [-2.0, 0.0, 1.0, 2.0, 3.0] {
            for tilt_rate in [-0.15, 0.0, 0.15, 0.3] {
                grid.push(LinearPolicy { bias, tilt, tilt_rate, ..LinearPolicy::default() });
            }
        }
    }
    let bar = progress_bar(grid.len(), "linear search".into());
    drop(BalanceEnv::new(gait.clone(), sim.clone(), task.clone())?);
    let mut scored: Vec<(f64, LinearPolicy)> = grid
        .par_iter()
        .map(|l| {
            let plan = EvalPlan { push, ..EvalPlan::standard(a.episodes, 1000) };
            let mean = eval::evaluate(&gait, &sim, &task, &BalancePolicy::Linear(l.clone()), &plan)
                .map(|(r, _)| r.mean_steps)
                .unwrap_or(0.0);
            bar.inc(1);
            (mean, l.clone())
        })
        .collect();
    bar.finish_and_clear();
    scored.sort_by(|x, y| y.0.total_cmp(&x.0));
    let (best_steps, best) = scored[0].clone();
    let fell_within_3s = scored.iter().filter(|(s, _)| *s * 0.064 < 3.0).count();
    if let Some(dir) = a.out.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    task.max_steps = 2500;
    let mut made_by = format!(
        "controller balance search --engine {:?} --episodes {} --max-steps {}",
        a.engine, a.episodes, a.max_steps
    )
    .to_lowercase();
    if let Some(t) = a.tilt_time_constant_s {
        made_by += &format!(" --tilt-time-constant-s {t}");
    }
    if a.push_n > 0.0 {
        made_by += &format!(" --push-n {}", a.push_n);
    }
    PolicyFile { task, policy: BalancePolicy::Linear(best.clone()), made_by }.save(&a.out)?;
    #[derive(Serialize)]
    struct SearchSummary {
        grid_points: usize,
        best: LinearPolicy,
        best_mean_steps: f64,
        points_falling_within_3_s: usize,
        top: Vec<(f64, LinearPolicy)>,
        policy: String,
    }
    println!(
        "{}",
        serde_json::to_string(&SearchSummary {
            grid_points: scored.len(),
            best,
            best_mean_steps: best_steps,
            points_falling_within_3_s: fell_within_3s,
            top: scored.into_iter().take(8).collect(),
            policy: a.out.display().to_string(),
        })?
    );
    Ok(())
}
