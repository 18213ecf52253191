//! Trunk tilt from the torso gyro, optionally corrected by the accelerometer.
//!
//! The thesis (§4.1.1) integrated the gyro with Euler steps after subtracting a bias measured at
//! start-up, and found that taking that bias as an *integer* mean of the integer sensor counts
//! ruined the estimate while a floating-point mean made it usable. [`BiasCalibrator`] keeps the
//! mean in `f64`. [`TiltEstimator`] then integrates the gyro, either alone ([`TiltFilter::Gyro`],
//! as in the thesis) or with a complementary correction towards the accelerometer's gravity
//! direction ([`TiltFilter::Complementary`]), which bounds the drift that a residual bias causes.
//!
//! The gyro is integrated as a rotation: each sample turns the orientation by the exact rotation
//! of its rate over the sample period (a unit quaternion), and roll and pitch are read from that
//! orientation. Integrating the Euler-angle rates step by step instead, as the thesis wrote it,
//! is exact only in the limit: on a walking robot, whose rates jump at every foot contact and
//! whose heading turns, its errors accumulate. Measured on the simulated HOAP-2 with a perfect
//! gyro, 160 s at 150%: the Euler-rate estimate was up to 0.59 rad off the true roll, the
//! rotation 0.0001 rad (`docs/decisions.md` §44).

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
    /// The orientation of the torso in a world frame of its own (gravity along −z).
    orientation: Quaternion,
}

impl TiltEstimator {
    /// An estimator starting upright with the given gyro bias.
    pub fn new(filter: TiltFilter, bias_rad_s: [f64; 3]) -> Self {
        TiltEstimator { filter, bias_rad_s, orientation: Quaternion::IDENTITY }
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
        let (roll_rad, pitch_rad, _) = self.orientation.roll_pitch_yaw();
        Tilt { roll_rad, pitch_rad }
    }

    /// Sets the estimate, e.g. to upright after a reset (the heading is kept).
    pub fn set_tilt(&mut self, tilt: Tilt) {
        let (_, _, yaw) = self.orientation.roll_pitch_yaw();
        self.orientation = Quaternion::from_roll_pitch_yaw(tilt.roll_rad, tilt.pitch_rad, yaw);
    }

    /// Advances the estimate by `dt_s` with one gyro and accelerometer sample.
    pub fn update(&mut self, gyro_rad_s: [f64; 3], accel_m_s2: [f64; 3], dt_s: f64) -> Tilt {
        let rate = [0, 1, 2].map(|k| gyro_rad_s[k] - self.bias_rad_s[k]);
        // Body rates: the step's rotation composes on the right.
        self.orientation = self.orientation.mul(&Quaternion::from_rotation_vector(rate.map(|w| w * dt_s)));
        if let TiltFilter::Complementary { time_constant_s } = self.filter
            && let Some(measured) = accel_tilt(accel_m_s2)
        {
            let k = dt_s / (time_constant_s + dt_s);
            let (roll, pitch, yaw) = self.orientation.roll_pitch_yaw();
            self.orientation = Quaternion::from_roll_pitch_yaw(
                roll + k * (measured.roll_rad - roll),
                pitch + k * (measured.pitch_rad - pitch),
                yaw,
            );
        }
        self.tilt()
    }
}

/// A unit quaternion `w + xi + yj + zk`: the few operations the estimator needs.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Quaternion {
    w: f64,
    x: f64,
    y: f64,
    z: f64,
}

impl Quaternion {
    const IDENTITY: Quaternion = Quaternion { w: 1.0, x: 0.0, y: 0.0, z: 0.0 };

    /// The rotation by `|v|` radians about `v`.
    fn from_rotation_vector(v: [f64; 3]) -> Quaternion {
        let angle = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        // sin(a/2)/a, with its series below where the division loses precision.
        let s = if angle < 1e-6 { 0.5 - angle * angle / 48.0 } else { (0.5 * angle).sin() / angle };
        Quaternion { w: (0.5 * angle).cos(), x: v[0] * s, y: v[1] * s, z: v[2] * s }
    }

