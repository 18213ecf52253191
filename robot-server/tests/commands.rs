//! Commands over loopback: interpolation, streaming frames, the watchdog, faults and re-arming.

mod common;

use std::time::{Duration, Instant};

use common::*;
use proto::Joint;
use proto::client::Client;
use proto::msg::SensorFrame;
use proto::msg::{ClientMsg, ErrorCode, Fault, ServerMsg, ServerState};

const T: Duration = Duration::from_secs(5);

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn commands_are_interpolated_applied_and_streamed() {
    let server = start(test_config()).await;
    let mut c = armed_controller(&server).await;
    // 0.04 rad over 16 ms is 2.5 rad/s: under the 5 rad/s limit, so the ramp is exactly linear.
    let before_send = next_frame(&mut c).await;
    c.send(&knee_command(1, 0.04, 16_000)).await.expect("send");
    let (before, first) = frames_until(&mut c, before_send, |f| f.last_command_seq == 1).await;
    let knee_at_first = first.joint_target_rad[Joint::LlegJoint4];
    // The loop took the command in one of the periods since the last frame without it, and
    // has made a whole number of one-sixteenth steps since. Under load the relay may skip
    // frames and the loop may overrun, so the count comes from the frames' sequence numbers and
    // overrun counters, not from wall time.
    let steps = knee_at_first / 0.0025;
    assert!(
        (steps - steps.round()).abs() < 1e-9
            && steps.round() >= 1.0
            && steps.round() <= periods_between(&before, &first) as f64,
        "the first frame with the command shows {steps} steps of one sixteenth, {} periods after the last frame without it",
        periods_between(&before, &first)
    );
    let mut prev = first;
    let mut ramp = vec![knee_at_first];
    while prev.joint_target_rad[Joint::LlegJoint4] < 0.04 - 1e-12 {
        let f = next_frame(&mut c).await;
        assert!(f.seq > prev.seq, "frames arrive in order");
        let step = f.joint_target_rad[Joint::LlegJoint4] - prev.joint_target_rad[Joint::LlegJoint4];
        // Between frames the loop made one step of 0.0025 rad per period, up to the goal.
        let expected =
            (0.0025 * periods_between(&prev, &f) as f64).min(0.04 - prev.joint_target_rad[Joint::LlegJoint4]);
        assert!(
            (step - expected).abs() < 1e-9,
            "step {step} over {} periods ({} frames)",
            periods_between(&prev, &f),
            f.seq - prev.seq
        );
        ramp.push(f.joint_target_rad[Joint::LlegJoint4]);
        prev = f;
    }
    // The mock follows its targets exactly (servo lag 0): the measured angle is the target.
    let settled = next_frame(&mut c).await;
    assert!((settled.joint_angle_rad[Joint::LlegJoint4] - 0.04).abs() < 1e-12);
    assert_eq!(settled.state, ServerState::Armed);

    // Frames stream at the loop rate: 200 consecutive cycles take about 200 ms.
    let start = next_frame(&mut c).await;
    let t0 = Instant::now();
    let mut last = start;
    while last.seq < start.seq + 200 {
        last = next_frame(&mut c).await;
    }
    let elapsed = t0.elapsed();
    assert!(elapsed > Duration::from_millis(150), "200 cycles in {elapsed:?}: the loop runs too fast");
    assert!(last.time_ns - start.time_ns >= 199_000_000, "server time advances 1 ms per cycle");
    // Keep the watchdog fed until the end.
    c.send(&ClientMsg::Disarm).await.expect("send");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn targets_outside_the_limits_never_leave_the_client() {
    let server = start(test_config()).await;
    let mut c = armed_controller(&server).await;
    let err = c.send(&knee_command(1, 3.0, 0)).await.expect_err("out of limits");
    assert!(err.to_string().contains("lleg_joint_4"), "{err}");
    let mut prev = next_frame(&mut c).await;
    assert_eq!(prev.joint_target_rad[Joint::LlegJoint4], 0.0, "the refused target never reached the server");
    c.send(&knee_command(2, 0.2, 0)).await.expect("in limits");
    // Stale sequence numbers are refused by the server.
    c.send(&knee_command(2, 0.1, 0)).await.expect("send");
    // The speed limit holds: 0.2 rad at 5 rad/s takes 40 periods (within the 50 ms watchdog).
    // No frame shows the knee more than 5 mrad per period beyond the one before, counting
    // periods by sequence number and overruns (a loaded relay may skip frames, a loaded loop
    // may overrun).
    let deadline = tokio::time::Instant::now() + T;
    let mut stale_refused = false;
    let mut periods = 0;
    while !stale_refused || (prev.joint_target_rad[Joint::LlegJoint4] - 0.2).abs() > 1e-12 {
        match tokio::time::timeout_at(deadline, c.recv()).await.expect("the knee reaches 0.2 rad").expect("open") {
            ServerMsg::Error(e) => {
                assert_eq!(e.code, ErrorCode::StaleCommand);
                stale_refused = true;
            }
            ServerMsg::Frame(f) => {
                let moved = f.joint_target_rad[Joint::LlegJoint4] - prev.joint_target_rad[Joint::LlegJoint4];
                assert!(
                    moved <= 0.005 * periods_between(&prev, &f) as f64 + 1e-12,
                    "moved {moved} rad in {} periods",
                    periods_between(&prev, &f)
                );
                assert!(
                    f.joint_target_rad[Joint::LlegJoint4] <= 0.2 + 1e-12,
                    "the stale 0.1 rad never applies, nor more"
                );
                if prev.joint_target_rad[Joint::LlegJoint4] < 0.2 - 1e-12 {
                    periods += periods_between(&prev, &f);
                }
                prev = f;
            }
            _ => {}
        }
    }
    assert!(periods >= 40, "reached 0.2 rad within {periods} periods");
}

/// Reads frames until one satisfies `pred`; returns it with the last frame before it
/// (`start` when the first frame read satisfies it).
async fn frames_until(
    c: &mut Client,
    start: SensorFrame,
    mut pred: impl FnMut(&SensorFrame) -> bool,
) -> (SensorFrame, SensorFrame) {
    let deadline = tokio::time::Instant::now() + T;
    let mut before = start;
    loop {
        let f = tokio::time::timeout_at(deadline, next_frame(c)).await.expect("a frame that satisfies the wait");
        if pred(&f) {
            return (before, f);
        }
        before = f;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_silent_controller_trips_the_watchdog_and_the_fault_needs_a_rearm() {
    let server = start(test_config()).await;
    let mut obs = observer(&server).await;
    let mut c = armed_controller(&server).await;
    c.send(&knee_command(1, 1.0, 200_000)).await.expect("send");
    // Say nothing more: after 50 ms the server holds where the ramp stood.
    let faulted = wait_frame(&mut c, T, |f| f.state == ServerState::Faulted).await;
    assert_eq!(faulted.fault, Some(Fault::WatchdogTimeout));
    let held = faulted.joint_target_rad[Joint::LlegJoint4];
    assert!(held > 0.1 && held < 0.5, "the ramp was cut short: {held}");
    // The fault was reported to everyone, observers included.
    let fault = wait_for(&mut obs, T, |m| match m {
        ServerMsg::Status(s) if s.state == ServerState::Faulted => Some(s.fault),
        _ => None,
    })
    .await;
    assert_eq!(fault, Some(Fault::WatchdogTimeout));
    for _ in 0..50 {
        let f = next_frame(&mut c).await;
        assert_eq!(f.joint_target_rad[Joint::LlegJoint4], held, "holds, never extrapolates");
    }
    // Commands do nothing until the controller arms again.
    c.send(&knee_command(2, 0.0, 0)).await.expect("send");
    let code = wait_for(&mut c, T, |m| match m {
        ServerMsg::Error(e) => Some(e.code),
        _ => None,
    })
    .await;
    assert_eq!(code, ErrorCode::WrongState);
    c.send(&ClientMsg::Arm).await.expect("send");
    c.send(&knee_command(3, 0.0, 0)).await.expect("send");
    let moving = wait_frame(&mut c, T, |f| f.last_command_seq == 3).await;
    assert_eq!((moving.state, moving.fault), (ServerState::Armed, None));
    assert!(moving.joint_target_rad[Joint::LlegJoint4] < held);
    c.send(&ClientMsg::Disarm).await.expect("send");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pings_keep_the_watchdog_fed() {
    let server = start(test_config()).await;
    let mut c = armed_controller(&server).await;
    for i in 0..20 {
        c.send(&ClientMsg::Ping(i)).await.expect("send");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let f = next_frame(&mut c).await;
    assert_eq!(f.state, ServerState::Armed, "400 ms of pings 20 ms apart: no fault");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_armed_controller_that_disconnects_latches_a_fault() {
    let server = start(test_config()).await;
    let mut obs = observer(&server).await;
    let c = armed_controller(&server).await;
    drop(c);
    let fault = wait_for(&mut obs, T, |m| match m {
        ServerMsg::Status(s) if s.state == ServerState::Faulted => Some(s.fault),
        _ => None,
    })
    .await;
    assert_eq!(fault, Some(Fault::ControllerDisconnected));
    // A new controller re-arms explicitly.
    let mut c2 = controller(&server).await;
    c2.send(&ClientMsg::Arm).await.expect("send");
    wait_frame(&mut c2, T, |f| f.state == ServerState::Armed).await;
    c2.send(&ClientMsg::Disarm).await.expect("send");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn reset_is_honoured_and_push_refused_by_the_mock() {
    let server = start(test_config()).await;
    let mut c = armed_controller(&server).await;
    c.send(&knee_command(1, 0.2, 0)).await.expect("send");
    wait_frame(&mut c, T, |f| (f.joint_angle_rad[Joint::LlegJoint4] - 0.2).abs() < 1e-12).await;
    c.send(&ClientMsg::Reset).await.expect("send");
    let f = wait_frame(&mut c, T, |f| f.state == ServerState::Disarmed).await;
    assert_eq!(f.joint_angle_rad[Joint::LlegJoint4], 0.0, "back at the start pose");
    c.send(&ClientMsg::Push(proto::msg::Push { force_n: [0.0, 10.0, 0.0], duration_us: 100_000 })).await.expect("send");
    let code = wait_for(&mut c, T, |m| match m {
        ServerMsg::Error(e) => Some(e.code),
        _ => None,
    })
    .await;
    assert_eq!(code, ErrorCode::Unsupported);
}
