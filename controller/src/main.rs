//! `controller`: drives the HOAP-2 (simulated or real) through a robot-server.
//!
//! `controller play <motion> --speed 1.5 --server ADDR` streams a vendor motion at 8 ms and
//! prints, as its last line, one JSON object with the steps walked, the distance and any fall.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use proto::motion::Motion;
use tracing_subscriber::EnvFilter;

#[derive(Parser)]
#[command(name = "controller", version, about = "HOAP-2 gait controller")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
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

fn main() -> Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info")))
        .with_writer(std::io::stderr)
        .init();
    match Cli::parse().command {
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
