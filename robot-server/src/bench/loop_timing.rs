//! `bench-loop`: the real-time loop alone, with the mock backend, for a given time.

use std::time::Duration;

use proto::JointAngles;
use proto::msg::RtStatus;
use serde::Serialize;

use crate::backend::mock::MockBackend;
use crate::config::{Config, RtConfig};
use crate::rt::clock::MonotonicClock;
use crate::rt::link::link;
use crate::rt::{self, LoopParams, RtLoop};

/// Wake-up lateness of the loop.
#[derive(Clone, Debug, Serialize)]
pub struct LoopTimingReport {
    /// Cycles run.
    pub cycles: u64,
    /// Median lateness (µs).
    pub p50_us: f64,
    /// 99th percentile (µs).
    pub p99_us: f64,
    /// 99.9th percentile (µs).
    pub p999_us: f64,
    /// Worst (µs).
    pub max_us: f64,
    /// Periods skipped.
    pub overruns: u64,
    /// What the OS granted.
    pub fifo_priority: Option<u8>,
    /// Whether memory was locked.
    pub memory_locked: bool,
}

/// Runs the loop for `seconds` at SCHED_FIFO `priority` (0: normal), pinned to `cpu` if given.
/// Returns the report and the grants the OS refused.
pub fn run(seconds: f64, priority: u8, cpu: Option<u16>) -> std::io::Result<(LoopTimingReport, Vec<String>)> {
    let base = Config::default_config().map_err(std::io::Error::other)?;
    let rt_cfg = RtConfig { priority, cpu, ..base.rt.clone() };
    let (loop_link, relay_link) = link(rt_cfg.request_queue);
    let params = LoopParams {
        period_us: rt_cfg.period_us,
        calibration_ms: rt_cfg.calibration_ms,
        watchdog_timeout_ms: base.server.watchdog_timeout_ms,
        tilt: base.tilt,
    };
    let backend = MockBackend::new(&base.mock, JointAngles::splat(0.0));
    let rt_loop = RtLoop::new(backend, MonotonicClock::new(), loop_link, params).map_err(std::io::Error::other)?;
    let thread = rt::spawn(rt_loop, &rt_cfg)?;
    std::thread::sleep(Duration::from_secs_f64(seconds));
    relay_link.shared.request_stop();
    thread.handle.join().map_err(|_| std::io::Error::other("the loop thread panicked"))?;
    let h = relay_link.shared.lateness.snapshot();
    let RtStatus { fifo_priority, memory_locked, .. } = thread.grant.status;
    let report = LoopTimingReport {
        cycles: relay_link.shared.cycles(),
        p50_us: h.quantile_us(0.5),
        p99_us: h.quantile_us(0.99),
        p999_us: h.quantile_us(0.999),
        max_us: h.max_us(),
        overruns: relay_link.shared.overruns.load(std::sync::atomic::Ordering::Relaxed),
        fifo_priority,
        memory_locked,
    };
    Ok((report, thread.grant.refusals))
}
