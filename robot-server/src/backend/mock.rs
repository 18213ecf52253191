//! The mock backend: the server's test double, like ros2_control's mock components.
//!
//! Joints follow their targets with a first-order servo lag. The IMU reports a synthetic trunk
//! that sways in roll like an inverted pendulum (0.3 m high) about the feet, with a constant
//! gyro bias, white noise on gyro and accelerometer, and optional gyro quantisation. Each foot
//! carries half the robot's weight. All noise comes from a seeded ChaCha8 generator.

use proto::backend::{Backend, BackendError, SensorSample};
use proto::msg::{BackendKind, Capabilities, Tilt};
use proto::tilt::GRAVITY_M_S2;
use proto::{Joint, JointAngles, JointMap};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::config::MockConfig;

/// HOAP-2 total mass (kg), hoap2-model.md §4.
const MASS_KG: f64 = 7.16;
/// Height of the synthetic sway's trunk above its pivot (m).
const SWAY_HEIGHT_M: f64 = 0.3;

/// Servo-lag joints and a synthetic IMU.
pub struct MockBackend {
    cfg: MockConfig,
    initial: JointAngles,
    angle: JointAngles,
    velocity: JointMap<f64>,
    target: JointAngles,
    time_s: f64,
    rng: ChaCha8Rng,
}

impl MockBackend {
    /// A mock standing at `initial` (clamped into the joint limits).
    pub fn new(cfg: &MockConfig, initial: JointAngles) -> Self {
        let initial = initial.clamped_to_limits();
        MockBackend {
            cfg: cfg.clone(),
            initial,
            angle: initial,
            velocity: JointMap::splat(0.0),
            target: initial,
            time_s: 0.0,
            rng: ChaCha8Rng::seed_from_u64(cfg.seed),
        }
    }

    /// Robot time elapsed (s).
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// The trunk's true tilt, for judging estimators.
    pub fn true_tilt(&self) -> Tilt {
        Tilt { roll_rad: self.sway().0, pitch_rad: 0.0 }
    }

    /// The targets last written.
    pub fn target(&self) -> &JointAngles {
        &self.target
    }

    /// Roll angle, rate and acceleration of the synthetic sway.
    fn sway(&self) -> (f64, f64, f64) {
        let t = self.time_s - self.cfg.sway_start_s;
        if t <= 0.0 {
            return (0.0, 0.0, 0.0);
        }
        let w = 2.0 * std::f64::consts::PI * self.cfg.sway_hz;
        let (s, c) = (w * t).sin_cos();
        let a = self.cfg.sway_roll_rad;
        (a * s, a * w * c, -a * w * w * s)
    }

    /// A standard normal sample.
    fn gaussian(&mut self) -> f64 {
        self.rng.sample(rand_distr::StandardNormal)
    }
}

impl Backend for MockBackend {
    fn kind(&self) -> BackendKind {
        BackendKind::Mock
    }

    fn capabilities(&self) -> Capabilities {
        Capabilities { reset: true, push: false }
    }

    fn read(&mut self, out: &mut SensorSample) -> Result<(), BackendError> {
        let (roll, roll_rate, roll_acc) = self.sway();
        out.joint_angle_rad = self.angle;
        out.joint_velocity_rad_s = self.velocity;
        let lsb = self.cfg.gyro_lsb_rad_s;
        let true_rate = [roll_rate, 0.0, 0.0];
        for (axis, rate) in true_rate.iter().enumerate() {
            let g = rate + self.cfg.gyro_bias_rad_s[axis] + self.cfg.gyro_noise_rad_s * self.gaussian();
            out.gyro_rad_s[axis] = if lsb > 0.0 { (g / lsb).round() * lsb } else { g };
        }
        // Specific force of a trunk swaying about the feet: gravity plus the sway's own
        // tangential and centripetal accelerations.
        let ideal = [
            0.0,
            GRAVITY_M_S2 * roll.sin() - SWAY_HEIGHT_M * roll_acc,
            GRAVITY_M_S2 * roll.cos() - SWAY_HEIGHT_M * roll_rate * roll_rate,
        ];
        for (axis, f) in ideal.iter().enumerate() {
            out.accel_m_s2[axis] = f + self.cfg.accel_noise_m_s2 * self.gaussian();
        }
        out.foot_force_n = [0.5 * MASS_KG * GRAVITY_M_S2; 2];
        Ok(())
    }

