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
        loop {
            std::thread::park_timeout(IDLE_WAKE);
            let stopping = relay.shared.stop_requested();
            while let Ok(event) = events.pop() {
                handle_event(&relay, event);
            }
            if frames.update() {
                let frame = *frames.output_buffer();
                relay.set_loop_state(frame.state, frame.fault);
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
        LoopEvent::State { state, fault } => {
            relay.set_loop_state(state, fault);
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
