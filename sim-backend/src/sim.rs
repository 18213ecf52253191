//! The simulated HOAP-2: servos, sensors, episodes, over either physics engine.
//!
//! [`Sim::new`] builds the robot in the configured [`crate::engine`], poses it in the start
//! stance (the vendor walk's first pose by default), lets it settle on the ground and keeps that
//! state as the snapshot that [`Sim::reset`] restores by copying it (nothing is rebuilt). Each
//! [`Sim::step`] advances the physics by one step; the servos are PD motors with saturated torque
//! whose set-points follow the commanded targets at no more than 5 rad/s. Sensors are read with
//! [`Sim::sense`]; the true pose, for evaluation only, with [`Sim::truth`]; falls with
//! [`Sim::fall`]. Everything random comes from one seeded generator: the same seed and the same
//! commands give bit-identical runs.

use nalgebra::{UnitQuaternion, Vector3};
use proto::backend::SensorSample;
use proto::msg::{GroundTruth, SensorFrame, ServerState};
use proto::{Joint, JointAngles, MAX_VELOCITY_RAD_S};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::config::{SimConfig, SimConfigError};
use crate::engine::rapier::{RapierEngine, model::ModelError};
use crate::engine::{Engine, EngineKind};

const GRAVITY_M_S2: f64 = 9.81;

/// The vendor walk's first line: the crouched start pose (`config/hoap2/walk.csv`, line 1).
pub const VENDOR_START_LINE: &str =
    "1,2,-2,-3,4178,8357,-4598,-3,18807,-2091,-2090,5222,-2,-3,-4180,-8360,4595,0,-18811,2087,2087,-5228,3,60,R,R,R";

/// The vendor walk's first pose.
pub fn vendor_start_pose() -> JointAngles {
    // The constant above is a valid vendor line (tested).
    *proto::motion::Motion::parse(VENDOR_START_LINE, "vendor start line").expect("valid vendor line").first_pose()
}

