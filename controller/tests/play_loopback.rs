//! `controller play` and `controller walk` against the real `robot-server` binary with the
//! simulated HOAP-2, over loopback: three seconds of the vendor walk at 100%, and the balanced
//! walk at 150% for 10 s (with either shipped policy) where the open-loop playback falls within
//! 3 s.

use std::net::TcpListener;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use proto::motion::Motion;

/// Builds the workspace's binaries and returns the path of `robot-server`. All targets, as the
/// test command's `cargo build --workspace --all-targets` and `cargo test --workspace` build
/// them: with `--bins` alone the dependencies' features differ (no dev-dependencies to unify
/// with), and a fresh clone rebuilt half the workspace here, two minutes on two cores.
fn robot_server_binary() -> PathBuf {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut cargo = Command::new(env!("CARGO"));
    cargo.args(["build", "-q", "--workspace", "--all-targets"]).current_dir(&root);
    // Run it as a plain `cargo build` would be run: without the variables cargo sets for this
    // test, which build scripts may watch and which would then rebuild the world.
    for (key, _) in std::env::vars_os() {
        let k = key.to_string_lossy();
        if k.starts_with("CARGO_PKG")
            || k.starts_with("CARGO_MANIFEST")
            || k.starts_with("CARGO_CRATE")
            || k == "OUT_DIR"
        {
            cargo.env_remove(&key);
        }
    }
    let status = cargo.status().expect("cargo runs");
    assert!(status.success(), "robot-server builds");
    let target = std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| root.join("target"));
    target.join("debug").join("robot-server")
}

struct Server(Child);

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0").and_then(|l| l.local_addr()).map(|a| a.port()).expect("a free port")
}

/// Starts `robot-server` with the simulated robot on a free loopback port; returns it and the
/// address once it listens.
async fn start_server() -> (Server, String) {
    start_server_with("sim").await
}

/// [`start_server`] with the backend `backend`.
async fn start_server_with(backend: &str) -> (Server, String) {
    let port = free_port();
    let addr = format!("127.0.0.1:{port}");
    let server = Server(
        Command::new(robot_server_binary())
            .args(["--backend", backend, "--listen", &addr])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("robot-server starts"),
    );
    // Wait for it to listen (it settles the simulated robot first).
    let deadline = Instant::now() + Duration::from_secs(30);
    while std::net::TcpStream::connect(&addr).is_err() {
        assert!(Instant::now() < deadline, "robot-server did not start listening");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    (server, addr)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_balanced_walks_stand_ten_seconds_at_150_percent_where_playback_falls_within_three() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let (_server, addr) = start_server().await;
    let gait = controller::pcpg::gait::Gait::load(&root.join("config/hoap2/gait.json"), None).expect("gait");
    let policy =
        controller::balance::policy::PolicyFile::load(&root.join("config/hoap2/balance-policy.bin")).expect("policy");
    let plan = controller::walk::WalkPlan { speed: 1.5, seconds: 10.0, push: None, clock: Default::default() };
    let report = controller::walk::walk_remote(&addr, None, gait, &policy, &plan, std::future::pending(), |_| {})
        .await
        .expect("the walk runs");
    assert!(!report.fell && report.walked_s >= 10.0, "{report:?}");
    assert!(report.walked_m.is_some_and(|m| m > 0.2), "{report:?}");
    // On a loaded 2-core machine (tests run in parallel) a command may miss its 8 ms slot now and
    // then; the server's watchdog (50 ms) never fires, or the walk would have failed.
    assert!(report.late_commands * 100 <= report.commands, "{report:?}");
    // The linear fit of a learnt policy, on the lateral velocity the controller estimates from
    // the frames.
    let gait = controller::pcpg::gait::Gait::load(&root.join("config/hoap2/gait.json"), None).expect("gait");
    let fit = controller::balance::policy::PolicyFile::load(&root.join("config/hoap2/balance-policy-fit.bin"))
        .expect("policy");
    let report = controller::walk::walk_remote(&addr, None, gait, &fit, &plan, std::future::pending(), |_| {})
        .await
        .expect("the walk runs");
    assert!(!report.fell && report.walked_s >= 10.0, "{report:?}");
    // The same server, the vendor file at 150%, open loop: down within 3 s.
    let motion = Motion::load(&root.join("config/hoap2/walk.csv")).expect("walk");
    let fall = controller::play::play_remote(&addr, None, &motion, 1.5, Some(5.0)).await.expect("playback runs");
    assert!(fall.fell.is_some() && fall.duration_s < 3.0, "{fall:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn three_seconds_of_the_vendor_walk_over_tcp_on_the_simulated_robot() {
    let (_server, addr) = start_server().await;
    let motion =
        Motion::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/hoap2/walk.csv")).expect("walk");
    let report = controller::play::play_remote(&addr, None, &motion, 1.0, Some(3.0)).await.expect("playback runs");
    // 3 s at one command per 8 ms, and a frame per 1 ms loop cycle (the loop may skip some
    // periods on a loaded machine, but the frames keep coming).
    assert!(report.commands > 300 && report.commands <= 376, "{report:?}");
    assert!(report.frames > 2000, "{report:?}");
    assert_eq!(report.fell, None, "the first 3 s of the 100% walk stand: {report:?}");
    assert!(report.walked_m.is_some_and(|w| w > 0.02), "the simulated robot moved forward: {report:?}");
    assert!(report.steps >= 1, "{report:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_policy_on_the_true_lateral_velocity_is_refused_by_a_server_without_truth() {
    // The mock backend, like the real robot, sends no ground truth.
    let (_server, addr) = start_server_with("mock").await;
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let gait = controller::pcpg::gait::Gait::load(&root.join("config/hoap2/gait.json"), None).expect("gait");
    let mut policy =
        controller::balance::policy::PolicyFile::load(&root.join("config/hoap2/balance-policy.bin")).expect("policy");
    policy.task.state = controller::balance::env::StateKind::Four;
    let plan = controller::walk::WalkPlan { speed: 1.5, seconds: 1.0, push: None, clock: Default::default() };
    let refused =
        controller::walk::walk_remote(&addr, None, gait.clone(), &policy, &plan, std::future::pending(), |_| {})
            .await
            .expect_err("refused");
    assert!(matches!(refused, controller::walk::WalkError::NeedsTruth), "{refused}");
    assert!(refused.to_string().contains("four_estimated"), "{refused}");
    // The same policy on the robot's own estimate walks (the mock robot cannot fall).
    policy.task.state = controller::balance::env::StateKind::FourEstimated;
    let report = controller::walk::walk_remote(&addr, None, gait, &policy, &plan, std::future::pending(), |_| {})
        .await
        .expect("the walk runs");
    assert!(report.walked_s >= 1.0 && report.agent_steps > 10, "{report:?}");
}
