//! The telemetry pump: a plain thread that the loop wakes after every frame.
//!
//! It reads the newest frame from the triple buffer, encodes it once, and offers it to every
//! session through a `watch` channel (newest wins). It turns the loop's events into status
//! and error broadcasts and logs them, since the loop itself may not log.

use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use bytes::Bytes;
use proto::codec::frame_bytes;
use proto::msg::{ErrorReport, SensorFrame, ServerMsg};
use tokio::sync::watch;

use crate::relay::Relay;
use crate::rt::link::LoopEvent;

/// How long the pump sleeps when the loop does not wake it (it also checks for a stop then).
const IDLE_WAKE: Duration = Duration::from_millis(10);

/// Starts the pump thread, under SCHED_FIFO `priority` if it is not 0.
pub fn spawn(
    mut events: rtrb::Consumer<LoopEvent>,
    mut frames: triple_buffer::Output<SensorFrame>,
    frame_tx: watch::Sender<Bytes>,
    relay: Arc<Relay>,
    priority: u8,
) -> std::io::Result<JoinHandle<()>> {
    std::thread::Builder::new().name("telemetry-pump".into()).spawn(move || {
        if priority > 0
            && let Err(e) = crate::rt::sched::set_fifo(priority)
        {
            tracing::warn!("telemetry pump: cannot use SCHED_FIFO priority {priority}: {e}");
        }
        let mut dropped_seen = 0;
        loop {
            std::thread::park_timeout(IDLE_WAKE);
            let stopping = relay.shared.stop_requested();
            // The frame first, then the events: the loop reports a change before it publishes
            // the frame showing it, so every event behind this frame is in the ring now, and
            // its status goes out before the frame.
            let fresh = frames.update();
            while let Ok(event) = events.pop() {
                handle_event(&relay, event);
            }
            if fresh {
                let frame = *frames.output_buffer();
                // The state comes from the loop's events, which carry the controller's presence
                // with it, so that every status is one the loop was in. Only when an event was
                // lost (its ring full) does the frame's state take over.
                let dropped = relay.shared.dropped_events.load(std::sync::atomic::Ordering::Relaxed);
                if dropped != dropped_seen {
                    dropped_seen = dropped;
                    tracing::warn!("{dropped} loop events lost in all; state resynchronised from a frame");
                    relay.set_loop_state(frame.state, frame.fault, None);
                }
                relay.record(crate::record::Record::Frame(frame));
                match frame_bytes(&ServerMsg::Frame(frame)) {
                    Ok(bytes) => {
                        frame_tx.send_replace(bytes);
                    }
                    Err(e) => tracing::error!("cannot encode sensor frame {}: {e}", frame.seq),
                }
            }
            if stopping {
                break;
            }
        }
    })
}

fn handle_event(relay: &Relay, event: LoopEvent) {
    match event {
        LoopEvent::State { state, fault, controller } => {
            relay.set_loop_state(state, fault, Some(controller));
            match fault {
                Some(f) => tracing::warn!("state {state:?}: fault latched: {f}"),
                None => tracing::info!("state {state:?}"),
            }
            relay.broadcast_status();
        }
        LoopEvent::Refused(r) => {
            tracing::debug!("loop refused a request: {}", r.why);
            relay.broadcast(&ServerMsg::Error(ErrorReport::new(r.code, r.why)), true);
        }
        LoopEvent::Backend(e) => tracing::error!("backend: {e}"),
    }
}
