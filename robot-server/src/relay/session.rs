//! One client connection: handshake, then a reader (requests in) and a writer (telemetry out).
//!
//! The handshake checks the version, the token, command authority and, for observers, the
//! observer limit (the controller's place never counts against it). After it, the reader
//! decodes requests and queues the controller's for the loop; the writer sends replies,
//! broadcasts and the newest frame. Each write must finish within the configured timeout, or
//! the client is dropped as too slow. Any malformed frame ends the connection with an error
//! report, since the byte stream can no longer be trusted. A wrong or missing token costs the
//! peer a second, and ten of them within a minute get its address refused for the rest of it.

use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Duration;

use bytes::Bytes;
use futures_util::StreamExt;
use proto::codec::{CodecError, DecodeError, ServerCodec, frame_bytes};
use proto::msg::{
    ClientMsg, ErrorCode, ErrorReport, Hello, HelloReply, PROTOCOL_VERSION, RejectReason, Rejection, Role, ServerMsg,
    ValueError, Welcome,
};
use tokio::io::AsyncWriteExt;
use tokio::net::TcpStream;
use tokio::net::tcp::{OwnedReadHalf, OwnedWriteHalf};
use tokio::sync::broadcast::error::RecvError;
use tokio::sync::mpsc;
use tokio::task::JoinHandle;
use tokio_util::codec::FramedRead;

use crate::relay::Relay;
use crate::rt::link::LoopRequest;

/// Replies waiting for the writer; beyond this a non-reading client loses replies.
const DIRECT_QUEUE: usize = 32;
/// Kernel send buffer per client. Small, so that a slow reader's backlog stays short (about 90
/// frames) and it is detected within the write timeout instead of after megabytes.
const SEND_BUFFER_BYTES: usize = 64 * 1024;
/// The controller's send buffer: smaller, so that a controller that pauses finds at most a
/// few tens of stale frames queued (the kernel doubles the figure for its bookkeeping).
const CONTROLLER_SEND_BUFFER_BYTES: usize = 8 * 1024;
/// Time the writer gets to flush the last replies of a closing connection.
const FLUSH_ON_CLOSE: Duration = Duration::from_millis(500);

type Reader = FramedRead<OwnedReadHalf, ServerCodec>;

/// Counts an observer in the relay's observer total while it lives.
struct Counted<'a>(&'a Relay);

impl Drop for Counted<'_> {
    fn drop(&mut self) {
        self.0.clients.fetch_sub(1, Ordering::Relaxed);
    }
}

/// Queues `request` for the loop, waiting (asynchronously) while the queue is full: the loop
/// drains it every period, so a full queue empties within a few. False if it stayed full.
async fn push_surely(relay: &Relay, request: LoopRequest) -> bool {
    for _ in 0..100 {
        if relay.push_request(request).is_ok() {
            return true;
        }
        tokio::time::sleep(Duration::from_millis(1)).await;
    }
    tracing::error!("the loop's request queue stayed full; {request:?} not delivered");
    false
}

/// Holds command authority. [`Authority::release`] tells the loop the controller is gone, then
/// releases it, in that order, so that a new controller's requests always queue behind the
/// loss. The loop reports the change, and the pump broadcasts the status.
struct Authority {
    relay: Arc<Relay>,
    session: u32,
    released: bool,
}

impl Authority {
    async fn release(mut self) {
        push_surely(&self.relay, LoopRequest::ControllerLost).await;
        self.relay.release_authority(self.session);
        self.released = true;
    }
}

impl Drop for Authority {
    fn drop(&mut self) {
        // Only when the session ended without `release` (a panic): one try, never blocking.
        if !self.released {
            if self.relay.push_request(LoopRequest::ControllerLost).is_err() {
                tracing::error!("the loop's request queue is full; controller loss not delivered");
            }
            self.relay.release_authority(self.session);
        }
    }
}

/// How the first message went.
enum FirstMessage {
    Hello(Hello),
    Reject(RejectReason),
    Malformed(String),
    Gone,
}

async fn first_message(reader: &mut Reader, timeout: Duration) -> FirstMessage {
    match tokio::time::timeout(timeout, reader.next()).await {
        Err(_) => FirstMessage::Malformed(format!("no hello within {} ms", timeout.as_millis())),
        Ok(None) | Ok(Some(Err(CodecError::Io(_)))) => FirstMessage::Gone,
        Ok(Some(Err(CodecError::Decode(DecodeError::Invalid(ValueError::UnknownVersion { .. }))))) => {
            FirstMessage::Reject(RejectReason::VersionMismatch)
        }
        Ok(Some(Err(e))) => FirstMessage::Malformed(e.to_string()),
        Ok(Some(Ok(ClientMsg::Hello(h)))) => FirstMessage::Hello(h),
        Ok(Some(Ok(_))) => FirstMessage::Reject(RejectReason::HelloExpected),
    }
}

