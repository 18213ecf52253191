//! Real-time grants for the loop thread: SCHED_FIFO, `mlockall`, CPU affinity.
//!
//! Each grant is tried on its own. A refusal (no `CAP_SYS_NICE`, an `RLIMIT_RTPRIO` or
//! `RLIMIT_MEMLOCK` of 0, a CPU that does not exist) is not fatal: the loop runs anyway, and the
//! refusal is returned so that the server can say so at start-up and in its status.

use nix::errno::Errno;
use nix::sched::{CpuSet, sched_setaffinity};
use nix::sys::mman::{MlockAllFlags, mlockall};
use nix::unistd::Pid;
use proto::msg::RtStatus;

use crate::config::RtConfig;

/// What the operating system granted, and what it refused, in words.
#[derive(Clone, Debug)]
pub struct RtGrant {
    /// The grants, as reported to clients.
    pub status: RtStatus,
    /// One sentence per refused grant.
    pub refusals: Vec<String>,
}

/// Puts the calling thread under SCHED_FIFO at `priority` (1–99).
pub fn set_fifo(priority: u8) -> Result<(), Errno> {
    let param = libc::sched_param { sched_priority: i32::from(priority) };
    // SAFETY: pthread_self() names the calling thread, and `param` is a valid sched_param that
    // outlives the call.
    let rc = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
    if rc == 0 { Ok(()) } else { Err(Errno::from_raw(rc)) }
}

/// Touches the stack the loop will use, so that its pages are resident before the loop runs.
fn prefault_stack() {
    let mut pages = [0u8; 256 * 1024];
    std::hint::black_box(&mut pages);
}

/// Applies `cfg` to the calling thread (the loop thread, before it starts cycling).
pub fn setup_current_thread(cfg: &RtConfig) -> RtGrant {
    let mut status = RtStatus::default();
    let mut refusals = Vec::new();
    if let Some(cpu) = cfg.cpu {
        let mut set = CpuSet::new();
        match set.set(usize::from(cpu)).and_then(|()| sched_setaffinity(Pid::from_raw(0), &set)) {
            Ok(()) => status.cpu = Some(cpu),
            Err(e) => refusals.push(format!("cannot pin the loop to CPU {cpu}: {e}")),
        }
    }
    if cfg.lock_memory {
        match mlockall(MlockAllFlags::MCL_CURRENT | MlockAllFlags::MCL_FUTURE) {
            Ok(()) => status.memory_locked = true,
            Err(e) => refusals.push(format!(
                "cannot lock memory (mlockall: {e}); page faults may delay the loop. Raise RLIMIT_MEMLOCK (LimitMEMLOCK=infinity)"
            )),
        }
    }
    prefault_stack();
    if cfg.priority > 0 {
        match set_fifo(cfg.priority) {
            Ok(()) => status.fifo_priority = Some(cfg.priority),
            Err(e) => refusals.push(format!(
                "cannot use SCHED_FIFO priority {} ({e}); running with normal scheduling. Grant CAP_SYS_NICE or LimitRTPRIO",
                cfg.priority
            )),
        }
    }
    RtGrant { status, refusals }
}
