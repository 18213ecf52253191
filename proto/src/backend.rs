//! The one trait every robot backend implements: the mock, the rapier simulation and the real
//! HOAP-2 link.
//!
//! The robot-server's 1 ms loop calls [`Backend::read`] and then [`Backend::write`] once per
//! cycle, from its real-time thread. Implementations must therefore not allocate, lock or log in
//! those two calls, and their errors carry only static text.

use crate::joint::{JointAngles, JointMap};
use crate::msg::{BackendKind, Capabilities, GroundTruth, Push};

/// One reading of the robot's sensors.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SensorSample {
    /// Joint angles (rad).
    pub joint_angle_rad: JointAngles,
    /// Joint velocities (rad/s).
    pub joint_velocity_rad_s: JointMap<f64>,
    /// Trunk gyro in the body frame (rad/s), raw: bias and noise included.
    pub gyro_rad_s: [f64; 3],
    /// Trunk accelerometer in the body frame (m/s², specific force: +9.81 on z at rest).
    pub accel_m_s2: [f64; 3],
    /// Normal force under the `[left, right]` foot (N).
    pub foot_force_n: [f64; 2],
    /// A simulated robot's true torso state, for evaluation only.
    pub truth: Option<GroundTruth>,
}

impl SensorSample {
    /// True when every value is finite.
    pub fn is_finite(&self) -> bool {
        self.joint_angle_rad
            .0
            .iter()
            .chain(&self.joint_velocity_rad_s.0)
            .chain(&self.gyro_rad_s)
            .chain(&self.accel_m_s2)
            .chain(&self.foot_force_n)
            .chain(
                self.truth.iter().flat_map(|t| t.position_m.iter().chain(&t.roll_pitch_yaw_rad).chain(&t.velocity_m_s)),
            )
            .all(|v| v.is_finite())
    }
}

/// A backend operation failed. Static text only, so that it can be raised in the 1 ms loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum BackendError {
    /// The backend cannot do this (e.g. reset a real robot).
    #[error("this backend does not support {0}")]
    Unsupported(&'static str),
    /// Talking to the robot failed.
    #[error("{op} failed (errno {errno})")]
    Io {
        /// The operation.
        op: &'static str,
        /// The OS error number.
        errno: i32,
    },
    /// The backend is in a state it cannot continue from.
    #[error("backend fault: {0}")]
    Fault(&'static str),
}

/// A robot the server can drive.
pub trait Backend: Send {
    /// Which kind of robot this is.
    fn kind(&self) -> BackendKind;

    /// What it supports beyond [`read`](Backend::read) and [`write`](Backend::write).
    fn capabilities(&self) -> Capabilities;

    /// The sensors as they are now.
    fn read(&mut self, out: &mut SensorSample) -> Result<(), BackendError>;

    /// Sends joint targets (already within the joint and speed limits) and lets `dt_s` of robot
    /// time pass: a simulation steps its physics, the real robot only transmits.
    fn write(&mut self, target_rad: &JointAngles, dt_s: f64) -> Result<(), BackendError>;

    /// Puts a simulated robot back in its start stance.
    fn reset(&mut self) -> Result<(), BackendError> {
        Err(BackendError::Unsupported("reset"))
    }

    /// Pushes a simulated robot's torso.
    fn push(&mut self, push: &Push) -> Result<(), BackendError> {
        let _ = push;
        Err(BackendError::Unsupported("push"))
    }
}

impl<B: Backend + ?Sized> Backend for Box<B> {
    fn kind(&self) -> BackendKind {
        (**self).kind()
    }
    fn capabilities(&self) -> Capabilities {
        (**self).capabilities()
    }
    fn read(&mut self, out: &mut SensorSample) -> Result<(), BackendError> {
        (**self).read(out)
    }
    fn write(&mut self, target_rad: &JointAngles, dt_s: f64) -> Result<(), BackendError> {
        (**self).write(target_rad, dt_s)
    }
    fn reset(&mut self) -> Result<(), BackendError> {
        (**self).reset()
    }
    fn push(&mut self, push: &Push) -> Result<(), BackendError> {
        (**self).push(push)
    }
}
