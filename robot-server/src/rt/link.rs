//! The lock-free joints between the real-time loop and the rest of the server.
//!
//! - requests, relay → loop: an SPSC ring ([`rtrb`]); the loop drains it every cycle, so no
//!   arm, disarm or reset is ever lost, and the newest command wins;
//! - sensor frames, loop → relay: a triple buffer; the reader always gets the newest frame and
//!   the loop never waits for it;
//! - events, loop → relay: an SPSC ring of state changes and refusals;
//! - [`Shared`]: counters and flags in atomics.
//!
//! After publishing a frame the loop unparks the telemetry pump thread (an atomic swap, plus a
//! futex wake when the pump sleeps): no lock, no allocation.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, OnceLock};

use proto::backend::BackendError;
use proto::msg::{Fault, JointCommand, LoopTiming, Push, RtStatus, SensorFrame, ServerState};

use crate::rt::histogram::LatencyHistogram;
use crate::rt::supervisor::Refusal;

/// Capacity of the loop-to-relay event ring.
const EVENT_QUEUE: usize = 64;

/// A request for the loop, from the controller's session.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LoopRequest {
    /// New joint targets.
    Command(JointCommand),
    /// Arm (and clear a fault).
    Arm,
    /// Disarm.
    Disarm,
    /// Reset a simulated robot.
    Reset,
    /// Push a simulated robot.
    Push(Push),
    /// The controller is alive (a ping).
    Heartbeat,
    /// A controller connected.
    ControllerJoined,
    /// The controller's connection closed.
    ControllerLost,
}

/// Something the loop reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LoopEvent {
    /// The state, the latched fault or the controller's presence changed (or a controller
    /// joined, which is always reported).
    State {
        /// New state.
        state: ServerState,
        /// Latched fault.
        fault: Option<Fault>,
        /// Whether a controller is connected.
        controller: bool,
    },
    /// A controller request was refused.
    Refused(Refusal),
    /// The backend failed.
    Backend(BackendError),
}

fn whole_us(ns: u64) -> u32 {
    u32::try_from(ns / 1000).unwrap_or(u32::MAX)
}

/// Counters and flags both sides read.
#[derive(Default)]
pub struct Shared {
    /// Cycles run; systemd's watchdog is kicked only while this advances.
    pub cycles: AtomicU64,
    /// Periods skipped by overruns.
    pub overruns: AtomicU64,
    /// Asks the loop to stop.
    pub stop: AtomicBool,
    /// Wake-up lateness of every cycle.
    pub lateness: LatencyHistogram,
    /// Compute time of every cycle: from its wake-up to the end of its work.
    pub compute: LatencyHistogram,
    /// Events dropped because the event ring was full.
    pub dropped_events: AtomicU64,
    rt_status: OnceLock<RtStatus>,
}

impl Shared {
    /// What the loop thread was granted (default until it has started).
    pub fn rt_status(&self) -> RtStatus {
        self.rt_status.get().copied().unwrap_or_default()
    }

    /// Records the grants; called once by the loop thread before it starts cycling.
    pub fn set_rt_status(&self, status: RtStatus) {
        let _ = self.rt_status.set(status);
    }

    /// Worst wake-up lateness so far, in whole µs (saturating), as frames and status report it.
    pub fn worst_lateness_us(&self) -> u32 {
        whole_us(self.lateness.max_ns())
    }

    /// Worst compute time of a cycle so far, in whole µs (saturating).
    pub fn worst_compute_us(&self) -> u32 {
        whole_us(self.compute.max_ns())
    }

    /// Lateness and compute-time percentiles so far (copies both histograms: not for the loop).
    pub fn timing(&self) -> LoopTiming {
        let (l, c) = (self.lateness.snapshot(), self.compute.snapshot());
        let us = |v: f64| if v >= f64::from(u32::MAX) { u32::MAX } else { v.ceil() as u32 };
        LoopTiming {
            lateness_p50_us: us(l.quantile_us(0.5)),
            lateness_p99_us: us(l.quantile_us(0.99)),
            lateness_max_us: self.worst_lateness_us(),
            compute_p50_us: us(c.quantile_us(0.5)),
            compute_p99_us: us(c.quantile_us(0.99)),
            compute_max_us: self.worst_compute_us(),
        }
    }

    /// Cycles run so far.
    pub fn cycles(&self) -> u64 {
        self.cycles.load(Ordering::Relaxed)
    }

    /// Asks the loop to stop after its current cycle.
    pub fn request_stop(&self) {
        self.stop.store(true, Ordering::Release);
    }

    /// Whether a stop was asked for.
    pub fn stop_requested(&self) -> bool {
        self.stop.load(Ordering::Acquire)
    }
}

/// The loop's end.
pub struct LoopLink {
    /// Requests to drain.
    pub requests: rtrb::Consumer<LoopRequest>,
    /// Events to report.
    pub events: rtrb::Producer<LoopEvent>,
    /// Where frames are published.
    pub frames: triple_buffer::Input<SensorFrame>,
    /// Shared counters.
    pub shared: Arc<Shared>,
    /// The thread to wake after each frame.
    pub waker: Option<std::thread::Thread>,
}

impl LoopLink {
    /// Reports an event; if the ring is full it is counted and dropped (state is in every frame).
    pub fn report(&mut self, event: LoopEvent) {
        if self.events.push(event).is_err() {
            self.shared.dropped_events.fetch_add(1, Ordering::Relaxed);
        }
    }
}

/// The relay's end, taken apart by the relay: the request producer goes to the sessions, the
/// event consumer and the frame reader to the telemetry pump.
pub struct RelayLink {
    /// Where sessions push requests.
    pub requests: rtrb::Producer<LoopRequest>,
    /// Events from the loop.
    pub events: rtrb::Consumer<LoopEvent>,
    /// Newest frame.
    pub frames: triple_buffer::Output<SensorFrame>,
    /// Shared counters.
    pub shared: Arc<Shared>,
}

/// Makes both ends; `request_capacity` bounds the requests in flight.
pub fn link(request_capacity: usize) -> (LoopLink, RelayLink) {
    let (req_tx, req_rx) = rtrb::RingBuffer::new(request_capacity);
    let (ev_tx, ev_rx) = rtrb::RingBuffer::new(EVENT_QUEUE);
    let (frame_in, frame_out) = triple_buffer::triple_buffer(&SensorFrame::default());
    let shared = Arc::new(Shared::default());
    (
        LoopLink { requests: req_rx, events: ev_tx, frames: frame_in, shared: shared.clone(), waker: None },
        RelayLink { requests: req_tx, events: ev_rx, frames: frame_out, shared },
    )
}
