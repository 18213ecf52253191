//! Helpers for the loopback tests: a server on an ephemeral port, and clients.

#![allow(dead_code)] // Each test binary uses a different subset.

use std::time::{Duration, Instant};

use proto::client::Client;
use proto::msg::{ClientMsg, Hello, JointCommand, Role, SensorFrame, ServerMsg};
use proto::{Joint, JointAngles};
use robot_server::Server;
use robot_server::config::{BackendChoice, Config};

/// The default configuration on 127.0.0.1:0 with the mock backend, normal scheduling and a
/// short calibration.
pub fn test_config() -> Config {
    let mut c = Config::default_config().expect("built-in config");
    c.server.listen = ([127, 0, 0, 1], 0).into();
    c.backend.kind = BackendChoice::Mock;
    c.rt.priority = 0;
    c.rt.relay_priority = 0;
    c.rt.lock_memory = false;
    c.rt.cpu_dma_latency_us = None;
    c.rt.calibration_ms = 50;
    c.mock.servo_time_constant_ms = 0.0;
    c
}

pub async fn start(config: Config) -> Server {
    Server::start(config).await.expect("server starts")
}

pub async fn controller(server: &Server) -> Client {
    Client::connect(server.local_addr(), Hello::new(Role::Controller, None)).await.expect("controller accepted")
}

/// A controller, once the previous one's place is free (its release follows its close).
pub async fn next_controller(server: &Server) -> Client {
    for _ in 0..200 {
        match Client::connect(server.local_addr(), Hello::new(Role::Controller, None)).await {
            Ok(c) => return c,
            Err(proto::client::ClientError::Rejected {
                reason: proto::msg::RejectReason::ControllerPresent, ..
            }) => tokio::time::sleep(Duration::from_millis(5)).await,
            Err(e) => panic!("controller refused: {e}"),
        }
    }
    panic!("the previous controller's place was not freed within a second");
}

pub async fn observer(server: &Server) -> Client {
    Client::connect(server.local_addr(), Hello::new(Role::Observer, None)).await.expect("observer accepted")
}

/// The next sensor frame, skipping other messages.
pub async fn next_frame(c: &mut Client) -> SensorFrame {
    loop {
        if let ServerMsg::Frame(f) = c.recv().await.expect("connection open") {
            return f;
        }
    }
}

/// Loop periods from frame `a` to frame `b`. Each cycle publishes one frame, but a cycle after an
/// overrun stands for several periods (and its interpolation makes as many steps), so the count is
/// the frames' sequence numbers plus the periods skipped between them.
pub fn periods_between(a: &SensorFrame, b: &SensorFrame) -> u64 {
    (b.seq - a.seq) + (b.health.overruns - a.health.overruns)
}

/// Reads until a message satisfies `pred`; panics after `timeout`.
pub async fn wait_for<T>(c: &mut Client, timeout: Duration, mut pred: impl FnMut(&ServerMsg) -> Option<T>) -> T {
    let deadline = Instant::now() + timeout;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        let msg =
            tokio::time::timeout(left, c.recv()).await.expect("condition not met in time").expect("connection open");
        if let Some(t) = pred(&msg) {
            return t;
        }
    }
}

/// Waits for a frame satisfying `pred` and returns it.
pub async fn wait_frame(c: &mut Client, timeout: Duration, mut pred: impl FnMut(&SensorFrame) -> bool) -> SensorFrame {
    wait_for(c, timeout, |m| match m {
        ServerMsg::Frame(f) if pred(f) => Some(*f),
        _ => None,
    })
    .await
}

/// A command with every joint at 0 except the left knee.
pub fn knee_command(seq: u64, knee_rad: f64, horizon_us: u32) -> ClientMsg {
    let mut target_rad = JointAngles::splat(0.0);
    target_rad[Joint::LlegJoint4] = knee_rad;
    ClientMsg::Command(JointCommand { seq, horizon_us, target_rad })
}

/// Connects a controller, waits for calibration to end, and arms.
pub async fn armed_controller(server: &Server) -> Client {
    use proto::msg::ServerState;
    let mut c = next_controller(server).await;
    wait_frame(&mut c, Duration::from_secs(5), |f| f.state != ServerState::Calibrating).await;
    c.send(&ClientMsg::Arm).await.expect("send arm");
    wait_frame(&mut c, Duration::from_secs(5), |f| f.state == ServerState::Armed).await;
    c
}
