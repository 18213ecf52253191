//! The TCP relay: accepts clients, enforces roles and authority, forwards the controller's
//! requests to the loop and the loop's telemetry to everyone.
//!
//! It runs on tokio, outside the real-time thread, and meets the loop only through
//! [`crate::rt::link`]. One connection is one [`session`]; the [`pump`] thread turns the loop's
//! frames and events into encoded messages that every session sends on its own, so that a slow
//! client only ever delays itself.

pub mod pump;
pub mod session;

use std::sync::atomic::{AtomicU32, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use bytes::Bytes;
use proto::codec::frame_bytes;
use proto::msg::{BackendKind, Capabilities, ErrorCode, ErrorReport, Fault, ServerMsg, ServerState, StatusReport};
use tokio::net::TcpListener;
use tokio::sync::{broadcast, watch};

use crate::config::ServerConfig;
use crate::rt::clock::{Clock, MonotonicClock};
use crate::rt::link::{LoopRequest, Shared};

/// An encoded message for every session, or only for the controller's.
#[derive(Clone, Debug)]
pub struct Broadcast {
    /// Only the controller's session sends it (e.g. a refused request).
    pub controller_only: bool,
    /// The complete frame.
    pub bytes: Bytes,
    /// The session closes its connection after sending it (the server is stopping).
    pub last: bool,
    /// For a status report, its `controller_connected` (the controller's session sends no
    /// frame before the first status that knows it).
    pub status: Option<bool>,
}

/// Failed handshakes from one address within [`HANDSHAKE_WINDOW`] after which it is refused
/// outright until the window ends.
pub const MAX_FAILED_HANDSHAKES: u32 = 10;
/// The window over which failed handshakes are counted.
pub const HANDSHAKE_WINDOW: std::time::Duration = std::time::Duration::from_secs(60);

/// A request that could not be queued for the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QueueFull;

/// State every session shares.
pub struct Relay {
    cfg: ServerConfig,
    period_us: u32,
    backend: BackendKind,
    capabilities: Capabilities,
    requests: Mutex<rtrb::Producer<LoopRequest>>,
    frames: watch::Receiver<Bytes>,
    events: broadcast::Sender<Broadcast>,
    controller: Mutex<Option<u32>>,
    clients: AtomicUsize,
    next_session: AtomicU32,
    clock: MonotonicClock,
    shared: Arc<Shared>,
    loop_state: Mutex<LoopState>,
    failed_handshakes: Mutex<std::collections::HashMap<std::net::IpAddr, FailedHandshakes>>,
    sinks: Vec<Arc<crate::record::RecordTx>>,
}

/// The loop's state as the relay last heard it.
#[derive(Clone, Copy, Debug)]
struct LoopState {
    state: ServerState,
    fault: Option<Fault>,
    controller: bool,
}

/// Failed handshakes (bad or missing tokens) from one address.
#[derive(Clone, Copy, Debug)]
struct FailedHandshakes {
    /// Failures in the current window.
    count: u32,
    /// When the window started.
    since: std::time::Instant,
}

/// What [`Relay::new`] needs besides the configuration.
pub struct RelayParts {
    /// The loop's period (µs).
    pub period_us: u32,
    /// The backend kind.
    pub backend: BackendKind,
    /// Its capabilities.
    pub capabilities: Capabilities,
    /// Producer of loop requests.
    pub requests: rtrb::Producer<LoopRequest>,
    /// Latest encoded frame, from the pump.
    pub frames: watch::Receiver<Bytes>,
    /// The loop's clock (for pong times).
    pub clock: MonotonicClock,
    /// Shared counters.
    pub shared: Arc<Shared>,
    /// Where records go: the recording and the live view, when they run.
    pub sinks: Vec<Arc<crate::record::RecordTx>>,
}

impl Relay {
    /// The relay state.
    pub fn new(cfg: ServerConfig, parts: RelayParts) -> Arc<Relay> {
        let (events, _) = broadcast::channel(64);
        Arc::new(Relay {
            cfg,
            period_us: parts.period_us,
            backend: parts.backend,
            capabilities: parts.capabilities,
            requests: Mutex::new(parts.requests),
            frames: parts.frames,
            events,
            controller: Mutex::new(None),
            clients: AtomicUsize::new(0),
            next_session: AtomicU32::new(1),
            clock: parts.clock,
            shared: parts.shared,
            loop_state: Mutex::new(LoopState { state: ServerState::Calibrating, fault: None, controller: false }),
            failed_handshakes: Mutex::new(std::collections::HashMap::new()),
            sinks: parts.sinks,
        })
    }

    /// Queues a request for the loop.
    pub fn push_request(&self, request: LoopRequest) -> Result<(), QueueFull> {
        let mut q = self.requests.lock().unwrap_or_else(|p| p.into_inner());
        q.push(request).map_err(|_| QueueFull)
    }

    /// Gives command authority to `session` if nobody holds it.
    fn take_authority(&self, session: u32) -> bool {
        let mut c = self.controller.lock().unwrap_or_else(|p| p.into_inner());
        if c.is_some() {
            return false;
        }
        *c = Some(session);
        true
    }

    /// Takes command authority back from `session`.
    fn release_authority(&self, session: u32) {
        let mut c = self.controller.lock().unwrap_or_else(|p| p.into_inner());
        if *c == Some(session) {
            *c = None;
        }
    }

    /// Whether a controller holds authority.
    pub fn controller_connected(&self) -> bool {
        self.controller.lock().unwrap_or_else(|p| p.into_inner()).is_some()
    }

    /// Records the loop's state (from the pump); `controller` when the loop reported it.
    fn set_loop_state(&self, state: ServerState, fault: Option<Fault>, controller: Option<bool>) {
        let mut s = self.loop_state.lock().unwrap_or_else(|p| p.into_inner());
        s.state = state;
        s.fault = fault;
        if let Some(c) = controller {
            s.controller = c;
        }
    }

    /// Counts a failed handshake from `ip`; returns how many there were in the last minute.
    fn handshake_failed(&self, ip: std::net::IpAddr) -> u32 {
        let mut m = self.failed_handshakes.lock().unwrap_or_else(|p| p.into_inner());
        let now = std::time::Instant::now();
        // Forget old windows so that the table cannot grow without bound.
        m.retain(|_, f| now.duration_since(f.since) < HANDSHAKE_WINDOW);
        let f = m.entry(ip).or_insert(FailedHandshakes { count: 0, since: now });
        f.count += 1;
        f.count
    }

    /// Whether `ip` failed too many handshakes in the last minute.
    fn handshakes_blocked(&self, ip: std::net::IpAddr) -> bool {
        let m = self.failed_handshakes.lock().unwrap_or_else(|p| p.into_inner());
        m.get(&ip).is_some_and(|f| f.count >= MAX_FAILED_HANDSHAKES && f.since.elapsed() < HANDSHAKE_WINDOW)
    }

    /// The server's status now. The state, fault and controller presence are the loop's, as
    /// its last event or frame reported them, so that every status is one the loop was in.
    pub fn status_report(&self) -> StatusReport {
        let LoopState { state, fault, controller } = *self.loop_state.lock().unwrap_or_else(|p| p.into_inner());
        StatusReport {
            state,
            fault,
            rt: self.shared.rt_status(),
            health: proto::msg::LoopHealth {
                cycles: self.shared.cycles(),
                overruns: self.shared.overruns.load(Ordering::Relaxed),
                worst_lateness_us: self.shared.worst_lateness_us(),
                worst_compute_us: self.shared.worst_compute_us(),
            },
            timing: self.shared.timing(),
            controller_connected: controller,
        }
    }

    /// Sends `msg` to every session (or only the controller's).
    fn broadcast(&self, msg: &ServerMsg, controller_only: bool) {
        match frame_bytes(msg) {
            // No receivers is fine: nobody is connected.
            Ok(bytes) => {
                let status = match msg {
                    ServerMsg::Status(s) => Some(s.controller_connected),
                    _ => None,
                };
                drop(self.events.send(Broadcast { controller_only, bytes, last: false, status }))
            }
            Err(e) => tracing::error!("cannot encode a broadcast: {e}"),
        }
    }

    /// Tells every session that the server is stopping, which then closes its connection.
    pub fn announce_shutdown(&self) {
        let msg = ServerMsg::Error(ErrorReport::new(ErrorCode::ShuttingDown, "the robot-server is stopping"));
        match frame_bytes(&msg) {
            Ok(bytes) => drop(self.events.send(Broadcast { controller_only: false, bytes, last: true, status: None })),
            Err(e) => tracing::error!("cannot encode the shutdown notice: {e}"),
        }
    }

    /// Sessions that completed the handshake and are still open (observers and controller).
    pub fn sessions(&self) -> usize {
        self.clients.load(Ordering::Relaxed) + usize::from(self.controller_connected())
    }

    /// Sends the current status to every session (and to the recording).
    fn broadcast_status(&self) {
        let status = self.status_report();
        self.record(crate::record::Record::Status(self.now_ns(), status));
        self.broadcast(&ServerMsg::Status(status), false);
    }

    /// Offers `record` to the recording and the live view, those that run (never waits).
    fn record(&self, record: crate::record::Record) {
        if let Some((last, others)) = self.sinks.split_last() {
            for s in others {
                s.offer(record.clone());
            }
            last.offer(record);
        }
    }

    /// Server time (ns since start), as in frames.
    fn now_ns(&self) -> u64 {
        self.clock.now_ns()
    }
}

/// Accepts connections on `listener` until the task is dropped.
pub async fn serve(listener: TcpListener, relay: Arc<Relay>) {
    loop {
        match listener.accept().await {
            Ok((stream, peer)) => {
                let relay = relay.clone();
                tokio::spawn(async move { session::run(stream, peer, relay).await });
            }
            Err(e) => {
                // Typically EMFILE: back off instead of spinning.
                tracing::warn!("accept failed: {e}");
                tokio::time::sleep(std::time::Duration::from_millis(50)).await;
            }
        }
    }
}
