//! `controller`: drives the HOAP-2 (simulated or real) through a robot-server.
//!
//! `controller play <motion> --speed 1.5 --server ADDR` streams a vendor motion at 8 ms and
//! prints, as its last line, one JSON object with the steps walked, the distance and any fall.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use proto::motion::Motion;
use tracing_subscriber::EnvFilter;

mod cmd;

#[derive(Parser)]
#[command(name = "controller", version, about = "HOAP-2 gait controller")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Reinforcement learning on benchmarks.
    Rl {
        #[command(subcommand)]
        command: RlCommand,
    },
    /// Learnt lateral balance: train, evaluate and search balance policies.
    Balance {
        #[command(subcommand)]
        command: cmd::balance::BalanceCommand,
    },
    /// Programmable Central Pattern Generators.
    Pcpg {
        #[command(subcommand)]
        command: PcpgCommand,
    },
    /// Walk the PCPG gait with its balance policy on a robot-server, in real time.
    Walk {
        /// The gait file.
        #[arg(long, default_value = cmd::balance::DEFAULT_GAIT)]
        gait: PathBuf,
        /// The balance policy file.
        #[arg(long, default_value = cmd::balance::DEFAULT_POLICY)]
        policy: PathBuf,
        /// The robot-server's address.
        #[arg(long, default_value = "127.0.0.1:7200")]
        server: String,
        /// Walking speed (a factor of the recorded speed; default: the policy's, 1.5).
        #[arg(long)]
        speed: Option<f64>,
        /// Stop after this many seconds of walking (the thesis's episode cap is 160 s).
        #[arg(long, default_value_t = 160.0)]
        seconds: f64,
        /// Shared token, if the server requires one (or set ROBOT_SERVER_TOKEN).
        #[arg(long, env = "ROBOT_SERVER_TOKEN")]
        token: Option<String>,
        /// Push the (simulated) robot once, as `balance eval` does: up to 5 N sideways for
        /// 0.1 s, 5 to 20 s into the walk, drawn from this seed.
        #[arg(long)]
        push_seed: Option<u64>,
        /// What times the 8 ms ticks: the controller's own timer, or every 8th server frame.
        #[arg(long, value_enum, default_value_t = controller::walk::CadenceClock::Timer)]
        clock: controller::walk::CadenceClock,
    },
    /// Play a vendor motion file on a robot-server, open loop.
    Play {
        /// The motion file (vendor format, e.g. config/hoap2/walk.csv).
        motion: PathBuf,
        /// Speed factor: 1.0 plays the recording as is, 1.5 as in the thesis.
        #[arg(long, default_value_t = 1.0)]
        speed: f64,
        /// The robot-server's address.
        #[arg(long, default_value = "127.0.0.1:7200")]
        server: String,
        /// Shared token, if the server requires one (or set ROBOT_SERVER_TOKEN).
        #[arg(long, env = "ROBOT_SERVER_TOKEN")]
        token: Option<String>,
        /// Stop after this many seconds.
        #[arg(long)]
        seconds: Option<f64>,
    },
}

#[derive(Subcommand)]
enum RlCommand {
    /// Train on a benchmark, evaluate the greedy policy over 100 episodes, write curve and agent.
    BenchEnv {
        /// The benchmark.
        #[arg(value_enum)]
        env: controller::rl::envs::EnvName,
        /// The algorithm.
        #[arg(long, value_enum, default_value = "sarsa")]
        algo: controller::rl::bench::Algo,
        /// Seed of everything random.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Training episodes.
        #[arg(long, default_value_t = 500)]
        episodes: usize,
        /// Where the curve, its plot and the agent go.
        #[arg(long, default_value = "runs/rl")]
        out_dir: PathBuf,
    },
}

