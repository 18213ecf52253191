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
use proto::msg::{BackendKind, Capabilities, Fault, ServerMsg, ServerState, StatusReport};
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
}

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
    loop_state: Mutex<(ServerState, Option<Fault>)>,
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
            loop_state: Mutex::new((ServerState::Calibrating, None)),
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

    /// Records the loop's state (from the pump).
    fn set_loop_state(&self, state: ServerState, fault: Option<Fault>) {
        *self.loop_state.lock().unwrap_or_else(|p| p.into_inner()) = (state, fault);
    }

    /// The server's status now.
    pub fn status_report(&self) -> StatusReport {
        let (state, fault) = *self.loop_state.lock().unwrap_or_else(|p| p.into_inner());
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
            controller_connected: self.controller_connected(),
        }
    }

    /// Sends `msg` to every session (or only the controller's).
    fn broadcast(&self, msg: &ServerMsg, controller_only: bool) {
        match frame_bytes(msg) {
            // No receivers is fine: nobody is connected.
            Ok(bytes) => drop(self.events.send(Broadcast { controller_only, bytes })),
            Err(e) => tracing::error!("cannot encode a broadcast: {e}"),
        }
    }

    /// Sends the current status to every session.
    fn broadcast_status(&self) {
        self.broadcast(&ServerMsg::Status(self.status_report()), false);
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
