//! Assembles a running server: backend, loop thread, telemetry pump and TCP relay.

use std::net::SocketAddr;
use std::sync::Arc;

use bytes::Bytes;
use proto::backend::{Backend, BackendError};
use tokio::net::TcpListener;
use tokio::sync::watch;

use crate::backend::{self, BuildError};
use crate::config::Config;
use crate::relay::{self, Relay, RelayParts, pump};
use crate::rt::clock::MonotonicClock;
use crate::rt::link::{Shared, link};
use crate::rt::sched::RtGrant;
use crate::rt::{self, LoopParams, RtLoop};

/// Why the server could not start.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    /// The backend could not be made.
    #[error(transparent)]
    Backend(#[from] BuildError),
    /// The backend's first sensor read failed.
    #[error("the backend's first sensor read failed: {0}")]
    FirstRead(#[from] BackendError),
    /// The listen address could not be bound.
    #[error("cannot listen on {addr}: {source}")]
    Bind {
        /// The address.
        addr: SocketAddr,
        /// Why.
        source: std::io::Error,
    },
    /// A thread could not be started.
    #[error("cannot start a server thread: {0}")]
    Thread(std::io::Error),
    /// The recording could not be started.
    #[error(transparent)]
    Record(#[from] crate::record::RecordError),
    /// The live view could not be started.
    #[error(transparent)]
    Live(#[from] crate::live::LiveError),
}

/// How long [`Server::shutdown`] waits for clients to take their notice and close.
pub const SHUTDOWN_GRACE: std::time::Duration = std::time::Duration::from_millis(500);

/// A running server. Dropping it stops the loop; [`Server::shutdown`] also waits for it.
pub struct Server {
    local_addr: SocketAddr,
    relay: Arc<Relay>,
    shared: Arc<Shared>,
    grant: RtGrant,
    loop_thread: Option<std::thread::JoinHandle<Box<dyn Backend>>>,
    pump_thread: Option<std::thread::JoinHandle<()>>,
    accept: tokio::task::JoinHandle<()>,
    recorder: Option<crate::record::Recorder>,
    live: Option<crate::live::Live>,
}

impl Server {
    /// Starts the server with the backend `config` selects.
    pub async fn start(config: Config) -> Result<Server, StartError> {
        let backend = backend::build(&config)?;
        Server::start_with(config, backend).await
    }

    /// Starts the server with a given backend (tests use their own).
    pub async fn start_with(config: Config, backend: Box<dyn Backend>) -> Result<Server, StartError> {
        let addr = config.server.listen;
        let listener = TcpListener::bind(addr).await.map_err(|source| StartError::Bind { addr, source })?;
        let local_addr = listener.local_addr().map_err(|source| StartError::Bind { addr, source })?;

        let clock = MonotonicClock::new();
        let (mut loop_link, relay_link) = link(config.rt.request_queue);
        let shared = relay_link.shared.clone();
        let (frame_tx, frame_rx) = watch::channel(Bytes::new());
        let recorder = match &config.record {
            Some(r) => Some(crate::record::Recorder::start(r).map_err(StartError::Record)?),
            None => None,
        };
        let live = match &config.foxglove {
            Some(l) => Some(crate::live::Live::start(l).await?),
            None => None,
        };
        let sinks = recorder.iter().map(|r| r.tx.clone()).chain(live.iter().map(|l| l.tx.clone())).collect();
        let relay = Relay::new(
            config.server.clone(),
            RelayParts {
                period_us: config.rt.period_us,
                backend: backend.kind(),
                capabilities: backend.capabilities(),
                requests: relay_link.requests,
                frames: frame_rx,
                clock,
                shared: shared.clone(),
                sinks,
            },
        );
        let pump = pump::spawn(relay_link.events, relay_link.frames, frame_tx, relay.clone(), config.rt.relay_priority)
            .map_err(StartError::Thread)?;
        loop_link.waker = Some(pump.thread().clone());
        let params = LoopParams {
            period_us: config.rt.period_us,
            calibration_ms: config.rt.calibration_ms,
            watchdog_timeout_ms: config.server.watchdog_timeout_ms,
            tilt: config.tilt,
        };
        let rt_loop = match RtLoop::new(backend, clock, loop_link, params) {
            Ok(l) => l,
            Err(e) => {
                shared.request_stop();
                return Err(e.into());
            }
        };
        let thread = match rt::spawn(rt_loop, &config.rt) {
            Ok(t) => t,
            Err(e) => {
                shared.request_stop();
                return Err(StartError::Thread(e));
            }
        };
        let accept = tokio::spawn(relay::serve(listener, relay.clone()));
        Ok(Server {
            local_addr,
            relay,
            shared,
            grant: thread.grant,
            loop_thread: Some(thread.handle),
            pump_thread: Some(pump),
            accept,
            recorder,
            live,
        })
    }

    /// The address the server listens on (with the real port when 0 was configured).
    pub fn local_addr(&self) -> SocketAddr {
        self.local_addr
    }

    /// The live view's port, when it runs.
    pub fn live_port(&self) -> Option<u16> {
        self.live.as_ref().map(crate::live::Live::port)
    }

    /// The loop's counters.
    pub fn shared(&self) -> &Arc<Shared> {
        &self.shared
    }

    /// What the operating system granted the loop thread.
    pub fn rt_grant(&self) -> &RtGrant {
        &self.grant
    }

    /// The server's status now.
    pub fn status(&self) -> proto::msg::StatusReport {
        self.relay.status_report()
    }

    /// Stops accepting, stops the loop and the pump, and returns the backend.
    ///
    /// Every client first gets an `Error(ShuttingDown)` and its connection closed; the loop
    /// keeps holding the pose until they are gone (at most [`SHUTDOWN_GRACE`]).
    pub async fn shutdown(mut self) -> Option<Box<dyn Backend>> {
        self.accept.abort();
        self.relay.announce_shutdown();
        let grace = tokio::time::Instant::now() + SHUTDOWN_GRACE;
        while self.relay.sessions() > 0 && tokio::time::Instant::now() < grace {
            tokio::time::sleep(std::time::Duration::from_millis(5)).await;
        }
        self.shared.request_stop();
        let loop_thread = self.loop_thread.take();
        let pump_thread = self.pump_thread.take();
        let recorder = self.recorder.take();
        let live = self.live.take();
        tokio::task::spawn_blocking(move || {
            let backend = loop_thread.and_then(|h| h.join().ok());
            if let Some(p) = pump_thread {
                p.thread().unpark();
                let _ = p.join();
            }
            if let Some(l) = live {
                let dropped = l.finish();
                tracing::info!("live view closed; {dropped} records dropped on the way in");
            }
            // After the pump: the last frames are in the recording.
            if let Some(r) = recorder {
                match r.finish() {
                    Ok(s) => tracing::info!(
                        "recording closed: {} records in {} file(s), {} dropped",
                        s.written,
                        s.files,
                        s.dropped
                    ),
                    Err(e) => tracing::error!("the recording failed: {e}"),
                }
            }
            backend
        })
        .await
        .ok()
        .flatten()
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.accept.abort();
        self.shared.request_stop();
    }
}

/// A multi-threaded tokio runtime for the relay; its worker threads run under SCHED_FIFO
/// `relay_priority` when that is not 0 (a refusal leaves them at normal scheduling).
pub fn relay_runtime(relay_priority: u8) -> std::io::Result<tokio::runtime::Runtime> {
    let mut builder = tokio::runtime::Builder::new_multi_thread();
    builder.enable_all().thread_name("relay");
    if relay_priority > 0 {
        builder.on_thread_start(move || {
            // Refusals are reported once by the pump thread, which asks for the same priority.
            let _ = crate::rt::sched::set_fifo(relay_priority);
        });
    }
    builder.build()
}