fn rl_bench_env(
    env: controller::rl::envs::EnvName,
    algo: controller::rl::bench::Algo,
    seed: u64,
    episodes: usize,
    out_dir: PathBuf,
) -> Result<()> {
    use controller::rl::bench::{Outputs, run};
    if !(1..=1_000_000).contains(&episodes) {
        bail!("--episodes must be 1..=1000000, got {episodes}");
    }
    std::fs::create_dir_all(&out_dir).with_context(|| format!("creating {}", out_dir.display()))?;
    let name = env.make().name();
    let outputs = Outputs::in_dir(&out_dir, name, algo, seed);
    let bar = indicatif::ProgressBar::new(episodes as u64).with_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} episodes ({elapsed})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_message(format!("{name} {algo:?}"));
    let report = run(env, algo, seed, episodes, Some(&outputs), |done, _| bar.set_position(done as u64))?;
    bar.finish_and_clear();
    eprintln!(
        "wrote {}, {} and {}",
        outputs.curve_json.display(),
        outputs.curve_svg.display(),
        outputs.agent.display()
    );
    println!("{}", serde_json::to_string(&report)?);
    Ok(())
}

#[derive(Subcommand)]
enum PcpgCommand {
    /// Learn the vendor walk with the HOAP-2 PCPG network, run it free, and report the error.
    Learn {
        /// The vendor motion file.
        #[arg(long, default_value = "config/hoap2/walk.csv")]
        motion: PathBuf,
        /// Speed factor of the teaching signal.
        #[arg(long, default_value_t = 1.0)]
        speed: f64,
        /// Where to write the learnt network (JSON); the plots go beside it.
        #[arg(long)]
        out: PathBuf,
        /// Learning time (s).
        #[arg(long, default_value_t = 250.0)]
        learn_s: f64,
        /// Free-running time after learning (s).
        #[arg(long, default_value_t = 100.0)]
        free_s: f64,
        /// Recipe: the thesis's, or this project's improvements.
        #[arg(long, value_enum, default_value = "improved")]
        variant: controller::pcpg::learn::Variant,
        /// Oscillators per joint.
        #[arg(long, default_value_t = 5)]
        oscillators: usize,
    },
}

fn pcpg_learn(
    motion: PathBuf,
    speed: f64,
    out: PathBuf,
    learn_s: f64,
    free_s: f64,
    variant: controller::pcpg::learn::Variant,
    oscillators: usize,
) -> Result<()> {
    use controller::pcpg::gait::{TeachOptions, TeachingSignal};
    use controller::pcpg::learn::{LearnPlan, learn};
    use controller::pcpg::plots;
    if !(speed > 0.1 && speed <= 4.0) {
        bail!("--speed must be in (0.1, 4], got {speed}");
    }
    let seconds = 0.0..=100_000.0;
    if !(learn_s > 0.0 && seconds.contains(&learn_s) && seconds.contains(&free_s)) {
        bail!("--learn-s must be in (0, 100000] and --free-s in [0, 100000]");
    }
    if !(1..=20).contains(&oscillators) {
        bail!("--oscillators must be 1..=20, got {oscillators}");
    }
    let motion = Motion::load(&motion)?;
    let teach = TeachingSignal::from_motion(&motion, &variant.teach_options(), speed);
    let raw = TeachingSignal::from_motion(&motion, &TeachOptions::RAW, speed);
    let plan = LearnPlan {
        params: variant.params(learn_s),
        oscillators,
        omega0: 2.5 * speed,
        learn_s,
        free_s,
        learn_dt_s: 0.001,
        free_dt_s: 0.008,
        fast_s: if free_s > 0.0 { 50.0_f64.min(free_s) } else { 0.0 },
        trace_dt_s: 0.05,
    };
    let total = learn_s + free_s + plan.fast_s;
    let bar = indicatif::ProgressBar::new(total.ceil() as u64).with_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} s simulated ({elapsed})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_message("learning");
    let (gait, report, traces) = learn(&teach, Some(&raw), &plan, |done, _| {
        bar.set_position(done as u64);
        if done > learn_s {
            bar.set_message("running free");
        }
    })?;
    bar.finish_and_clear();
    gait.save(&out)?;
    let stem = out.with_extension("");
    let title = format!("PCPG error, {variant:?} recipe, {oscillators} oscillators per joint, speed {speed}");
    let error_svg = stem.with_extension("error.svg");
    let phase_svg = stem.with_extension("phases.svg");
    std::fs::write(&error_svg, plots::error_chart(&traces, learn_s, &title).to_svg(1100.0, 500.0))
        .with_context(|| format!("writing {}", error_svg.display()))?;
    std::fs::write(&phase_svg, plots::phase_chart(&traces, learn_s).to_svg(1100.0, 400.0))
        .with_context(|| format!("writing {}", phase_svg.display()))?;
    eprintln!("wrote {}, {} and {}", out.display(), error_svg.display(), phase_svg.display());
    /// The summary line: what was learnt, then the report.
    #[derive(serde::Serialize)]
    struct Summary<'a> {
        variant: controller::pcpg::learn::Variant,
        speed: f64,
        #[serde(flatten)]
        report: &'a controller::pcpg::learn::LearnReport,
    }
    println!("{}", serde_json::to_string(&Summary { variant, speed, report: &report })?);
    Ok(())
}

