//! Benchmarks and measurements behind the `bench-*` subcommands. Each returns a report that
//! the binary prints as one JSON line.
//!
//! - [`loop_timing`]: the loop alone with the mock or the simulated robot: wake-up lateness and
//!   compute-time percentiles;
//! - [`rtt`]: a command's round trip over loopback, until a frame shows it applied;
//! - [`tilt_drift`]: the tilt estimators over minutes of a biased, noisy, quantised gyro.

pub mod loop_timing;
pub mod rtt;
pub mod tilt_drift;

/// The `q`-quantile of `sorted` (ascending), nearest rank. Zero for an empty slice.
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let rank = (q.clamp(0.0, 1.0) * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}
