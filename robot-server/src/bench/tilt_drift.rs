//! `bench-tilt`: how far each tilt estimator drifts over minutes of a biased, noisy gyro.
//!
//! The mock backend stands still for the calibration second, then sways in roll. Three
//! estimators see the same samples at 1 kHz:
//! - `gyro_float_mean`: gyro integration after subtracting the floating-point mean bias (the
//!   thesis's fix, and this server's `kind = "gyro"`);
//! - `gyro_integer_mean`: the same with the bias taken as a truncated integer mean of the
//!   gyro's counts (the bug the thesis found, §4.1.1), for comparison only;
//! - `complementary`: this server's `kind = "complementary"` filter.

use proto::JointAngles;
use proto::backend::{Backend, SensorSample};
use proto::tilt::{BiasCalibrator, TiltEstimator, TiltFilter};
use serde::Serialize;

use crate::backend::mock::MockBackend;
use crate::config::MockConfig;

/// The robot and sensor the drift is measured on.
#[derive(Clone, Debug)]
pub struct DriftSetup {
    /// Mock parameters (bias, noise, quantum, sway).
    pub mock: MockConfig,
    /// Calibration samples at start-up.
    pub calibration_samples: u64,
    /// Sample period (s).
    pub dt_s: f64,
    /// Complementary filter time constant (s).
    pub time_constant_s: f64,
}

impl Default for DriftSetup {
    /// A MEMS-grade gyro: bias 0.8°/s, noise 0.29°/s per 1 kHz sample, 0.005 rad/s per count; a
    /// 0.05 rad lateral sway at 0.4 Hz, the walking gait's rhythm.
    fn default() -> Self {
        DriftSetup {
            mock: MockConfig {
                gyro_bias_rad_s: [0.0137, -0.0081, 0.0042],
                gyro_noise_rad_s: 0.005,
                gyro_lsb_rad_s: 0.005,
                accel_noise_m_s2: 0.05,
                sway_roll_rad: 0.05,
                sway_hz: 0.4,
                sway_start_s: 1.0,
                ..MockConfig::default()
            },
            calibration_samples: 1000,
            dt_s: 0.001,
            time_constant_s: 2.0,
        }
    }
}

/// Error of one estimator against the mock's true tilt.
#[derive(Clone, Debug, Serialize)]
pub struct DriftResult {
    /// Estimator.
    pub estimator: &'static str,
    /// |error| at the end (rad), the larger of roll and pitch.
    pub final_error_rad: f64,
    /// Largest |error| over the run (rad).
    pub max_error_rad: f64,
    /// RMS roll error over the run (rad).
    pub rms_error_rad: f64,
}

/// All three estimators over `minutes` of robot time.
#[derive(Clone, Debug, Serialize)]
pub struct DriftReport {
    /// Robot time measured after calibration (s).
    pub seconds: f64,
    /// Results, one per estimator.
    pub results: Vec<DriftResult>,
}

struct Track {
    name: &'static str,
    est: TiltEstimator,
    max: f64,
    sum_sq: f64,
    last: f64,
}

/// Runs the measurement.
pub fn run(minutes: f64, setup: &DriftSetup) -> DriftReport {
    let mut mock = MockBackend::new(&setup.mock, JointAngles::splat(0.0));
    let hold = JointAngles::splat(0.0);
    let mut s = SensorSample::default();
    let mut calib = BiasCalibrator::default();
    let lsb = setup.mock.gyro_lsb_rad_s;
    let mut counts = [0i64; 3];
    for _ in 0..setup.calibration_samples {
        // The mock never fails.
        let _ = mock.read(&mut s);
        calib.add(s.gyro_rad_s);
        for (c, g) in counts.iter_mut().zip(s.gyro_rad_s) {
            *c += if lsb > 0.0 { (g / lsb).round() as i64 } else { 0 };
        }
        let _ = mock.write(&hold, setup.dt_s);
    }
    let n = setup.calibration_samples.max(1) as i64;
    // C-style integer division truncates towards zero, as the original code's integer mean did.
    let int_bias = counts.map(|c| (c / n) as f64 * lsb);
    let mut tracks = [
        ("gyro_float_mean", TiltEstimator::new(TiltFilter::Gyro, calib.mean())),
        ("gyro_integer_mean", TiltEstimator::new(TiltFilter::Gyro, int_bias)),
        (
            "complementary",
            TiltEstimator::new(TiltFilter::Complementary { time_constant_s: setup.time_constant_s }, calib.mean()),
        ),
    ]
    .map(|(name, est)| Track { name, est, max: 0.0, sum_sq: 0.0, last: 0.0 });
    let steps = (minutes * 60.0 / setup.dt_s).round() as u64;
    for _ in 0..steps {
        let _ = mock.read(&mut s);
        let _ = mock.write(&hold, setup.dt_s);
        let truth = mock.true_tilt();
        for t in &mut tracks {
            let e = t.est.update(s.gyro_rad_s, s.accel_m_s2, setup.dt_s);
            let roll_err = e.roll_rad - truth.roll_rad;
            let err = roll_err.abs().max((e.pitch_rad - truth.pitch_rad).abs());
            t.max = t.max.max(err);
            t.sum_sq += roll_err * roll_err;
            t.last = err;
        }
    }
    DriftReport {
        seconds: steps as f64 * setup.dt_s,
        results: tracks
            .iter()
            .map(|t| DriftResult {
                estimator: t.name,
                final_error_rad: t.last,
                max_error_rad: t.max,
                rms_error_rad: (t.sum_sq / steps.max(1) as f64).sqrt(),
            })
            .collect(),
    }
}