    fn write(&mut self, target_rad: &JointAngles, dt_s: f64) -> Result<(), BackendError> {
        self.target = *target_rad;
        let tau_s = self.cfg.servo_time_constant_ms * 1e-3;
        let alpha = if tau_s > 0.0 { 1.0 - (-dt_s / tau_s).exp() } else { 1.0 };
        for j in Joint::ALL {
            let step = (self.target[j] - self.angle[j]) * alpha;
            self.angle[j] += step;
            self.velocity[j] = if dt_s > 0.0 { step / dt_s } else { 0.0 };
        }
        self.time_s += dt_s;
        Ok(())
    }

    fn reset(&mut self) -> Result<(), BackendError> {
        self.angle = self.initial;
        self.target = self.initial;
        self.velocity = JointMap::splat(0.0);
        self.time_s = 0.0;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quiet() -> MockConfig {
        MockConfig { gyro_noise_rad_s: 0.0, accel_noise_m_s2: 0.0, gyro_bias_rad_s: [0.0; 3], ..MockConfig::default() }
    }

    #[test]
    fn joints_follow_with_a_first_order_lag() {
        let cfg = MockConfig { servo_time_constant_ms: 10.0, ..quiet() };
        let mut m = MockBackend::new(&cfg, JointAngles::splat(0.0));
        let mut target = JointAngles::splat(0.0);
        target[Joint::LlegJoint4] = 1.0;
        for _ in 0..10 {
            m.write(&target, 0.001).expect("mock write");
        }
        let mut s = SensorSample::default();
        m.read(&mut s).expect("mock read");
        // After one time constant a first-order lag has covered 1 − e⁻¹ of the step.
        assert!((s.joint_angle_rad[Joint::LlegJoint4] - (1.0 - (-1.0f64).exp())).abs() < 1e-9);
        assert!(s.joint_velocity_rad_s[Joint::LlegJoint4] > 0.0);
    }

    #[test]
    fn imu_is_gravity_plus_bias_at_rest_and_noise_is_seeded() {
        let cfg =
            MockConfig { gyro_bias_rad_s: [0.01, 0.0, 0.0], gyro_noise_rad_s: 0.0, accel_noise_m_s2: 0.0, ..quiet() };
        let mut m = MockBackend::new(&cfg, JointAngles::splat(0.0));
        let mut s = SensorSample::default();
        m.read(&mut s).expect("read");
        assert_eq!(s.gyro_rad_s, [0.01, 0.0, 0.0]);
        assert_eq!(s.accel_m_s2, [0.0, 0.0, GRAVITY_M_S2]);
        let noisy = MockConfig::default();
        let (mut a, mut b) =
            (MockBackend::new(&noisy, JointAngles::splat(0.0)), MockBackend::new(&noisy, JointAngles::splat(0.0)));
        let (mut sa, mut sb) = (SensorSample::default(), SensorSample::default());
        for _ in 0..100 {
            a.read(&mut sa).expect("read");
            b.read(&mut sb).expect("read");
            assert_eq!(sa, sb);
        }
    }

    #[test]
    fn quantised_gyro_reads_whole_counts() {
        let cfg = MockConfig { gyro_lsb_rad_s: 0.01, ..MockConfig::default() };
        let mut m = MockBackend::new(&cfg, JointAngles::splat(0.0));
        let mut s = SensorSample::default();
        for _ in 0..100 {
            m.read(&mut s).expect("read");
            for g in s.gyro_rad_s {
                let counts = g / 0.01;
                assert!((counts - counts.round()).abs() < 1e-9);
            }
        }
    }
}
