//! `bench-rtt`: a controller on loopback sends a command and times the first sensor frame that
//! shows it applied (`last_command_seq` reaching the command's sequence number).

use std::time::{Duration, Instant};

use proto::client::{Client, ClientError};
use proto::msg::{ClientMsg, Hello, JointCommand, Role, ServerMsg, ServerState};
use proto::{Joint, JointAngles};
use rand::{RngExt, SeedableRng};
use serde::Serialize;

use crate::config::{BackendChoice, Config};
use crate::server::{Server, StartError};

/// Round-trip times.
#[derive(Clone, Debug, Serialize)]
pub struct RttReport {
    /// Round trips measured.
    pub samples: usize,
    /// Median (µs).
    pub p50_us: f64,
    /// 99th percentile (µs).
    pub p99_us: f64,
    /// Worst (µs).
    pub max_us: f64,
    /// Loop period (µs), for comparison.
    pub period_us: u32,
    /// SCHED_FIFO priority granted to the loop.
    pub fifo_priority: Option<u8>,
}

/// Why the benchmark failed.
#[derive(Debug, thiserror::Error)]
pub enum RttError {
    /// The built-in configuration is broken.
    #[error(transparent)]
    Config(#[from] crate::config::ConfigError),
    /// The server did not start.
    #[error(transparent)]
    Start(#[from] StartError),
    /// The client failed.
    #[error(transparent)]
    Client(#[from] ClientError),
    /// The client thread panicked.
    #[error("the benchmark's client thread failed")]
    ClientThread,
    /// The server did not reach the armed state.
    #[error("the server did not arm within 5 s")]
    NotArmed,
}

async fn wait_for_state(client: &mut Client, want: ServerState) -> Result<(), RttError> {
    let deadline = Instant::now() + Duration::from_secs(5);
    while Instant::now() < deadline {
        if let ServerMsg::Frame(f) = client.recv().await?
            && f.state == want
        {
            return Ok(());
        }
    }
    Err(RttError::NotArmed)
}

/// Runs the server with the mock backend and measures for `seconds`.
///
/// The client runs on its own thread and runtime and pauses with a precise blocking sleep of
/// a random 0–3 ms between commands, so that commands land at every phase of the loop's period
/// (tokio's millisecond timer would lock them to one phase).
pub async fn run(seconds: f64, priority: u8, relay_priority: u8) -> Result<RttReport, RttError> {
    let mut config = Config::default_config()?;
    config.rt.relay_priority = relay_priority;
    config.server.listen = ([127, 0, 0, 1], 0).into();
    config.backend.kind = BackendChoice::Mock;
    config.rt.priority = priority;
    config.rt.calibration_ms = 100;
    config.validate()?;
    let server = Server::start(config.clone()).await?;
    let addr = server.local_addr();
    let client = std::thread::spawn(move || -> Result<Vec<f64>, RttError> {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .map_err(|e| RttError::Client(ClientError::Connect(e)))?;
        rt.block_on(measure(addr, seconds))
    });
    let result = tokio::task::spawn_blocking(move || client.join())
        .await
        .map_err(|_| RttError::ClientThread)?
        .map_err(|_| RttError::ClientThread)?;
    let fifo_priority = server.rt_grant().status.fifo_priority;
    server.shutdown().await;
    let mut rtts_us = result?;
    rtts_us.sort_by(f64::total_cmp);
    Ok(RttReport {
        samples: rtts_us.len(),
        p50_us: super::quantile(&rtts_us, 0.5),
        p99_us: super::quantile(&rtts_us, 0.99),
        max_us: rtts_us.last().copied().unwrap_or(0.0),
        period_us: config.rt.period_us,
        fifo_priority,
    })
}

async fn measure(addr: std::net::SocketAddr, seconds: f64) -> Result<Vec<f64>, RttError> {
    let mut client = Client::connect(addr, Hello::new(Role::Controller, None)).await?;
    wait_for_state(&mut client, ServerState::Disarmed).await?;
    client.send(&ClientMsg::Arm).await?;
    wait_for_state(&mut client, ServerState::Armed).await?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut rtts_us = Vec::new();
    let end = Instant::now() + Duration::from_secs_f64(seconds);
    let mut seq = 0;
    while Instant::now() < end {
        seq += 1;
        let mut target = JointAngles::splat(0.0);
        target[Joint::LlegJoint4] = if seq % 2 == 0 { 0.2 } else { 0.1 };
        let sent = Instant::now();
        client.send(&ClientMsg::Command(JointCommand { seq, horizon_us: 0, target_rad: target })).await?;
        loop {
            if let ServerMsg::Frame(f) = client.recv().await?
                && f.last_command_seq >= seq
            {
                rtts_us.push(sent.elapsed().as_secs_f64() * 1e6);
                break;
            }
        }
        // Blocking on purpose: this thread runs only the client.
        std::thread::sleep(Duration::from_micros(rng.random_range(0..3000)));
    }
    Ok(rtts_us)
}
