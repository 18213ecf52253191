//! `robot-server`: the HOAP-2 robot server daemon and its benchmarks.
//!
//! `robot-server` (or `robot-server run`) starts the server; `bench-loop`, `bench-rtt` and
//! `bench-tilt` measure it and print one JSON object as their last line.

use std::net::SocketAddr;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use robot_server::config::{BackendChoice, Config};
use robot_server::{Server, bench, systemd};
use tracing_subscriber::EnvFilter;

#[derive(Parser)]
#[command(name = "robot-server", version, about = "HOAP-2 robot server: 1 ms real-time loop and TCP relay")]
#[command(args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    run: RunArgs,
}

#[derive(Args, Clone, Default)]
struct RunArgs {
    /// Configuration file (default: the built-in config/robot-server.toml).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Record frames, commands and statuses to this MCAP file (overrides `[record] path`).
    #[arg(long, value_name = "FILE.mcap")]
    record: Option<PathBuf>,
    /// Serve the live Foxglove view on this address (overrides `[foxglove] listen`); open
    /// Foxglove's "Open connection" with ws://ADDR.
    #[arg(long, value_name = "ADDR")]
    foxglove: Option<SocketAddr>,
    /// Listen address, overriding `server.listen`.
    #[arg(long, value_name = "ADDR")]
    listen: Option<SocketAddr>,
    /// Backend, overriding `backend.kind`.
    #[arg(long, value_enum)]
    backend: Option<BackendChoice>,
    /// Physics engine of the simulated robot, overriding `sim.engine` (MuJoCo needs a build
    /// with `--features mujoco`).
    #[arg(long, value_enum)]
    engine: Option<sim_backend::engine::EngineKind>,
}

#[derive(Subcommand)]
enum Command {
    /// Run the server (the default).
    Run(RunArgs),
    /// Check a configuration file and print it as understood.
    CheckConfig {
        /// The file.
        file: PathBuf,
    },
    /// Run the loop alone and report its wake-up lateness and compute time.
    BenchLoop {
        /// The robot behind the loop.
        #[arg(long, value_enum, default_value = "mock")]
        backend: BackendChoice,
        /// Duration (s).
        #[arg(long, default_value_t = 10.0)]
        seconds: f64,
        /// SCHED_FIFO priority (0: normal scheduling).
        #[arg(long, default_value_t = 80)]
        priority: u8,
        /// Pin the loop to this CPU.
        #[arg(long)]
        cpu: Option<u16>,
        /// Hold /dev/cpu_dma_latency at this many µs while the loop runs, as the server does by
        /// default (and cyclictest); `--no-latency-request` leaves the idle states alone.
        #[arg(long, default_value_t = 0)]
        cpu_dma_latency_us: u32,
        /// Do not request a CPU wake-up latency.
        #[arg(long)]
        no_latency_request: bool,
    },
    /// Measure the command-to-applied round trip over loopback with the mock backend.
    BenchRtt {
        /// Duration (s).
        #[arg(long, default_value_t = 10.0)]
        seconds: f64,
        /// SCHED_FIFO priority (0: normal scheduling).
        #[arg(long, default_value_t = 80)]
        priority: u8,
        /// SCHED_FIFO priority of the relay threads, below --priority (0: normal scheduling).
        #[arg(long, default_value_t = 0)]
        relay_priority: u8,
    },
    /// Measure the tilt estimators' drift on the mock's biased, noisy gyro.
    BenchTilt {
        /// Robot time (minutes).
        #[arg(long, default_value_t = 10.0)]
        minutes: f64,
    },
}

fn check_duration(name: &str, value: f64, max: f64) -> Result<()> {
    if !(value.is_finite() && value > 0.0 && value <= max) {
        bail!("--{name} must be a number in (0, {max}], got {value}");
    }
    Ok(())
}

fn check_priority(priority: u8) -> Result<()> {
    if priority > 99 {
        bail!("--priority must be 0..=99 (0: normal scheduling), got {priority}");
    }
    Ok(())
}

fn print_json<T: serde::Serialize>(value: &T) -> Result<()> {
    println!("{}", serde_json::to_string(value)?);
    Ok(())
}