/// The simulation could not be made.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A setting is out of range.
    #[error(transparent)]
    Config(#[from] SimConfigError),
    /// The rapier model did not build.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The MuJoCo model did not build.
    #[cfg(feature = "mujoco")]
    #[error(transparent)]
    Mujoco(#[from] crate::engine::mujoco::MujocoError),
    /// The model file named in the configuration cannot be read.
    #[error("cannot read the model file {path}")]
    ModelFile {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The configuration asks for an engine this build does not have.
    #[error("sim.engine = \"mujoco\" needs a build with the `mujoco` feature (see scripts/setup-mujoco.sh)")]
    EngineMissing,
    /// The simulation thread of [`crate::backend::SimBackend`] could not be started.
    #[error("cannot start the simulation thread")]
    Thread(#[source] std::io::Error),
}

/// Why the robot counts as fallen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fall {
    /// The torso tilted beyond the configured angle (rad).
    Tilt(f64),
    /// A part other than a foot touched the ground.
    BodyContact,
}

/// One running simulation of the HOAP-2.
pub struct Sim {
    cfg: SimConfig,
    engine: Box<dyn Engine>,
    targets: JointAngles,
    setpoints: JointAngles,
    start_pose: JointAngles,
    time_s: f64,
    imu_velocity: Vector3<f64>,
    imu_accel_world: Vector3<f64>,
    start_imu_velocity: Vector3<f64>,
    /// The torso's orientation after the last step, and its rate over that step (body frame).
    imu_rotation: UnitQuaternion<f64>,
    imu_rate_body: Vector3<f64>,
    start_imu_rate_body: Vector3<f64>,
    push: Option<([f64; 3], f64)>,
    rng: ChaCha8Rng,
    start_position: [f64; 3],
}

fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    rng.sample(rand_distr::StandardNormal)
}

/// The engine `cfg` asks for, on the model file it names (the shipped one by default).
fn build_engine(cfg: &SimConfig) -> Result<Box<dyn Engine>, SimError> {
    let owned;
    let mjcf = match &cfg.model_file {
        None => crate::engine::HOAP2_MJCF,
        Some(path) => {
            owned = std::fs::read_to_string(path)
                .map_err(|source| SimError::ModelFile { path: path.display().to_string(), source })?;
            owned.as_str()
        }
    };
    match cfg.engine {
        EngineKind::Rapier => Ok(Box::new(RapierEngine::new(mjcf, cfg)?)),
        #[cfg(feature = "mujoco")]
        EngineKind::Mujoco => Ok(Box::new(crate::engine::mujoco::MujocoEngine::new(mjcf, cfg)?)),
        #[cfg(not(feature = "mujoco"))]
        EngineKind::Mujoco => Err(SimError::EngineMissing),
    }
}

impl Sim {
    /// Builds the robot in the vendor walk's start stance.
    pub fn new(cfg: SimConfig) -> Result<Sim, SimError> {
        Sim::with_start_pose(cfg, &vendor_start_pose())
    }

    /// Builds the robot standing in `pose` (clamped into the joint limits), settled on the ground.
    pub fn with_start_pose(cfg: SimConfig, pose: &JointAngles) -> Result<Sim, SimError> {
        cfg.validate()?;
        let mut engine = build_engine(&cfg)?;
        let mut pose = pose.clamped_to_limits();
        for j in Joint::ALL {
            if let Some(angle) = engine.welded_at(j) {
                pose[j] = angle;
            }
        }
        engine.place(&pose);
        let mut sim = Sim {
            rng: ChaCha8Rng::seed_from_u64(cfg.seed),
            cfg,
            engine,
            targets: pose,
            setpoints: pose,
            start_pose: pose,
            time_s: 0.0,
            imu_velocity: Vector3::zeros(),
            imu_accel_world: Vector3::zeros(),
            start_imu_velocity: Vector3::zeros(),
            imu_rotation: UnitQuaternion::identity(),
            imu_rate_body: Vector3::zeros(),
            start_imu_rate_body: Vector3::zeros(),
            push: None,
            start_position: [0.0; 3],
        };
        sim.imu_rotation = sim.engine.torso().rotation;
        let settle_steps = (sim.cfg.settle_s / sim.cfg.step_s()).round() as usize;
        for _ in 0..settle_steps {
            sim.step();
        }
        sim.engine.save_start();
        sim.start_imu_velocity = sim.imu_velocity;
        sim.start_imu_rate_body = sim.imu_rate_body;
        let p = sim.engine.torso().position_m;
        sim.start_position = [p.x, p.y, p.z];
        sim.time_s = 0.0;
        Ok(sim)
    }

    /// The configuration.
    pub fn config(&self) -> &SimConfig {
        &self.cfg
    }

    /// The engine.
    pub fn engine(&self) -> &dyn Engine {
        self.engine.as_ref()
    }

    /// The rapier engine, when that is the one running (for its model's details).
    pub fn rapier(&self) -> Option<&RapierEngine> {
        self.engine.as_any().downcast_ref::<RapierEngine>()
    }

    /// Every robot body's name and pose now.
    pub fn body_poses(&mut self) -> Vec<crate::engine::BodyPose> {
        self.engine.body_poses()
    }

    /// The robot's collision boxes where they are now, for pictures; `None` from engines that
    /// do not expose their geometry (MuJoCo here).
    pub fn link_boxes(&self) -> Option<Vec<crate::engine::LinkBox>> {
        self.rapier().map(RapierEngine::link_boxes)
    }

    /// Total mass of the robot (kg).
    pub fn mass_kg(&self) -> f64 {
        self.engine.mass_kg()
    }

    /// Simulated time since the last reset (s).
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// The physics step (s).
    pub fn step_s(&self) -> f64 {
        self.cfg.step_s()
    }

    /// The pose the robot starts each episode in.
    pub fn start_pose(&self) -> &JointAngles {
        &self.start_pose
    }

    /// Back to the settled start stance, by copying the snapshot.
    pub fn reset(&mut self) {
        self.engine.restore_start();
        self.targets = self.start_pose;
        self.setpoints = self.start_pose;
        self.engine.set_setpoints(&self.setpoints);
        self.imu_velocity = self.start_imu_velocity;
        self.imu_accel_world = Vector3::zeros();
        self.imu_rotation = self.engine.torso().rotation;
        self.imu_rate_body = self.start_imu_rate_body;
        self.push = None;
        self.time_s = 0.0;
    }

    /// Restarts the random generator (IMU noise) from `seed`.
    pub fn reseed(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
    }

    /// The random generator, for callers that draw episode randomness (pushes) from the same seed.
    pub fn rng(&mut self) -> &mut ChaCha8Rng {
        &mut self.rng
    }

    /// New joint targets (clamped into the joint limits). Welded joints ignore theirs.
    pub fn set_targets(&mut self, targets: &JointAngles) {
        self.targets = targets.clamped_to_limits();
    }

    /// The commanded targets.
    pub fn targets(&self) -> &JointAngles {
        &self.targets
    }

    /// Pushes the torso at its centre of mass with `force_n` (world frame) for `duration_s`.
    pub fn push(&mut self, force_n: [f64; 3], duration_s: f64) {
        self.push = Some((force_n, duration_s));
    }

    /// Advances the physics by one step.
    pub fn step(&mut self) {
        let max_step = MAX_VELOCITY_RAD_S * self.cfg.step_s();
        for j in Joint::ALL {
            if self.engine.welded_at(j).is_none() {
                self.setpoints[j] += (self.targets[j] - self.setpoints[j]).clamp(-max_step, max_step);
            }
        }
        self.engine.set_setpoints(&self.setpoints);
        match self.push {
            Some((force, left_s)) if left_s > 0.0 => {
                self.engine.set_torso_force(Some(force));
                self.push = Some((force, left_s - self.cfg.step_s()));
            }
            Some(_) => {
                self.engine.set_torso_force(None);
                self.push = None;
            }
            None => {}
        }
        self.engine.step();
        let torso = self.engine.torso();
        let v = torso.velocity_m_s;
        self.imu_accel_world = (v - self.imu_velocity) / self.engine.step_s();
        self.imu_velocity = v;
        // The gyro's rate is the rotation the torso made over the step, not the engine's
        // angular velocity: rapier corrects contact penetration on positions, so its angular
        // velocity does not integrate to its orientation (docs/decisions.md §44).
        self.imu_rate_body = (self.imu_rotation.inverse() * torso.rotation).scaled_axis() / self.engine.step_s();
        self.imu_rotation = torso.rotation;
        self.time_s += self.cfg.step_s();
    }

    /// A joint's angle and velocity.
    pub fn joint_state(&self, joint: Joint) -> (f64, f64) {
        self.engine.joint_state(joint)
    }

    /// The normal force under each foot (N) over the last step.
    pub fn foot_forces_n(&self) -> [f64; 2] {
        self.engine.foot_forces_n()
    }

    /// Reads every sensor, with the configured IMU bias and noise.
    pub fn sense(&mut self, out: &mut SensorSample) {
        for j in Joint::ALL {
            let (a, v) = self.engine.joint_state(j);
            out.joint_angle_rad[j] = a;
            out.joint_velocity_rad_s[j] = v;
        }
        let (gyro, accel) = self.imu_body();
        let imu = self.cfg.imu;
        for k in 0..3 {
            out.gyro_rad_s[k] = gyro[k] + imu.gyro_bias_rad_s[k] + imu.gyro_noise_rad_s * gaussian(&mut self.rng);
            out.accel_m_s2[k] = accel[k] + imu.accel_noise_m_s2 * gaussian(&mut self.rng);
        }
        out.foot_force_n = self.engine.foot_forces_n();
        out.truth = Some(self.truth());
    }

    /// What the robot-server would report now, with noiseless sensors: joint angles, velocities
    /// and targets, the IMU, foot forces and the truth, stamped with the simulated time, state
    /// `Armed`. The tilt is left upright: it is the estimator's, not the simulation's.
    pub fn frame(&self, seq: u64) -> SensorFrame {
        let mut f = SensorFrame {
            seq,
            time_ns: (self.time_s * 1e9).round() as u64,
            state: ServerState::Armed,
            joint_target_rad: self.targets,
            foot_force_n: self.engine.foot_forces_n(),
            truth: Some(self.truth()),
            ..SensorFrame::default()
        };
        for j in Joint::ALL {
            let (a, v) = self.engine.joint_state(j);
            f.joint_angle_rad[j] = a;
            f.joint_velocity_rad_s[j] = v;
        }
        let (gyro, accel) = self.imu_body();
        f.gyro_rad_s = gyro.into();
        f.accel_m_s2 = accel.into();
        f
    }

    /// What a perfect IMU on the torso reads, in the torso's frame: the rate of the rotation it
    /// made over the last step (rad/s), and the specific force (m/s²).
    fn imu_body(&self) -> (Vector3<f64>, Vector3<f64>) {
        let inv = self.engine.torso().rotation.inverse();
        (self.imu_rate_body, inv * (self.imu_accel_world + Vector3::new(0.0, 0.0, GRAVITY_M_S2)))
    }

    /// The torso's true pose and velocity, relative to where the episode started.
    pub fn truth(&self) -> GroundTruth {
        let torso = self.engine.torso();
        let p = torso.position_m;
        let (roll, pitch, yaw) = torso.rotation.euler_angles();
        GroundTruth {
            position_m: [p.x - self.start_position[0], p.y - self.start_position[1], p.z],
            roll_pitch_yaw_rad: [roll, pitch, yaw],
            velocity_m_s: [torso.velocity_m_s.x, torso.velocity_m_s.y, torso.velocity_m_s.z],
            fallen: self.fall().is_some(),
        }
    }

    /// Whether the robot has fallen, and how.
    pub fn fall(&self) -> Option<Fall> {
        let up = self.engine.torso().rotation * Vector3::z();
        let tilt = up.z.clamp(-1.0, 1.0).acos();
        if tilt > self.cfg.fall_tilt_rad {
            return Some(Fall::Tilt(tilt));
        }
        self.engine.body_touches_ground().then_some(Fall::BodyContact)
    }
}

impl std::fmt::Debug for Sim {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Sim").field("cfg", &self.cfg).field("time_s", &self.time_s).finish_non_exhaustive()
    }
}
