//! The physics engines behind [`crate::Sim`], both built from the one model file
//! `config/hoap2/hoap2.xml`: rapier ([`rapier`], the embedded default, pure Rust) and, with the
//! `mujoco` cargo feature, MuJoCo 3.17 through `mujoco-rs` (`mujoco`, the fast engine for
//! training and cross-checks).
//!
//! An [`Engine`] does only what differs between the two: build the robot with its PD servos,
//! place it, step it, and report joint states, the torso's motion, foot forces and unwanted
//! contacts. Everything both share (the servos' set-point slew, the IMU's bias and noise, pushes,
//! the fall detector, episode time and seeds) lives in [`crate::Sim`], so the two engines differ
//! only in their physics.

pub mod rapier;

#[cfg(feature = "mujoco")]
pub mod mujoco;

use nalgebra::{UnitQuaternion, Vector3};
use proto::{Joint, JointAngles};
use serde::{Deserialize, Serialize};

/// The HOAP-2's MJCF description, as shipped in `config/hoap2/hoap2.xml`.
pub const HOAP2_MJCF: &str = include_str!("../../../config/hoap2/hoap2.xml");

/// Which physics engine steps the robot.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum EngineKind {
    /// rapier3d, pure Rust: the embedded default.
    #[default]
    Rapier,
    /// MuJoCo 3.17 (the `mujoco` cargo feature and its shared library).
    Mujoco,
}

/// A body's pose and motion in the world frame (z up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyState {
    /// Position of the body frame's origin (m).
    pub position_m: Vector3<f64>,
    /// Orientation of the body frame.
    pub rotation: UnitQuaternion<f64>,
    /// Velocity of the body frame's origin (m/s).
    pub velocity_m_s: Vector3<f64>,
    /// Angular velocity (rad/s).
    pub angular_velocity_rad_s: Vector3<f64>,
}

/// A named body's pose in the world frame.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyPose {
    /// The body's name in the model file.
    pub name: String,
    /// Its frame's origin (m).
    pub position_m: Vector3<f64>,
    /// Its frame's orientation.
    pub rotation: UnitQuaternion<f64>,
}

/// One collision box of the robot, where it is now: what a picture of the robot draws.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkBox {
    /// Half its size along its own axes (m).
    pub half_extents_m: Vector3<f64>,
    /// Its centre (m, world frame).
    pub position_m: Vector3<f64>,
    /// Its orientation.
    pub rotation: UnitQuaternion<f64>,
}

/// One physics engine's model of the HOAP-2.
pub trait Engine: Send + std::any::Any {
    /// Which engine this is.
    fn kind(&self) -> EngineKind;

    /// The engine as `Any`, to reach an engine's own details.
    fn as_any(&self) -> &dyn std::any::Any;

    /// The physics step (s).
    fn step_s(&self) -> f64;

    /// Total mass of the robot (kg), added hand mass included.
    fn mass_kg(&self) -> f64;

    /// The angle a joint is welded at, if the model welds it (rapier's reduced model).
    fn welded_at(&self, joint: Joint) -> Option<f64>;

    /// Sets the servos' set-points for the coming steps (already limited in speed by the caller).
    fn set_setpoints(&mut self, setpoints: &JointAngles);

    /// A force on the torso's centre of mass for the coming steps (world frame, N); `None` ends
    /// it.
    fn set_torso_force(&mut self, force_n: Option<[f64; 3]>);

    /// Advances the physics by one step.
    fn step(&mut self);

    /// A joint's angle (rad) and velocity (rad/s).
    fn joint_state(&self, joint: Joint) -> (f64, f64);

    /// The torso's pose and motion; the IMU sits at its origin.
    fn torso(&self) -> BodyState;

    /// The normal force under each foot (`[left, right]`, N) over the last step.
    fn foot_forces_n(&self) -> [f64; 2];

    /// Whether a part other than a foot touches the ground.
    fn body_touches_ground(&self) -> bool;

    /// Every robot body's name (as in the model file) and pose: its frame's origin and
    /// orientation, sorted by name.
    fn body_poses(&mut self) -> Vec<BodyPose>;

    /// Puts the robot in `pose`, upright and at rest, its lowest sole point 0.5 mm above the
    /// ground at the origin.
    fn place(&mut self, pose: &JointAngles);

    /// Keeps the current state as the start of every episode.
    fn save_start(&mut self);

    /// Restores the state kept by [`Engine::save_start`], by copying it.
    fn restore_start(&mut self);
}