/// Sends one message straight on the socket (before the writer task exists) and closes it.
async fn send_and_close(mut w: OwnedWriteHalf, msg: &ServerMsg, timeout: Duration) {
    if let Ok(bytes) = frame_bytes(msg) {
        let _ = tokio::time::timeout(timeout, async {
            let _ = w.write_all(&bytes).await;
            let _ = w.shutdown().await;
        })
        .await;
    }
}

fn tokens_match(given: &str, expected: &str) -> bool {
    // Constant time in the token's content.
    given.len() == expected.len() && given.bytes().zip(expected.bytes()).fold(0u8, |acc, (a, b)| acc | (a ^ b)) == 0
}

fn check_token(relay: &Relay, hello: &Hello) -> Result<(), RejectReason> {
    match (&relay.cfg.token, &hello.token) {
        (None, _) => Ok(()),
        (Some(_), None) => Err(RejectReason::TokenRequired),
        (Some(expected), Some(given)) if tokens_match(given, expected) => Ok(()),
        (Some(_), Some(_)) => Err(RejectReason::BadToken),
    }
}

/// Serves one connection to its end.
pub async fn run(stream: TcpStream, peer: SocketAddr, relay: Arc<Relay>) {
    // Without NODELAY, small frames wait for the peer's delayed ACK.
    if let Err(e) = stream.set_nodelay(true) {
        tracing::warn!(%peer, "cannot set TCP_NODELAY: {e}");
    }
    if let Err(e) = nix::sys::socket::setsockopt(&stream, nix::sys::socket::sockopt::SndBuf, &SEND_BUFFER_BYTES) {
        tracing::warn!(%peer, "cannot bound the send buffer: {e}");
    }
    let session = relay.next_session.fetch_add(1, Ordering::Relaxed);
    let write_timeout = Duration::from_millis(u64::from(relay.cfg.client_write_timeout_ms));
    let (r, w) = stream.into_split();
    let mut reader = FramedRead::new(r, ServerCodec::default());
    let reject = |reason| {
        tracing::info!(session, %peer, "refused: {reason}");
        ServerMsg::HelloReply(HelloReply::Rejected(Rejection { version: PROTOCOL_VERSION, reason }))
    };

    let hello = match first_message(&mut reader, Duration::from_millis(u64::from(relay.cfg.handshake_timeout_ms))).await
    {
        FirstMessage::Hello(h) => h,
        FirstMessage::Reject(reason) => return send_and_close(w, &reject(reason), write_timeout).await,
        FirstMessage::Malformed(why) => {
            tracing::info!(session, %peer, "bad handshake: {why}");
            let msg = ServerMsg::Error(ErrorReport::new(ErrorCode::Malformed, why));
            return send_and_close(w, &msg, write_timeout).await;
        }
        FirstMessage::Gone => return,
    };
    if relay.handshakes_blocked(peer.ip()) {
        tracing::warn!(session, %peer, "refused: too many failed handshakes from this address in the last minute");
        return send_and_close(w, &reject(RejectReason::BadToken), write_timeout).await;
    }
    if let Err(reason) = check_token(&relay, &hello) {
        let failures = relay.handshake_failed(peer.ip());
        tracing::warn!(session, %peer, failures, "failed handshake: {reason}");
        // Guessing costs a second per try.
        tokio::time::sleep(Duration::from_secs(1)).await;
        return send_and_close(w, &reject(reason), write_timeout).await;
    }
    let _counted = match hello.role {
        // The controller's place is its own: observers can never take it.
        Role::Controller => None,
        Role::Observer => {
            let over = relay.clients.fetch_add(1, Ordering::Relaxed) >= relay.cfg.max_clients;
            let counted = Counted(&relay);
            if over {
                return send_and_close(w, &reject(RejectReason::TooManyClients), write_timeout).await;
            }
            Some(counted)
        }
    };
    let authority = match hello.role {
        Role::Controller if relay.take_authority(session) => {
            Some(Authority { relay: relay.clone(), session, released: false })
        }
        Role::Controller => return send_and_close(w, &reject(RejectReason::ControllerPresent), write_timeout).await,
        Role::Observer => None,
    };
    if authority.is_some()
        && let Err(e) =
            nix::sys::socket::setsockopt(w.as_ref(), nix::sys::socket::sockopt::SndBuf, &CONTROLLER_SEND_BUFFER_BYTES)
    {
        tracing::warn!(%peer, "cannot bound the controller's send buffer: {e}");
    }
    tracing::info!(session, %peer, role = ?hello.role, "client connected");

    let (direct_tx, direct_rx) = mpsc::channel(DIRECT_QUEUE);
    let controller = hello.role == Role::Controller;
    // Subscribed before anything is broadcast, so that this session sees every status from now.
    let events = relay.events.subscribe();
    let welcome = Welcome {
        version: PROTOCOL_VERSION,
        session,
        role: hello.role,
        period_us: relay.period_us,
        backend: relay.backend,
        capabilities: relay.capabilities,
    };
    let mut requests = Requests { relay: &relay, role: hello.role, last_seq: None, direct: &direct_tx };
    // Queued before the writer starts, which sends replies first: nothing can precede them.
    requests.reply(&ServerMsg::HelloReply(HelloReply::Accepted(welcome)));
    if !controller {
        requests.reply(&ServerMsg::Status(relay.status_report()));
    }
    let mut writer = tokio::spawn(write_loop(w, relay.clone(), controller, direct_rx, events, write_timeout));
    // The loop reports the new controller, and the pump broadcasts the status to everyone,
    // this session included; its writer holds frames back until that status. A loop that
    // cannot take the news (its queue full for 100 ms) cannot serve this controller either.
    let joined = !controller || push_surely(&relay, LoopRequest::ControllerJoined).await;
    if !joined {
        requests.error(ErrorCode::Busy, "the loop did not take the new controller; connect again");
    }

    let end = loop {
        if !joined {
            break "the loop's request queue stayed full".to_owned();
        }
        let next = tokio::select! {
            next = reader.next() => next,
            end = &mut writer => break end.unwrap_or(WriteEnd::Done).describe(),
        };
        match next {
            None => break "closed by the client".to_owned(),
            Some(Err(CodecError::Io(e))) => break format!("connection error: {e}"),
            Some(Err(e)) => {
                requests.reply(&ServerMsg::Error(ErrorReport::new(ErrorCode::Malformed, e.to_string())));
                break format!("malformed frame: {e}");
            }
            Some(Ok(msg)) => requests.handle(msg),
        }
    };
    drop(direct_tx);
    finish_writer(&mut writer).await;
    if let Some(a) = authority {
        a.release().await;
    }
    tracing::info!(session, %peer, "client disconnected: {end}");
}

