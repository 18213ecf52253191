//! Handshake over loopback: roles, version mismatch, token, client limit, authority.

mod common;

use std::time::Duration;

use common::*;
use proto::client::{Client, ClientError};
use proto::codec::LENGTH_PREFIX_LEN;
use proto::msg::{ClientMsg, ErrorCode, Hello, RejectReason, Role, ServerMsg};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

fn rejected(r: Result<Client, ClientError>) -> RejectReason {
    match r {
        Err(ClientError::Rejected { reason, server_version }) => {
            assert_eq!(server_version, proto::PROTOCOL_VERSION);
            reason
        }
        Err(e) => panic!("expected a rejection, got {e}"),
        Ok(_) => panic!("expected a rejection, was accepted"),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn both_roles_are_welcomed_with_the_loop_facts() {
    let server = start(test_config()).await;
    let c = controller(&server).await;
    assert_eq!(c.welcome().role, Role::Controller);
    assert_eq!(c.welcome().period_us, 1000);
    assert_eq!(c.welcome().backend, proto::msg::BackendKind::Mock);
    let mut o = observer(&server).await;
    assert_eq!(o.welcome().role, Role::Observer);
    assert_ne!(o.welcome().session, c.welcome().session);
    // The observer gets the status, then frames.
    wait_for(&mut o, Duration::from_secs(2), |m| matches!(m, ServerMsg::Status(_)).then_some(())).await;
    next_frame(&mut o).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_second_controller_is_refused_until_the_first_leaves() {
    let server = start(test_config()).await;
    let first = controller(&server).await;
    let second = Client::connect(server.local_addr(), Hello::new(Role::Controller, None)).await;
    assert_eq!(rejected(second), RejectReason::ControllerPresent);
    let _observer = observer(&server).await;
    drop(first);
    // Authority is released when the server sees the first connection close.
    let mut again = None;
    for _ in 0..100 {
        match Client::connect(server.local_addr(), Hello::new(Role::Controller, None)).await {
            Ok(c) => {
                again = Some(c);
                break;
            }
            Err(_) => tokio::time::sleep(Duration::from_millis(10)).await,
        }
    }
    assert!(again.is_some(), "authority was not released");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_token_is_required_when_configured() {
    let mut cfg = test_config();
    cfg.server.token = Some("s3cret".into());
    let server = start(cfg).await;
    let none = Client::connect(server.local_addr(), Hello::new(Role::Observer, None)).await;
    assert_eq!(rejected(none), RejectReason::TokenRequired);
    let wrong = Client::connect(server.local_addr(), Hello::new(Role::Controller, Some("s3cres".into()))).await;
    assert_eq!(rejected(wrong), RejectReason::BadToken);
    Client::connect(server.local_addr(), Hello::new(Role::Controller, Some("s3cret".into())))
        .await
        .expect("right token");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn another_protocol_version_is_told_the_servers() {
    let server = start(test_config()).await;
    // This crate's client will not even send another version.
    let hello = Hello { version: 9, role: Role::Controller, token: None };
    assert!(matches!(Client::connect(server.local_addr(), hello).await, Err(ClientError::Codec(_))));
    // A raw version-300 hello with fields this version does not know.
    let mut s = TcpStream::connect(server.local_addr()).await.expect("connect");
    s.write_all(&[0, 6, 0, 0xac, 0x02, 7, 7, 7]).await.expect("write");
    let mut reply = Vec::new();
    s.read_to_end(&mut reply).await.expect("server closes after the rejection");
    let msg = <ServerMsg as proto::codec::WireMessage>::decode(&reply[LENGTH_PREFIX_LEN..]).expect("a rejection");
    assert!(matches!(
        msg,
        ServerMsg::HelloReply(proto::msg::HelloReply::Rejected(r)) if r.reason == RejectReason::VersionMismatch && r.version == proto::PROTOCOL_VERSION
    ));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_first_message_that_is_not_a_hello_is_refused() {
    let server = start(test_config()).await;
    let mut s = TcpStream::connect(server.local_addr()).await.expect("connect");
    let arm = proto::codec::frame_bytes(&ClientMsg::Arm).expect("encode");
    s.write_all(&arm).await.expect("write");
    let mut reply = Vec::new();
    s.read_to_end(&mut reply).await.expect("closed");
    let msg = <ServerMsg as proto::codec::WireMessage>::decode(&reply[LENGTH_PREFIX_LEN..]).expect("reply");
    assert!(matches!(
        msg,
        ServerMsg::HelloReply(proto::msg::HelloReply::Rejected(r)) if r.reason == RejectReason::HelloExpected
    ));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_client_limit_is_enforced() {
    let mut cfg = test_config();
    cfg.server.max_clients = 2;
    let server = start(cfg).await;
    let _a = observer(&server).await;
    let _b = observer(&server).await;
    let third = Client::connect(server.local_addr(), Hello::new(Role::Observer, None)).await;
    assert_eq!(rejected(third), RejectReason::TooManyClients);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn observers_may_not_command() {
    let server = start(test_config()).await;
    let mut o = observer(&server).await;
    o.send(&ClientMsg::Arm).await.expect("send");
    let code = wait_for(&mut o, Duration::from_secs(2), |m| match m {
        ServerMsg::Error(e) => Some(e.code),
        _ => None,
    })
    .await;
    assert_eq!(code, ErrorCode::NotController);
    // Pings are fine for everyone.
    o.send(&ClientMsg::Ping(42)).await.expect("send");
    let nonce = wait_for(&mut o, Duration::from_secs(2), |m| match m {
        ServerMsg::Pong { nonce, .. } => Some(*nonce),
        _ => None,
    })
    .await;
    assert_eq!(nonce, 42);
}
