//! The real-time side of the server: the 1 ms loop and what it is made of.
//!
//! [`spawn`] starts the loop on its own thread, applies the real-time grants there
//! ([`sched`]), and hands back what the operating system granted.

pub mod clock;
pub mod histogram;
pub mod link;
pub mod r#loop;
pub mod sched;
pub mod supervisor;

pub use r#loop::{LoopParams, RtLoop};

use std::thread::JoinHandle;

use proto::backend::Backend;

use crate::config::RtConfig;
use crate::rt::sched::RtGrant;

/// The running loop thread.
pub struct LoopThread<B> {
    /// Joins to the backend once the loop has stopped.
    pub handle: JoinHandle<B>,
    /// What the operating system granted the thread.
    pub grant: RtGrant,
}

/// Starts `rt_loop` on a thread named `rt-loop`, with the grants in `rt`.
pub fn spawn<B, C>(rt_loop: RtLoop<B, C>, rt: &RtConfig) -> std::io::Result<LoopThread<B>>
where
    B: Backend + 'static,
    C: clock::Clock + 'static,
{
    let (grant_tx, grant_rx) = std::sync::mpsc::sync_channel(1);
    let rt = rt.clone();
    let handle = std::thread::Builder::new().name("rt-loop".into()).spawn(move || {
        let (grant, latency) = sched::setup_current_thread(&rt);
        rt_loop.shared().set_rt_status(grant.status);
        // The receiver waits for this before returning; if it is gone, nobody needs the grant.
        let _ = grant_tx.send(grant);
        let backend = rt_loop.run();
        drop(latency);
        backend
    })?;
    let grant = grant_rx
        .recv()
        .map_err(|_| std::io::Error::other("the loop thread ended before reporting its real-time grants"))?;
    Ok(LoopThread { handle, grant })
}
