//! The upper body's lateral velocity from what the robot senses: the joint angles, the
//! estimated tilt and the foot forces (no sensor on the HOAP-2 measures the velocity itself).
//!
//! Forward kinematics over the model file places both feet relative to the torso, in a frame
//! that turns with the torso's estimated roll and pitch but not its heading (nothing senses the
//! heading). The foot bearing more weight is taken to stand still, so the torso moves as minus
//! that foot's motion in this frame. The velocity is that motion's change between two samples,
//! taken with the same foot at both, through a first-order low pass whose time constant the
//! task sets to zero (a filter only lagged the estimate). Its lateral component is
//! across the robot's heading; the simulator's truth gives the world's y, which differs from it
//! by the heading's turn.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use proto::JointAngles;
use sim_backend::kinematics::Kinematics;

/// The model's foot bodies, `[left, right]`.
const FEET: [&str; 2] = ["lleg_foot", "rleg_foot"];

/// The low pass's time constant the balance task uses (s), chosen by measurement
/// (`docs/decisions.md` §48).
pub const TIME_CONSTANT_S: f64 = 0.0;

/// One sensor reading the estimator needs.
#[derive(Clone, Copy, Debug)]
pub struct VelocityInput<'a> {
    /// When it was taken (s, any origin, increasing).
    pub time_s: f64,
    /// Measured joint angles.
    pub joint_angle_rad: &'a JointAngles,
    /// Estimated torso roll (rad).
    pub roll_rad: f64,
    /// Estimated torso pitch (rad).
    pub pitch_rad: f64,
    /// Normal force under `[left, right]` foot (N).
    pub foot_force_n: [f64; 2],
}

/// Estimates the torso's velocity over the ground from a stance foot's kinematics.
#[derive(Clone, Debug)]
pub struct VelocityEstimator {
    kinematics: Kinematics,
    feet: [usize; 2],
    time_constant_s: f64,
    /// The last sample: its time and both feet relative to the torso (m).
    last: Option<(f64, [Vector3<f64>; 2])>,
    velocity_m_s: Vector3<f64>,
}

impl VelocityEstimator {
    /// An estimator over the shipped model's kinematics, filtering with `time_constant_s`
    /// (0: no filter).
    pub fn hoap2(time_constant_s: f64) -> VelocityEstimator {
        let kinematics = Kinematics::hoap2();
        // The shipped model is compiled in and has both feet; a test builds the estimator.
        #[allow(clippy::expect_used)]
        let feet = FEET.map(|n| kinematics.body_index(n).expect("the shipped model's feet"));
        VelocityEstimator {
            kinematics,
            feet,
            time_constant_s: time_constant_s.max(0.0),
            last: None,
            velocity_m_s: Vector3::zeros(),
        }
    }

    /// Forgets the past: the next sample starts from rest.
    pub fn reset(&mut self) {
        self.last = None;
        self.velocity_m_s = Vector3::zeros();
    }

    /// Takes one sample; returns the lateral velocity (m/s, positive to the robot's left).
    pub fn update(&mut self, input: &VelocityInput) -> f64 {
        let level = Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_euler_angles(input.roll_rad, input.pitch_rad, 0.0),
        );
        let feet = self.feet.map(|f| self.kinematics.body_frame(f, &level, input.joint_angle_rad).translation.vector);
        if let Some((t, before)) = self.last {
            let dt = input.time_s - t;
            if dt > 0.0 {
                let stance = if input.foot_force_n[0] >= input.foot_force_n[1] { 0 } else { 1 };
                let raw = -(feet[stance] - before[stance]) / dt;
                let k = dt / (self.time_constant_s + dt);
                self.velocity_m_s += k * (raw - self.velocity_m_s);
            }
        }
        self.last = Some((input.time_s, feet));
        self.velocity_m_s.y
    }

    /// The lateral velocity now (m/s).
    pub fn lateral_m_s(&self) -> f64 {
        self.velocity_m_s.y
    }

    /// The velocity in the heading frame (m/s): forward, lateral, up.
    pub fn velocity_m_s(&self) -> Vector3<f64> {
        self.velocity_m_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(t: f64, angles: &JointAngles, roll: f64, forces: [f64; 2]) -> VelocityInput<'_> {
        VelocityInput { time_s: t, joint_angle_rad: angles, roll_rad: roll, pitch_rad: 0.0, foot_force_n: forces }
    }

    #[test]
    fn a_robot_standing_still_does_not_move() {
        let angles = JointAngles::default();
        let mut e = VelocityEstimator::hoap2(0.0);
        for k in 0..10 {
            e.update(&input(f64::from(k) * 0.008, &angles, 0.01, [60.0, 60.0]));
        }
        assert_eq!(e.velocity_m_s(), Vector3::zeros());
    }

    #[test]
    fn a_rigid_robot_rolling_on_its_foot_moves_as_an_inverted_pendulum() {
        // Joints fixed, the whole robot rolling about the left foot at ω: the torso moves
        // sideways at h·ω, h the torso's height above the foot body (closed form, small angles).
        let angles = JointAngles::default();
        let e0 = VelocityEstimator::hoap2(0.0);
        let foot = e0.kinematics.body_frame(e0.feet[0], &Isometry3::identity(), &angles).translation.vector;
        let h = -foot.z;
        assert!(h > 0.2 && h < 0.4, "torso {h} m above the foot");
        let omega = 0.5;
        let mut e = VelocityEstimator::hoap2(0.0);
        let mut v = 0.0;
        for k in 0..3 {
            let t = f64::from(k) * 0.001;
            v = e.update(&input(t, &angles, omega * t, [100.0, 0.0]));
        }
        // Positive roll, right side down: the torso moves to the right, −y.
        assert!((v + h * omega).abs() < 0.01 * h * omega, "v {v} m/s, h·ω {}", h * omega);
    }
}
