//! Real-time grants for the loop thread: SCHED_FIFO, `mlockall`, CPU affinity, and a CPU
//! wake-up latency request through `/dev/cpu_dma_latency` (the kernel's PM QoS interface, as
//! cyclictest uses it).
//!
//! Each grant is tried on its own. A refusal (no `CAP_SYS_NICE`, an `RLIMIT_RTPRIO` or
//! `RLIMIT_MEMLOCK` of 0, a CPU that does not exist, no write access to the QoS device) is not
//! fatal: the loop runs anyway, and the refusal is returned so that the server can say so at
//! start-up and in its status.
//!
//! The latency request holds only while its file stays open: [`LatencyRequest`] keeps it, and
//! the loop thread keeps that until it ends.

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

/// An open `/dev/cpu_dma_latency` with a value written: the kernel keeps every CPU out of idle
/// states whose exit latency exceeds it until the file is closed (dropped).
#[derive(Debug)]
pub struct LatencyRequest {
    _file: std::fs::File,
}

/// Asks the kernel to keep wake-up latency at most `us` µs.
pub fn request_cpu_latency(us: u32) -> std::io::Result<LatencyRequest> {
    use std::io::Write;
    let mut file = std::fs::OpenOptions::new().write(true).open("/dev/cpu_dma_latency")?;
    // The interface takes a native-endian i32 (or its text); the value is capped to keep it one.
    file.write_all(&i32::try_from(us).unwrap_or(i32::MAX).to_ne_bytes())?;
    Ok(LatencyRequest { _file: file })
}

/// Touches the stack the loop will use, so that its pages are resident before the loop runs.
fn prefault_stack() {
    let mut pages = [0u8; 256 * 1024];
    std::hint::black_box(&mut pages);
}

/// Applies `cfg` to the calling thread (the loop thread, before it starts cycling). The latency
/// request, if granted, must be kept for as long as the loop runs.
pub fn setup_current_thread(cfg: &RtConfig) -> (RtGrant, Option<LatencyRequest>) {
    let mut status = RtStatus::default();
    let mut refusals = Vec::new();
    let mut latency = None;
    if let Some(us) = cfg.cpu_dma_latency_us {
        match request_cpu_latency(us) {
            Ok(r) => {
                status.cpu_dma_latency_us = Some(us);
                latency = Some(r);
            }
            Err(e) => refusals.push(format!(
                "cannot hold /dev/cpu_dma_latency at {us} µs ({e}); idle CPUs may wake the loop late. Run as root or grant write access to the device"
            )),
        }
    }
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
    (RtGrant { status, refusals }, latency)
}
