//! What an outside client found (observer floods, the first status, inconsistent states, stale
//! frames after a pause, seq 0, token guessing, shutdown), each proved fixed over loopback.

mod common;

use std::time::{Duration, Instant};

use common::*;
use proto::client::{Client, ClientError, FrameAge};
use proto::codec::WireMessage;
use proto::msg::{ClientMsg, ErrorCode, Hello, RejectReason, Role, ServerMsg, ServerState, StatusReport};
use robot_server::relay::MAX_FAILED_HANDSHAKES;

/// The first message after the welcome that is not a frame, within a second.
async fn first_non_frame(c: &mut Client) -> (ServerMsg, usize) {
    let mut frames = 0;
    loop {
        match tokio::time::timeout(Duration::from_secs(1), c.recv()).await.expect("a message in time").expect("open") {
            ServerMsg::Frame(_) => frames += 1,
            other => return (other, frames),
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_observer_flood_leaves_the_controllers_place_free() {
    let mut cfg = test_config();
    cfg.server.max_clients = 3;
    let server = start(cfg).await;
    let mut kept = Vec::new();
    let mut refused = 0;
    for _ in 0..10 {
        match Client::connect(server.local_addr(), Hello::new(Role::Observer, None)).await {
            Ok(c) => kept.push(c),
            Err(ClientError::Rejected { reason: RejectReason::TooManyClients, .. }) => refused += 1,
            Err(e) => panic!("unexpected: {e}"),
        }
    }
    assert_eq!((kept.len(), refused), (3, 7));
    let mut c = controller(&server).await;
    assert_eq!(c.welcome().role, Role::Controller);
    next_frame(&mut c).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_session_hears_a_status_first_after_its_welcome() {
    let server = start(test_config()).await;
    for round in 0..10 {
        let mut c = next_controller(&server).await;
        let (msg, frames) = first_non_frame(&mut c).await;
        assert_eq!(frames, 0, "round {round}: the controller got frames before its status");
        match msg {
            ServerMsg::Status(s) => assert!(s.controller_connected, "round {round}: {s:?}"),
            other => panic!("round {round}: the controller's first message was {other:?}"),
        }
        let mut o = observer(&server).await;
        let (msg, frames) = first_non_frame(&mut o).await;
        assert_eq!(frames, 0);
        assert!(matches!(msg, ServerMsg::Status(_)), "round {round}: the observer's first message was {msg:?}");
    }
}

/// Every status an observer receives until `quiet` passes without one.
async fn statuses(o: &mut Client, quiet: Duration) -> Vec<StatusReport> {
    let mut seen = Vec::new();
    let mut until = Instant::now() + quiet;
    while let Ok(msg) = tokio::time::timeout_at(until.into(), o.recv()).await {
        if let ServerMsg::Status(s) = msg.expect("open") {
            seen.push(s);
            until = Instant::now() + quiet;
        }
    }
    seen
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_status_is_one_the_server_was_in_when_controllers_come_and_go() {
    let server = start(test_config()).await;
    let mut o = observer(&server).await;
    let mut all = Vec::new();
    for _ in 0..5 {
        // Armed and gone: the loss latches a fault.
        let c = armed_controller(&server).await;
        drop(c);
        all.extend(statuses(&mut o, Duration::from_millis(100)).await);
        // Disarmed and gone: nothing to latch.
        let mut c = next_controller(&server).await;
        c.send(&ClientMsg::Arm).await.expect("send");
        wait_frame(&mut c, Duration::from_secs(2), |f| f.state == ServerState::Armed).await;
        c.send(&ClientMsg::Disarm).await.expect("send");
        wait_frame(&mut c, Duration::from_secs(2), |f| f.state == ServerState::Disarmed).await;
        drop(c);
        all.extend(statuses(&mut o, Duration::from_millis(100)).await);
    }
    assert!(all.len() >= 20, "{} statuses", all.len());
    for s in &all {
        assert!(s.state != ServerState::Armed || s.controller_connected, "armed without a controller: {s:?}");
    }
    let faults = all.iter().filter(|s| s.fault == Some(proto::msg::Fault::ControllerDisconnected)).count();
    assert!(faults >= 5, "the armed controller's loss latched a fault {faults} times in 5");
    // The disarmed controller's leaving latched nothing: the last status is a clean Disarmed.
    let last = all.last().expect("statuses");
    assert_eq!((last.state, last.fault, last.controller_connected), (ServerState::Disarmed, None, false));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_status_request_is_answered_for_both_roles() {
    let server = start(test_config()).await;
    let mut o = observer(&server).await;
    first_non_frame(&mut o).await;
    o.send(&ClientMsg::StatusRequest).await.expect("send");
    let s = wait_for(&mut o, Duration::from_secs(1), |m| match m {
        ServerMsg::Status(s) => Some(*s),
        _ => None,
    })
    .await;
    assert!(!s.controller_connected);
    let mut c = armed_controller(&server).await;
    c.send(&ClientMsg::StatusRequest).await.expect("send");
    let s = wait_for(&mut c, Duration::from_secs(1), |m| match m {
        ServerMsg::Status(s) => Some(*s),
        _ => None,
    })
    .await;
    assert_eq!((s.state, s.controller_connected), (ServerState::Armed, true));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn command_seq_zero_is_malformed() {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let server = start(test_config()).await;
    let mut raw = tokio::net::TcpStream::connect(server.local_addr()).await.expect("connect");
    let hello = proto::codec::frame_bytes(&ClientMsg::Hello(Hello::new(Role::Controller, None))).expect("encode");
    raw.write_all(&hello).await.expect("hello");
    // The client's encoder refuses seq 0, so the command is built by hand: variant 1, seq 0,
    // horizon 0, 25 zero targets.
    let mut payload = vec![1u8, 0, 0];
    payload.extend(std::iter::repeat_n(0u8, 25 * 8));
    let mut frame = (payload.len() as u16).to_be_bytes().to_vec();
    frame.extend(payload);
    raw.write_all(&frame).await.expect("command");
    let mut all = Vec::new();
    tokio::time::timeout(Duration::from_secs(2), raw.read_to_end(&mut all)).await.expect("closed").expect("read");
    let errors = decode_errors(&all);
    assert_eq!(errors.len(), 1, "{errors:?}");
    assert_eq!(errors[0].0, ErrorCode::Malformed);
    assert!(errors[0].1.contains("seq"), "{}", errors[0].1);
}

/// The error reports among the frames of a whole stream (a partial frame at the end is ignored).
fn decode_errors(mut bytes: &[u8]) -> Vec<(ErrorCode, String)> {
    let mut codes = Vec::new();
    while bytes.len() > 2 {
        let n = usize::from(u16::from_be_bytes([bytes[0], bytes[1]]));
        if bytes.len() < 2 + n {
            break;
        }
        if let Ok(ServerMsg::Error(e)) = ServerMsg::decode(&bytes[2..2 + n]) {
            codes.push((e.code, e.detail));
        }
        bytes = &bytes[2 + n..];
    }
    codes
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn failed_handshakes_cost_a_second_and_are_limited_per_address() {
    let mut cfg = test_config();
    cfg.server.token = Some("s3cret".into());
    let server = start(cfg).await;
    let addr = server.local_addr();
    let t0 = Instant::now();
    let tries: Vec<_> = (0..MAX_FAILED_HANDSHAKES)
        .map(|i| {
            tokio::spawn(async move {
                let t = Instant::now();
                let r = Client::connect(addr, Hello::new(Role::Observer, Some(format!("guess{i}")))).await;
                (matches!(r, Err(ClientError::Rejected { reason: RejectReason::BadToken, .. })), t.elapsed())
            })
        })
        .collect();
    for t in tries {
        let (bad_token, took) = t.await.expect("task");
        assert!(bad_token);
        assert!(took >= Duration::from_millis(900), "a wrong token was answered in {took:?}");
    }
    assert!(t0.elapsed() < Duration::from_secs(5), "the delay must not serialise the server");
    // The address is now refused outright, even with the right token, and at once.
    let t = Instant::now();
    match Client::connect(addr, Hello::new(Role::Observer, Some("s3cret".into()))).await {
        Err(ClientError::Rejected { reason: RejectReason::BadToken, .. }) => {}
        other => panic!("expected BadToken, got {:?}", other.map(|c| c.welcome().session)),
    }
    assert!(t.elapsed() < Duration::from_millis(500));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_controller_that_stalls_200_ms_then_drains_acts_on_a_fresh_frame() {
    let server = start(test_config()).await;
    let mut c = controller(&server).await;
    let mut ages = FrameAge::new();
    // Learn the clock offset from a stream that is read as it comes.
    let until = Instant::now() + Duration::from_millis(300);
    while Instant::now() < until {
        if let ServerMsg::Frame(f) = c.recv().await.expect("open") {
            ages.observe(f.time_ns);
        }
    }
    tokio::time::sleep(Duration::from_millis(200)).await;
    let drained = c.drain().expect("open");
    let queued = drained.frames;
    let oldest_kept = drained.newest.map(|f| ages.observe(f.time_ns)).expect("frames queued");
    // The buffers hold tens of frames, not hundreds; each may be up to 200 ms old.
    assert!((5..100).contains(&queued), "{queued} frames queued during a 200 ms pause");
    // The newest queued may still be old, and the server's send buffer may still hold a few
    // more; behind them come the server's newest frames, never a backlog. The deadline is far
    // above the few milliseconds this takes on an idle machine (`reliability.py stall`: 0.69 ms
    // median), because CI runs this debug build beside the other tests on two cores.
    let mut age = oldest_kept;
    let mut stale_after_drain = 0;
    let t_drained = Instant::now();
    let deadline = t_drained + Duration::from_millis(300);
    while age > Duration::from_millis(10) && Instant::now() < deadline {
        if let Ok(Ok(ServerMsg::Frame(f))) = tokio::time::timeout_at(deadline.into(), c.recv()).await {
            age = ages.observe(f.time_ns);
            stale_after_drain += usize::from(age > Duration::from_millis(100));
        }
    }
    assert!(age <= Duration::from_millis(10), "after the pause the freshest frame is {age:?} old");
    // Frames from the pause's first half can only come from the kernels' buffers, the client's
    // (drained) and the server's (arriving after the drain): together tens of frames. A queue in
    // the server would bring the whole pause, 200.
    let stale = queued + stale_after_drain;
    assert!(stale < 100, "{queued} frames drained and {stale_after_drain} more stale after the drain");
    eprintln!(
        "stall 200 ms: {queued} frames queued, newest queued {oldest_kept:?} old, \
         {stale_after_drain} stale after the drain, fresh ({age:?}) after {:?}",
        t_drained.elapsed()
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn shutdown_tells_every_client_and_closes() {
    let server = start(test_config()).await;
    let mut c = armed_controller(&server).await;
    let mut o = observer(&server).await;
    let t = Instant::now();
    let stopped = tokio::spawn(server.shutdown());
    for client in [&mut c, &mut o] {
        let code = wait_for(client, Duration::from_secs(2), |m| match m {
            ServerMsg::Error(e) => Some(e.code),
            _ => None,
        })
        .await;
        assert_eq!(code, ErrorCode::ShuttingDown);
        let end = loop {
            match tokio::time::timeout(Duration::from_secs(2), client.recv()).await.expect("closed in time") {
                Ok(_) => continue,
                Err(e) => break e,
            }
        };
        assert!(matches!(end, ClientError::Closed | ClientError::Codec(_)), "{end}");
    }
    stopped.await.expect("shutdown");
    assert!(t.elapsed() < Duration::from_secs(2), "shutdown took {:?}", t.elapsed());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_new_controller_sees_none_of_its_predecessors_commands() {
    let server = start(test_config()).await;
    let mut c = armed_controller(&server).await;
    c.send(&knee_command(500, 0.3, 8000)).await.expect("send");
    wait_frame(&mut c, Duration::from_secs(1), |f| f.last_command_seq == 500).await;
    c.send(&ClientMsg::Disarm).await.expect("send");
    wait_frame(&mut c, Duration::from_secs(1), |f| f.state == ServerState::Disarmed).await;
    drop(c);
    let mut next = next_controller(&server).await;
    let (msg, _) = first_non_frame(&mut next).await;
    assert!(matches!(msg, ServerMsg::Status(_)));
    // Its first frame already says "none of yours yet", so `last_command_seq >= 1` cannot be
    // mistaken for its own first command.
    let f = next_frame(&mut next).await;
    assert_eq!(f.last_command_seq, 0);
}