#[allow(clippy::too_many_arguments)] // The walk's command-line options, one by one.
fn walk_cmd(
    gait: PathBuf,
    policy: PathBuf,
    server: String,
    speed: Option<f64>,
    seconds: f64,
    token: Option<String>,
    push_seed: Option<u64>,
    clock: controller::walk::CadenceClock,
) -> Result<()> {
    use controller::balance::eval::EvalPlan;
    use controller::balance::policy::PolicyFile;
    use controller::pcpg::gait::Gait;
    use controller::walk::{WalkPlan, walk_remote};
    if !(seconds > 0.0 && seconds <= 86_400.0) {
        bail!("--seconds must be in (0, 86400], got {seconds}");
    }
    // Both files are checked before anything connects.
    let policy = PolicyFile::load(&policy)?;
    let gait = Gait::load(&gait, None).with_context(|| format!("loading the gait {}", gait.display()))?;
    let speed = speed.unwrap_or(policy.task.speed);
    if !(speed > 0.1 && speed <= 3.0) {
        bail!("--speed must be in (0.1, 3], got {speed}");
    }
    let push = push_seed.and_then(|seed| {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        EvalPlan::standard(1, seed).push.map(|p| p.draw(&mut rng))
    });
    let plan = WalkPlan { speed, seconds, push, clock };
    let rt = tokio::runtime::Builder::new_multi_thread().enable_all().build().context("cannot start tokio")?;
    let mut last_report = 0;
    let report = rt
        .block_on(walk_remote(
            &server,
            token,
            gait,
            &policy,
            &plan,
            async {
                let _ = tokio::signal::ctrl_c().await;
            },
            |r| {
                let second = r.walked_s as u64;
                if second >= last_report + 5 {
                    last_report = second;
                    eprintln!(
                        "walking: {:.0} s, {} agent steps, {} m, {} late commands",
                        r.walked_s,
                        r.agent_steps,
                        r.walked_m.map_or("?".into(), |m| format!("{m:.2}")),
                        r.late_commands
                    );
                }
            },
        ))
        .with_context(|| format!("walking on {server}"))?;
    println!("{}", serde_json::to_string(&report)?);
    Ok(())
}

fn main() -> Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info")))
        .with_writer(std::io::stderr)
        .init();
    match Cli::parse().command {
        Command::Rl { command: RlCommand::BenchEnv { env, algo, seed, episodes, out_dir } } => {
            rl_bench_env(env, algo, seed, episodes, out_dir)
        }
        Command::Pcpg { command: PcpgCommand::Learn { motion, speed, out, learn_s, free_s, variant, oscillators } } => {
            pcpg_learn(motion, speed, out, learn_s, free_s, variant, oscillators)
        }
        Command::Balance { command } => cmd::balance::run(command),
        Command::Walk { gait, policy, server, speed, seconds, token, push_seed, clock } => {
            walk_cmd(gait, policy, server, speed, seconds, token, push_seed, clock)
        }
        Command::Play { motion, speed, server, token, seconds } => {
            if !(speed > 0.1 && speed <= 4.0) {
                bail!("--speed must be in (0.1, 4], got {speed}");
            }
            if let Some(s) = seconds
                && !(s > 0.0 && s.is_finite())
            {
                bail!("--seconds must be a positive number, got {s}");
            }
            let motion = Motion::load(&motion)?;
            let rt = tokio::runtime::Builder::new_multi_thread().enable_all().build().context("cannot start tokio")?;
            let report = rt
                .block_on(controller::play::play_remote(&server, token, &motion, speed, seconds))
                .with_context(|| format!("playing the motion on {server}"))?;
            println!("{}", serde_json::to_string(&report)?);
            Ok(())
        }
    }
}