async fn finish_writer(writer: &mut JoinHandle<WriteEnd>) {
    if writer.is_finished() {
        return;
    }
    if tokio::time::timeout(FLUSH_ON_CLOSE, &mut *writer).await.is_err() {
        writer.abort();
    }
}

/// The request side of an accepted session.
struct Requests<'a> {
    relay: &'a Relay,
    role: Role,
    last_seq: Option<u64>,
    direct: &'a mpsc::Sender<Bytes>,
}

impl Requests<'_> {
    fn reply(&self, msg: &ServerMsg) {
        match frame_bytes(msg) {
            // A client that does not read loses replies, not the server's time.
            Ok(bytes) => drop(self.direct.try_send(bytes)),
            Err(e) => tracing::error!("cannot encode a reply: {e}"),
        }
    }

    fn error(&self, code: ErrorCode, detail: impl Into<String>) {
        self.reply(&ServerMsg::Error(ErrorReport::new(code, detail)));
    }

    fn queue(&self, request: LoopRequest) {
        if self.relay.push_request(request).is_err() {
            self.error(ErrorCode::Busy, "the loop's request queue is full; the request was dropped");
        }
    }

    fn handle(&mut self, msg: ClientMsg) {
        let caps = self.relay.capabilities;
        match (self.role, msg) {
            (role, ClientMsg::Ping(nonce)) => {
                if role == Role::Controller {
                    self.queue(LoopRequest::Heartbeat);
                }
                self.reply(&ServerMsg::Pong { nonce, time_ns: self.relay.now_ns() });
            }
            (role, ClientMsg::StatusRequest) => {
                if role == Role::Controller {
                    self.queue(LoopRequest::Heartbeat);
                }
                self.reply(&ServerMsg::Status(self.relay.status_report()));
            }
            (_, ClientMsg::Hello(_)) => self.error(ErrorCode::WrongState, "the hello was already received"),
            (Role::Observer, _) => {
                self.error(ErrorCode::NotController, "observers may only read; connect as the controller to command")
            }
            (Role::Controller, ClientMsg::Command(c)) => match self.last_seq {
                Some(last) if c.seq <= last => self.error(
                    ErrorCode::StaleCommand,
                    format!("command seq {} does not follow the last one, {last}; ignored", c.seq),
                ),
                _ => {
                    self.last_seq = Some(c.seq);
                    self.relay.record(crate::record::Record::Command(self.relay.now_ns(), c));
                    self.queue(LoopRequest::Command(c));
                }
            },
            (Role::Controller, ClientMsg::Arm) => self.queue(LoopRequest::Arm),
            (Role::Controller, ClientMsg::Disarm) => self.queue(LoopRequest::Disarm),
            (Role::Controller, ClientMsg::Reset) if !caps.reset => {
                self.error(ErrorCode::Unsupported, format!("the {:?} backend cannot be reset", self.relay.backend))
            }
            (Role::Controller, ClientMsg::Reset) => self.queue(LoopRequest::Reset),
            (Role::Controller, ClientMsg::Push(_)) if !caps.push => {
                self.error(ErrorCode::Unsupported, format!("the {:?} backend cannot be pushed", self.relay.backend))
            }
            (Role::Controller, ClientMsg::Push(p)) => self.queue(LoopRequest::Push(p)),
        }
    }
}

