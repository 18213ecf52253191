//! systemd integration: readiness and a watchdog that only the real-time loop's progress kicks.
//!
//! With `Type=notify`, systemd waits for [`notify_ready`]. With `WatchdogSec=`, [`spawn_watchdog`]
//! sends `WATCHDOG=1` at half that interval, but only if the loop's cycle counter advanced since
//! the last kick: a stalled loop stops the kicks and systemd restarts the service. Outside
//! systemd (no `NOTIFY_SOCKET`) both do nothing.

use std::sync::Arc;

use sd_notify::NotifyState;

use crate::rt::link::Shared;

/// Tells systemd the server is up, with a one-line status.
pub fn notify_ready(status: &str) {
    if let Err(e) = sd_notify::notify(&[NotifyState::Ready, NotifyState::Status(status)]) {
        tracing::warn!("cannot notify systemd: {e}");
    }
}

/// Tells systemd the server is stopping.
pub fn notify_stopping() {
    let _ = sd_notify::notify(&[NotifyState::Stopping]);
}

/// Starts the watchdog task if systemd asked for one.
pub fn spawn_watchdog(shared: Arc<Shared>) -> Option<tokio::task::JoinHandle<()>> {
    let interval = sd_notify::watchdog_enabled()? / 2;
    tracing::info!("systemd watchdog: kicking every {interval:?} while the loop advances");
    Some(tokio::spawn(async move {
        let mut last = shared.cycles();
        let mut tick = tokio::time::interval(interval);
        loop {
            tick.tick().await;
            let now = shared.cycles();
            if now > last {
                let _ = sd_notify::notify(&[NotifyState::Watchdog]);
            } else {
                tracing::error!(
                    "the real-time loop has not advanced for {interval:?}; not kicking the systemd watchdog"
                );
            }
            last = now;
        }
    }))
}
