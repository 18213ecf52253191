//! Trunk tilt from the torso gyro, optionally corrected by the accelerometer.
//!
//! The thesis (§4.1.1) integrated the gyro with Euler steps after subtracting a bias measured at
//! start-up, and found that taking that bias as an *integer* mean of the integer sensor counts
//! ruined the estimate while a floating-point mean made it usable. [`BiasCalibrator`] keeps the
//! mean in `f64`. [`TiltEstimator`] then integrates the Euler-angle rates (roll about +x, pitch
//! about +y) either from the gyro alone ([`TiltFilter::Gyro`], as in the thesis) or with a
//! complementary correction towards the accelerometer's gravity direction
//! ([`TiltFilter::Complementary`]), which bounds the drift that a residual bias causes.

use serde::{Deserialize, Serialize};

use crate::msg::Tilt;

/// Standard gravity (m/s²).
pub const GRAVITY_M_S2: f64 = 9.81;

/// Running floating-point mean of gyro readings taken while the robot holds still.
#[derive(Clone, Copy, Debug, Default)]
pub struct BiasCalibrator {
    sum: [f64; 3],
    count: u64,
}

impl BiasCalibrator {
    /// Adds one reading (rad/s).
    pub fn add(&mut self, gyro_rad_s: [f64; 3]) {
        for (s, g) in self.sum.iter_mut().zip(gyro_rad_s) {
            *s += g;
        }
        self.count += 1;
    }

    /// Readings added so far.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The mean reading: the bias (zero before any reading).
    pub fn mean(&self) -> [f64; 3] {
        if self.count == 0 {
            return [0.0; 3];
        }
        let n = self.count as f64;
        self.sum.map(|s| s / n)
    }
}

/// How the tilt is estimated.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TiltFilter {
    /// Euler integration of the bias-corrected gyro only (the thesis's method).
    Gyro,
    /// Gyro integration pulled towards the accelerometer's tilt with the given time constant.
    Complementary {
        /// Time constant of the accelerometer correction (s); longer trusts the gyro more.
        time_constant_s: f64,
    },
}

impl TiltFilter {
    /// Checks the filter's parameters.
    pub fn validate(&self) -> Result<(), String> {
        match *self {
            TiltFilter::Gyro => Ok(()),
            TiltFilter::Complementary { time_constant_s } if time_constant_s.is_finite() && time_constant_s > 0.0 => {
                Ok(())
            }
            TiltFilter::Complementary { time_constant_s } => {
                Err(format!("time_constant_s must be a positive number of seconds, got {time_constant_s}"))
            }
        }
    }
}

/// Roll and pitch that the accelerometer's specific force implies, if it is near 1 g.
pub fn accel_tilt(accel_m_s2: [f64; 3]) -> Option<Tilt> {
    let [x, y, z] = accel_m_s2;
    let norm = (x * x + y * y + z * z).sqrt();
    // Far from 1 g the robot is accelerating and the reading says little about gravity.
    if !(0.8 * GRAVITY_M_S2..=1.2 * GRAVITY_M_S2).contains(&norm) {
        return None;
    }
    Some(Tilt { roll_rad: y.atan2(z), pitch_rad: (-x).atan2((y * y + z * z).sqrt()) })
}

/// Integrates the trunk tilt, one sensor sample at a time. Allocation-free.
#[derive(Clone, Copy, Debug)]
pub struct TiltEstimator {
    filter: TiltFilter,
    bias_rad_s: [f64; 3],
    tilt: Tilt,
}

impl TiltEstimator {
    /// An estimator starting upright with the given gyro bias.
    pub fn new(filter: TiltFilter, bias_rad_s: [f64; 3]) -> Self {
        TiltEstimator { filter, bias_rad_s, tilt: Tilt::default() }
    }

    /// The bias subtracted from every gyro reading.
    pub fn bias(&self) -> [f64; 3] {
        self.bias_rad_s
    }

    /// Replaces the bias (after a new calibration).
    pub fn set_bias(&mut self, bias_rad_s: [f64; 3]) {
        self.bias_rad_s = bias_rad_s;
    }

    /// The current estimate.
    pub fn tilt(&self) -> Tilt {
        self.tilt
    }