/// Why the writer stopped.
enum WriteEnd {
    Done,
    ShuttingDown,
    TooSlow(Duration),
    Io(std::io::Error),
}

impl WriteEnd {
    fn describe(self) -> String {
        match self {
            WriteEnd::Done => "writer finished".to_owned(),
            WriteEnd::ShuttingDown => "the server is stopping".to_owned(),
            WriteEnd::TooSlow(t) => format!("too slow: its socket took no data for {} ms", t.as_millis()),
            WriteEnd::Io(e) => format!("write failed: {e}"),
        }
    }
}

/// Sends replies first, then broadcasts, then the newest frame (after the first status); each
/// write within `timeout`.
async fn write_loop(
    mut w: OwnedWriteHalf,
    relay: Arc<Relay>,
    controller: bool,
    mut direct: mpsc::Receiver<Bytes>,
    mut events: tokio::sync::broadcast::Receiver<super::Broadcast>,
    timeout: Duration,
) -> WriteEnd {
    let mut frames = relay.frames.clone();
    frames.mark_unchanged();
    // Frames start after the first status: observers have it queued before the writer starts,
    // the controller gets it from the loop once the loop knows of it. Statuses from before
    // that (a predecessor's leaving, say) are not this controller's news, and are skipped.
    let mut status_sent = !controller;
    loop {
        let bytes = tokio::select! {
            biased;
            reply = direct.recv() => match reply {
                Some(b) => b,
                None => {
                    let _ = tokio::time::timeout(timeout, w.shutdown()).await;
                    return WriteEnd::Done;
                }
            },
            event = events.recv() => match event {
                Ok(b) if b.last => {
                    // The server is stopping: the notice, then the close.
                    let _ = tokio::time::timeout(timeout, async {
                        let _ = w.write_all(&b.bytes).await;
                        let _ = w.shutdown().await;
                    })
                    .await;
                    return WriteEnd::ShuttingDown;
                }
                Ok(b) if controller || !b.controller_only => {
                    if !status_sent {
                        match b.status {
                            Some(true) => status_sent = true,
                            Some(false) => continue,
                            None => {}
                        }
                    }
                    b.bytes
                }
                Ok(_) | Err(RecvError::Lagged(_)) => continue,
                Err(RecvError::Closed) => return WriteEnd::Done,
            },
            changed = frames.changed(), if status_sent => {
                if changed.is_err() {
                    return WriteEnd::Done;
                }
                let b = frames.borrow_and_update().clone();
                if b.is_empty() {
                    continue;
                }
                b
            }
        };
        match tokio::time::timeout(timeout, w.write_all(&bytes)).await {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return WriteEnd::Io(e),
            Err(_) => return WriteEnd::TooSlow(timeout),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::tokens_match;

    #[test]
    fn token_comparison() {
        assert!(tokens_match("abc", "abc"));
        assert!(!tokens_match("abd", "abc"));
        assert!(!tokens_match("ab", "abc"));
        assert!(!tokens_match("", "abc"));
    }
}
