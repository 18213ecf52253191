//! `bench-loop`: the real-time loop alone, with the mock or the simulated robot, for a given
//! time: each cycle's wake-up lateness and compute time.

use std::time::Duration;

use proto::JointAngles;
use proto::backend::Backend;
use proto::msg::RtStatus;
use serde::Serialize;

use crate::backend::mock::MockBackend;
use crate::config::{BackendChoice, Config, RtConfig};
use crate::rt::clock::MonotonicClock;
use crate::rt::histogram::HistogramSnapshot;
use crate::rt::link::link;
use crate::rt::{self, LoopParams, RtLoop};

/// Percentiles of one histogram (µs).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Percentiles {
    /// Median.
    pub p50_us: f64,
    /// 99th percentile.
    pub p99_us: f64,
    /// 99.9th percentile.
    pub p999_us: f64,
    /// Worst.
    pub max_us: f64,
}

impl From<&HistogramSnapshot> for Percentiles {
    fn from(h: &HistogramSnapshot) -> Self {
        Percentiles {
            p50_us: h.quantile_us(0.5),
            p99_us: h.quantile_us(0.99),
            p999_us: h.quantile_us(0.999),
            max_us: h.max_us(),
        }
    }
}

/// Wake-up lateness and compute time of the loop.
#[derive(Clone, Debug, Serialize)]
pub struct LoopTimingReport {
    /// The backend driven.
    pub backend: BackendChoice,
    /// Cycles run.
    pub cycles: u64,
    /// Median wake-up lateness (µs).
    pub p50_us: f64,
    /// 99th percentile (µs).
    pub p99_us: f64,
    /// 99.9th percentile (µs).
    pub p999_us: f64,
    /// Worst (µs).
    pub max_us: f64,
    /// Compute time of a cycle, from its wake-up to the end of its work.
    pub compute: Percentiles,
    /// Periods skipped.
    pub overruns: u64,
    /// What the OS granted.
    pub fifo_priority: Option<u8>,
    /// Whether memory was locked.
    pub memory_locked: bool,
    /// The CPU the loop was pinned to.
    pub cpu: Option<u16>,
    /// The CPU wake-up latency held through `/dev/cpu_dma_latency` (µs).
    pub cpu_dma_latency_us: Option<u32>,
}

/// What to run.
#[derive(Clone, Copy, Debug)]
pub struct LoopBench {
    /// How long (s).
    pub seconds: f64,
    /// Hold `/dev/cpu_dma_latency` at this many µs while the loop runs (None: leave it).
    pub cpu_dma_latency_us: Option<u32>,
    /// SCHED_FIFO priority (0: normal scheduling).
    pub priority: u8,
    /// Pin the loop to this CPU.
    pub cpu: Option<u16>,
    /// The backend.
    pub backend: BackendChoice,
}

/// Why the benchmark could not run.
#[derive(Debug, thiserror::Error)]
pub enum LoopBenchError {
    /// The built-in configuration is broken.
    #[error(transparent)]
    Config(#[from] crate::config::ConfigError),
    /// The simulation did not build.
    #[error(transparent)]
    Sim(#[from] sim_backend::SimError),
    /// The backend's first read failed.
    #[error("the backend's first read failed")]
    FirstRead(#[from] proto::backend::BackendError),
    /// The loop thread did not start or panicked.
    #[error("the loop thread failed")]
    Thread(#[source] std::io::Error),
}

/// Runs the loop as `bench` says. Returns the report and the grants the OS refused.
pub fn run(bench: LoopBench) -> Result<(LoopTimingReport, Vec<String>), LoopBenchError> {
    let base = Config::default_config()?;
    let rt_cfg = RtConfig {
        priority: bench.priority,
        cpu: bench.cpu,
        cpu_dma_latency_us: bench.cpu_dma_latency_us,
        ..base.rt.clone()
    };
    let backend: Box<dyn Backend> = match bench.backend {
        BackendChoice::Mock => Box::new(MockBackend::new(&base.mock, JointAngles::splat(0.0))),
        BackendChoice::Sim => {
            let sim = sim_backend::Sim::new(base.sim.clone())?;
            // The physics thread below the loop, as the server runs it.
            let backend_priority =
                if bench.priority > 0 { base.rt.backend_priority.min(bench.priority - 1) } else { 0 };
            Box::new(sim_backend::backend::SimBackend::spawn(sim, backend_priority)?)
        }
    };
    let (loop_link, relay_link) = link(rt_cfg.request_queue);
    let params = LoopParams {
        period_us: rt_cfg.period_us,
        calibration_ms: rt_cfg.calibration_ms,
        watchdog_timeout_ms: base.server.watchdog_timeout_ms,
        tilt: base.tilt,
    };
    let rt_loop = RtLoop::new(backend, MonotonicClock::new(), loop_link, params)?;
    let thread = rt::spawn(rt_loop, &rt_cfg).map_err(LoopBenchError::Thread)?;
    std::thread::sleep(Duration::from_secs_f64(bench.seconds));
    relay_link.shared.request_stop();
    let _backend =
        thread.handle.join().map_err(|_| LoopBenchError::Thread(std::io::Error::other("the loop thread panicked")))?;
    let lateness = relay_link.shared.lateness.snapshot();
    let compute = relay_link.shared.compute.snapshot();
    let RtStatus { fifo_priority, memory_locked, cpu, cpu_dma_latency_us } = thread.grant.status;
    let report = LoopTimingReport {
        backend: bench.backend,
        cycles: relay_link.shared.cycles(),
        p50_us: lateness.quantile_us(0.5),
        p99_us: lateness.quantile_us(0.99),
        p999_us: lateness.quantile_us(0.999),
        max_us: lateness.max_us(),
        compute: Percentiles::from(&compute),
        overruns: relay_link.shared.overruns.load(std::sync::atomic::Ordering::Relaxed),
        fifo_priority,
        memory_locked,
        cpu,
        cpu_dma_latency_us,
    };
    Ok((report, thread.grant.refusals))
}
