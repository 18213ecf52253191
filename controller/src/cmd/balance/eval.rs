//! `controller balance eval`: a policy evaluated greedily, and episode 0 drawn or recorded.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use controller::balance::env::{PushPlan, StateKind, TaskConfig};
use controller::balance::eval::{self, EvalPlan, EvalReport};
use controller::balance::policy::{BalancePolicy, PolicyFile};
use controller::pcpg::gait::Gait;
use serde::Serialize;
use sim_backend::SimConfig;
use sim_backend::engine::EngineKind;

use super::{DEFAULT_GAIT, DEFAULT_POLICY, load_gait, sim_config};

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

#[derive(Serialize)]
struct EvalSummary<'a> {
    policy: String,
    engine: EngineKind,
    physics_ms: f64,
    speed: f64,
    #[serde(flatten)]
    report: &'a EvalReport,
}

pub fn run(a: EvalArgs) -> Result<()> {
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
