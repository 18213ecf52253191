//! Bad clients over loopback: garbage, oversized and truncated frames, a client that never
//! reads. Each gets an error or a disconnect; the loop keeps its pace and others carry on.

mod common;

use std::time::{Duration, Instant};

use common::*;
use proto::codec::{LENGTH_PREFIX_LEN, WireMessage, frame_bytes};
use proto::msg::{ClientMsg, ErrorCode, Hello, Role, ServerMsg};
use robot_server::Server;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpSocket, TcpStream};

/// Connects raw and completes the handshake as an observer.
async fn raw_observer(server: &Server) -> TcpStream {
    let mut s = TcpStream::connect(server.local_addr()).await.expect("connect");
    let hello = frame_bytes(&ClientMsg::Hello(Hello::new(Role::Observer, None))).expect("encode");
    s.write_all(&hello).await.expect("hello");
    s
}

/// Reads to the end of the stream and returns the error reports in it.
async fn errors_until_close(s: &mut TcpStream) -> Vec<ErrorCode> {
    let mut bytes = Vec::new();
    tokio::time::timeout(Duration::from_secs(5), s.read_to_end(&mut bytes))
        .await
        .expect("the server closes the connection")
        .expect("read");
    let mut codes = Vec::new();
    let mut rest = &bytes[..];
    while rest.len() >= LENGTH_PREFIX_LEN {
        let len = usize::from(u16::from_be_bytes([rest[0], rest[1]]));
        let Some(payload) = rest.get(LENGTH_PREFIX_LEN..LENGTH_PREFIX_LEN + len) else { break };
        if let Ok(ServerMsg::Error(e)) = ServerMsg::decode(payload) {
            codes.push(e.code);
        }
        rest = &rest[LENGTH_PREFIX_LEN + len..];
    }
    codes
}

/// Cycles the loop runs in `window`.
async fn cycles_in(server: &Server, window: Duration) -> u64 {
    let before = server.shared().cycles();
    tokio::time::sleep(window).await;
    server.shared().cycles() - before
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn garbage_oversized_and_truncated_frames_end_only_their_own_connection() {
    let server = start(test_config()).await;
    let mut good = armed_controller(&server).await;

    // Garbage after a valid hello: a malformed-frame error, then the connection closes.
    let mut s = raw_observer(&server).await;
    s.write_all(&[0, 4, 0xde, 0xad, 0xbe, 0xef]).await.expect("write");
    assert_eq!(errors_until_close(&mut s).await.last(), Some(&ErrorCode::Malformed));

    // A length prefix beyond the limit: refused before its payload is read.
    let mut s = raw_observer(&server).await;
    s.write_all(&[0xff, 0xff, 1, 2, 3]).await.expect("write");
    assert_eq!(errors_until_close(&mut s).await.last(), Some(&ErrorCode::Malformed));

    // Garbage instead of a hello.
    let mut s = TcpStream::connect(server.local_addr()).await.expect("connect");
    s.write_all(b"GET / HTTP/1.1\r\n\r\n").await.expect("write");
    assert_eq!(errors_until_close(&mut s).await.last(), Some(&ErrorCode::Malformed));

    // A frame cut short, then the client closes its side.
    let mut s = raw_observer(&server).await;
    let ping = frame_bytes(&ClientMsg::Ping(1)).expect("encode");
    s.write_all(&ping[..ping.len() - 1]).await.expect("write");
    s.shutdown().await.expect("half-close");
    assert_eq!(errors_until_close(&mut s).await.last(), Some(&ErrorCode::Malformed));

    // Trailing bytes inside a frame.
    let mut s = raw_observer(&server).await;
    let mut arm = frame_bytes(&ClientMsg::Ping(2)).expect("encode").to_vec();
    arm.push(0);
    arm[1] += 1;
    s.write_all(&arm).await.expect("write");
    assert_eq!(errors_until_close(&mut s).await.last(), Some(&ErrorCode::Malformed));

    // The controller never noticed: it still commands and the loop still runs.
    good.send(&knee_command(1, 0.1, 0)).await.expect("send");
    let f = wait_frame(&mut good, Duration::from_secs(5), |f| f.last_command_seq == 1).await;
    assert_eq!(f.state, proto::msg::ServerState::Armed);
    good.send(&ClientMsg::Disarm).await.expect("send");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_that_never_reads_is_dropped_and_nobody_waits_for_it() {
    let mut cfg = test_config();
    cfg.server.client_write_timeout_ms = 200;
    let server = start(cfg).await;

    // A tiny receive window, and then it never reads.
    let socket = TcpSocket::new_v4().expect("socket");
    socket.set_recv_buffer_size(4096).expect("rcvbuf");
    let mut stalled = socket.connect(server.local_addr()).await.expect("connect");
    let hello = frame_bytes(&ClientMsg::Hello(Hello::new(Role::Observer, None))).expect("encode");
    stalled.write_all(&hello).await.expect("hello");

    // Meanwhile a well-behaved observer sees every cycle's frame, at the loop's rate.
    let mut obs = observer(&server).await;
    let t0 = Instant::now();
    let first = next_frame(&mut obs).await;
    let mut last = first;
    while t0.elapsed() < Duration::from_secs(3) {
        last = next_frame(&mut obs).await;
    }
    let frames = last.seq - first.seq;
    assert!(frames > 2000, "the loop made only {frames} cycles in 3 s while a client stalled");

    // The stalled client has been cut off: after draining what the kernel buffered, EOF.
    let mut sink = vec![0u8; 1 << 16];
    let drained = tokio::time::timeout(Duration::from_secs(10), async {
        loop {
            match stalled.read(&mut sink).await {
                Ok(0) | Err(_) => return,
                Ok(_) => {}
            }
        }
    })
    .await;
    assert!(drained.is_ok(), "the server kept the stalled client connected");
    assert!(cycles_in(&server, Duration::from_millis(500)).await > 300, "the loop still runs");
}