fn runtime(relay_priority: u8) -> Result<tokio::runtime::Runtime> {
    robot_server::server::relay_runtime(relay_priority).context("cannot start the tokio runtime")
}

fn load_config(args: &RunArgs) -> Result<Config> {
    let mut config = match &args.config {
        Some(path) => Config::load(path)?,
        None => Config::default_config()?,
    };
    if let Some(path) = args.record.clone() {
        let rotate_mib = config.record.as_ref().map_or(512, |r| r.rotate_mib);
        config.record = Some(robot_server::record::RecordConfig { path, rotate_mib });
    }
    if let Some(listen) = args.foxglove {
        config.foxglove = Some(robot_server::live::LiveConfig { listen });
    }
    if let Some(listen) = args.listen {
        config.server.listen = listen;
    }
    if let Some(backend) = args.backend {
        config.backend.kind = backend;
    }
    if let Some(engine) = args.engine {
        config.sim.engine = engine;
    }
    config.validate()?;
    Ok(config)
}

async fn shutdown_signal() -> Result<()> {
    use tokio::signal::unix::{SignalKind, signal};
    let mut term = signal(SignalKind::terminate()).context("cannot watch SIGTERM")?;
    tokio::select! {
        r = tokio::signal::ctrl_c() => r.context("cannot watch SIGINT")?,
        _ = term.recv() => {}
    }
    Ok(())
}

fn run(args: RunArgs) -> Result<()> {
    let config = load_config(&args)?;
    if !config.server.listen.ip().is_loopback() && config.server.token.is_none() {
        tracing::warn!(
            "listening on {} without a token: anyone who can reach this port can command the robot",
            config.server.listen
        );
    }
    runtime(config.rt.relay_priority)?.block_on(async {
        let server = Server::start(config.clone()).await.context("cannot start the robot server")?;
        for refusal in &server.rt_grant().refusals {
            tracing::warn!("{refusal}");
        }
        let rt = server.rt_grant().status;
        let summary = format!(
            "listening on {}, backend {:?}, period {} µs, SCHED_FIFO {}, memory {}",
            server.local_addr(),
            config.backend.kind,
            config.rt.period_us,
            rt.fifo_priority.map_or("refused".to_owned(), |p| p.to_string()),
            if rt.memory_locked { "locked" } else { "not locked" },
        );
        tracing::info!("{summary}");
        systemd::notify_ready(&summary);
        let watchdog = systemd::spawn_watchdog(server.shared().clone());
        shutdown_signal().await?;
        tracing::info!("stopping");
        systemd::notify_stopping();
        if let Some(w) = watchdog {
            w.abort();
        }
        server.shutdown().await;
        Ok(())
    })
}

fn main() -> Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info")))
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    match cli.command.unwrap_or(Command::Run(cli.run)) {
        Command::Run(args) => run(args),
        Command::CheckConfig { file } => {
            let config = Config::load(&file)?;
            println!("{config:#?}");
            Ok(())
        }
        Command::BenchLoop { backend, seconds, priority, cpu, cpu_dma_latency_us, no_latency_request } => {
            check_duration("seconds", seconds, 3600.0)?;
            check_priority(priority)?;
            let cpu_dma_latency_us = (!no_latency_request).then_some(cpu_dma_latency_us);
            let (report, refusals) = bench::loop_timing::run(bench::loop_timing::LoopBench {
                seconds,
                cpu_dma_latency_us,
                priority,
                cpu,
                backend,
            })?;
            for r in refusals {
                tracing::warn!("{r}");
            }
            print_json(&report)
        }
        Command::BenchRtt { seconds, priority, relay_priority } => {
            check_duration("seconds", seconds, 3600.0)?;
            check_priority(priority)?;
            if relay_priority > 0 && relay_priority >= priority {
                bail!("--relay-priority must be below --priority");
            }
            let report = runtime(relay_priority)?.block_on(bench::rtt::run(seconds, priority, relay_priority))?;
            print_json(&report)
        }
        Command::BenchTilt { minutes } => {
            check_duration("minutes", minutes, 600.0)?;
            let report = bench::tilt_drift::run(minutes, &bench::tilt_drift::DriftSetup::default());
            print_json(&report)
        }
    }
}