    /// Sets the estimate, e.g. to upright after a reset.
    pub fn set_tilt(&mut self, tilt: Tilt) {
        self.tilt = tilt;
    }

    /// Advances the estimate by `dt_s` with one gyro and accelerometer sample.
    pub fn update(&mut self, gyro_rad_s: [f64; 3], accel_m_s2: [f64; 3], dt_s: f64) -> Tilt {
        let p = gyro_rad_s[0] - self.bias_rad_s[0];
        let q = gyro_rad_s[1] - self.bias_rad_s[1];
        let r = gyro_rad_s[2] - self.bias_rad_s[2];
        let (sin_roll, cos_roll) = self.tilt.roll_rad.sin_cos();
        // Euler-angle kinematics (roll, then pitch); tan(pitch) is bounded well before ±90°.
        let tan_pitch = self.tilt.pitch_rad.clamp(-1.5, 1.5).tan();
        let roll_rate = p + (q * sin_roll + r * cos_roll) * tan_pitch;
        let pitch_rate = q * cos_roll - r * sin_roll;
        self.tilt.roll_rad += roll_rate * dt_s;
        self.tilt.pitch_rad += pitch_rate * dt_s;
        if let TiltFilter::Complementary { time_constant_s } = self.filter
            && let Some(measured) = accel_tilt(accel_m_s2)
        {
            let k = dt_s / (time_constant_s + dt_s);
            self.tilt.roll_rad += k * (measured.roll_rad - self.tilt.roll_rad);
            self.tilt.pitch_rad += k * (measured.pitch_rad - self.tilt.pitch_rad);
        }
        self.tilt
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn upright_accel(roll: f64, pitch: f64) -> [f64; 3] {
        [-GRAVITY_M_S2 * pitch.sin(), GRAVITY_M_S2 * roll.sin() * pitch.cos(), GRAVITY_M_S2 * roll.cos() * pitch.cos()]
    }

    #[test]
    fn bias_mean_is_floating_point() {
        let mut c = BiasCalibrator::default();
        for i in 0..3 {
            c.add([f64::from(i), 1.0, -0.25]);
        }
        assert_eq!(c.count(), 3);
        assert_eq!(c.mean(), [1.0, 1.0, -0.25]);
        assert_eq!(BiasCalibrator::default().mean(), [0.0; 3]);
    }

    #[test]
    fn accelerometer_tilt_inverts_the_gravity_model() {
        for (roll, pitch) in [(0.0, 0.0), (0.2, -0.1), (-0.4, 0.3)] {
            let t = accel_tilt(upright_accel(roll, pitch)).expect("1 g");
            assert!((t.roll_rad - roll).abs() < 1e-12);
            assert!((t.pitch_rad - pitch).abs() < 1e-12);
        }
        assert_eq!(accel_tilt([0.0, 0.0, 3.0]), None);
    }

    #[test]
    fn constant_roll_rate_integrates_exactly() {
        let mut e = TiltEstimator::new(TiltFilter::Gyro, [0.01, 0.0, 0.0]);
        for _ in 0..1000 {
            e.update([0.51, 0.0, 0.0], [0.0, 0.0, GRAVITY_M_S2], 0.001);
        }
        // (0.51 − 0.01 bias) rad/s for 1 s.
        assert!((e.tilt().roll_rad - 0.5).abs() < 1e-9);
        assert_eq!(e.tilt().pitch_rad, 0.0);
    }

    #[test]
    fn complementary_filter_converges_to_the_accelerometer() {
        let mut e = TiltEstimator::new(TiltFilter::Complementary { time_constant_s: 0.5 }, [0.0; 3]);
        for _ in 0..5000 {
            e.update([0.0; 3], upright_accel(0.1, -0.05), 0.001);
        }
        // Five seconds are ten time constants: e^-10 of the initial error is left.
        assert!((e.tilt().roll_rad - 0.1).abs() < 1e-5);
        assert!((e.tilt().pitch_rad + 0.05).abs() < 1e-5);
        assert!(TiltFilter::Complementary { time_constant_s: 0.0 }.validate().is_err());
    }
}