    /// Rz(yaw) · Ry(pitch) · Rx(roll): the Euler convention of [`Tilt`].
    fn from_roll_pitch_yaw(roll: f64, pitch: f64, yaw: f64) -> Quaternion {
        let (sr, cr) = (0.5 * roll).sin_cos();
        let (sp, cp) = (0.5 * pitch).sin_cos();
        let (sy, cy) = (0.5 * yaw).sin_cos();
        Quaternion {
            w: cr * cp * cy + sr * sp * sy,
            x: sr * cp * cy - cr * sp * sy,
            y: cr * sp * cy + sr * cp * sy,
            z: cr * cp * sy - sr * sp * cy,
        }
    }

    /// The Hamilton product `self · o`, renormalised so that rounding never accumulates.
    fn mul(&self, o: &Quaternion) -> Quaternion {
        let q = Quaternion {
            w: self.w * o.w - self.x * o.x - self.y * o.y - self.z * o.z,
            x: self.w * o.x + self.x * o.w + self.y * o.z - self.z * o.y,
            y: self.w * o.y - self.x * o.z + self.y * o.w + self.z * o.x,
            z: self.w * o.z + self.x * o.y - self.y * o.x + self.z * o.w,
        };
        let n = (q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z).sqrt();
        Quaternion { w: q.w / n, x: q.x / n, y: q.y / n, z: q.z / n }
    }

    /// Roll, pitch and yaw (rad) of [`Self::from_roll_pitch_yaw`]; pitch within ±π/2.
    fn roll_pitch_yaw(&self) -> (f64, f64, f64) {
        let Quaternion { w, x, y, z } = *self;
        let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
        let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
        let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
        (roll, pitch, yaw)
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

    /// Rodrigues' formula: the rotation matrix of `|v|` radians about `v`.
    fn rotation_matrix(v: [f64; 3]) -> [[f64; 3]; 3] {
        let a = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        let [x, y, z] = v.map(|c| c / a);
        let (s, c) = a.sin_cos();
        let t = 1.0 - c;
        [
            [c + x * x * t, x * y * t - z * s, x * z * t + y * s],
            [y * x * t + z * s, c + y * y * t, y * z * t - x * s],
            [z * x * t - y * s, z * y * t + x * s, c + z * z * t],
        ]
    }

    fn matmul(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
        let mut m = [[0.0; 3]; 3];
        for (i, row) in m.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = (0..3).map(|k| a[i][k] * b[k][j]).sum();
            }
        }
        m
    }

    #[test]
    fn jumping_rates_and_a_turning_heading_integrate_as_the_rotations_they_are() {
        // A walking robot's gyro: rates that jump every sample (contacts, ±3 rad/s) on top of a
        // sway, a pitch oscillation and a steady turn, for 60 s at 1 kHz. A simulator moves the
        // body by exactly these per-sample rotations; the estimate must follow them. Euler-angle
        // rate integration, the thesis's, ends 0.012 rad off in roll and 0.013 rad in pitch.
        let mut e = TiltEstimator::new(TiltFilter::Gyro, [0.0; 3]);
        let mut r = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut jitter = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed as f64 / u64::MAX as f64 - 0.5) * 6.0
        };
        let dt = 0.001;
        for k in 0..60_000 {
            let t = f64::from(k) * dt;
            let w = [
                0.3 * (2.0 * std::f64::consts::PI * t).cos() + jitter(),
                0.2 * (4.0 * std::f64::consts::PI * t).sin() + jitter(),
                0.05 + jitter(),
            ];
            r = matmul(&r, &rotation_matrix(w.map(|c| c * dt)));
            e.update(w, [0.0, 0.0, GRAVITY_M_S2], dt);
        }
        // Roll and pitch of R = Rz·Ry·Rx.
        let roll = r[2][1].atan2(r[2][2]);
        let pitch = (-r[2][0]).asin();
        let tilt = e.tilt();
        assert!((tilt.roll_rad - roll).abs() < 1e-9, "roll {} against {roll}", tilt.roll_rad);
        assert!((tilt.pitch_rad - pitch).abs() < 1e-9, "pitch {} against {pitch}", tilt.pitch_rad);
    }

    #[test]
    fn set_tilt_reads_back() {
        let mut e = TiltEstimator::new(TiltFilter::Gyro, [0.0; 3]);
        e.update([0.0, 0.0, 1.0], [0.0; 3], 0.5);
        e.set_tilt(Tilt { roll_rad: 0.2, pitch_rad: -0.3 });
        let t = e.tilt();
        assert!((t.roll_rad - 0.2).abs() < 1e-12 && (t.pitch_rad + 0.3).abs() < 1e-12);
    }
}
