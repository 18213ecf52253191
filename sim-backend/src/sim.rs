//! The simulated HOAP-2: servos, sensors, episodes.
//!
//! [`Sim::new`] builds the robot, poses it in the start stance (the vendor walk's first pose by
//! default), lets it settle on the ground and keeps that state as the snapshot that
//! [`Sim::reset`] restores by copying the physics sets (nothing is rebuilt). Each
//! [`Sim::step`] advances the physics by one step; the servos are PD motors with saturated torque
//! whose set-points follow the commanded targets at no more than 5 rad/s. Sensors are read with
//! [`Sim::sense`]; the true pose, for evaluation only, with [`Sim::truth`]; falls with
//! [`Sim::fall`]. Everything random comes from one seeded generator: the same seed and the same
//! commands give bit-identical runs.

use proto::backend::SensorSample;
use proto::msg::GroundTruth;
use proto::{Joint, JointAngles, MAX_VELOCITY_RAD_S};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::*;

use crate::config::{SimConfig, SimConfigError};
use crate::model::{self, JointHandle, ModelError, PhysicsState, RobotHandles};

const GRAVITY_M_S2: f64 = 9.81;
/// A collider this close to the ground (m) touches it; the solver's speculative contacts reach
/// further than that.
const TOUCH_DISTANCE_M: Real = 0.001;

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
    /// The model did not build.
    #[error(transparent)]
    Model(#[from] ModelError),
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
    state: PhysicsState,
    start: PhysicsState,
    pipeline: PhysicsPipeline,
    params: IntegrationParameters,
    robot: RobotHandles,
    targets: JointAngles,
    setpoints: JointAngles,
    start_pose: JointAngles,
    time_s: f64,
    imu_velocity: Vector,
    imu_accel_world: Vector,
    start_imu_velocity: Vector,
    push: Option<([f64; 3], f64)>,
    rng: ChaCha8Rng,
    start_position: [f64; 3],
}

fn to_f64(v: Vector) -> [f64; 3] {
    [f64::from(v.x), f64::from(v.y), f64::from(v.z)]
}

/// `angle` in (−π, π].
fn wrap_angle(angle: f64) -> f64 {
    let a = angle.rem_euclid(2.0 * std::f64::consts::PI);
    if a > std::f64::consts::PI { a - 2.0 * std::f64::consts::PI } else { a }
}

fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    rng.sample(rand_distr::StandardNormal)
}

impl Sim {
    /// Builds the robot in the vendor walk's start stance.
    pub fn new(cfg: SimConfig) -> Result<Sim, SimError> {
        Sim::with_start_pose(cfg, &vendor_start_pose())
    }

    /// Builds the robot standing in `pose` (clamped into the joint limits), settled on the ground.
    pub fn with_start_pose(cfg: SimConfig, pose: &JointAngles) -> Result<Sim, SimError> {
        cfg.validate()?;
        let (state, robot) = model::build(cfg.model, cfg.joints, &cfg.perturbation)?;
        let mut params = IntegrationParameters { dt: cfg.step_s() as Real, ..IntegrationParameters::default() };
        params.num_solver_iterations = cfg.solver_iterations;
        // Friction also in the stabilisation pass: without it the standing robot creeps in yaw
        // (−0.02 rad in 5 s) and the 100% walk curves 0.78 m to the right (docs/decisions.md).
        params.friction_in_bias_pass = true;
        let mut pose = pose.clamped_to_limits();
        for j in Joint::ALL {
            if robot.joints[j].is_none() {
                pose[j] = robot.welded_at[j];
            }
        }
        let mut sim = Sim {
            rng: ChaCha8Rng::seed_from_u64(cfg.seed),
            cfg,
            start: PhysicsState::default(),
            state,
            pipeline: PhysicsPipeline::new(),
            params,
            robot,
            targets: pose,
            setpoints: pose,
            start_pose: pose,
            time_s: 0.0,
            imu_velocity: Vector::ZERO,
            imu_accel_world: Vector::ZERO,
            start_imu_velocity: Vector::ZERO,
            push: None,
            start_position: [0.0; 3],
        };
        sim.configure_servos();
        sim.place(&pose);
        let settle_steps = (sim.cfg.settle_s / sim.cfg.step_s()).round() as usize;
        for _ in 0..settle_steps {
            sim.step();
        }
        sim.start = sim.state.clone();
        sim.start_imu_velocity = sim.imu_velocity;
        sim.start_position = to_f64(sim.state.bodies[sim.robot.torso].translation());
        sim.time_s = 0.0;
        Ok(sim)
    }

    /// The configuration.
    pub fn config(&self) -> &SimConfig {
        &self.cfg
    }

    /// Handles into the physics sets.
    pub fn robot(&self) -> &RobotHandles {
        &self.robot
    }

    /// The physics state (read only).
    pub fn state(&self) -> &PhysicsState {
        &self.state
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

    /// Back to the settled start stance, by copying the snapshot's physics sets.
    pub fn reset(&mut self) {
        self.state.clone_from(&self.start);
        self.after_restore();
    }

    fn after_restore(&mut self) {
        self.targets = self.start_pose;
        self.setpoints = self.start_pose;
        self.imu_velocity = self.start_imu_velocity;
        self.imu_accel_world = Vector::ZERO;
        self.push = None;
        self.time_s = 0.0;
        self.configure_servos();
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

    fn configure_servos(&mut self) {
        let s = self.cfg.servo;
        for j in Joint::ALL {
            let target = self.setpoints[j] as Real;
            match self.robot.joints[j] {
                Some(JointHandle::Multibody(h)) => {
                    if let Some((mb, link)) = self.state.multibody_joints.get_mut(h)
                        && let Some(l) = mb.link_mut(link)
                    {
                        let d = &mut l.joint.data;
                        d.set_motor_model(JointAxis::AngX, MotorModel::ForceBased);
                        d.set_motor(JointAxis::AngX, target, 0.0, s.kp_nm_per_rad as Real, s.kv_nm_s_per_rad as Real);
                        d.set_motor_max_force(JointAxis::AngX, s.max_torque_nm as Real);
                    }
                }
                Some(JointHandle::Impulse { joint, .. }) => {
                    if let Some(ij) = self.state.impulse_joints.get_mut(joint, false) {
                        let d = &mut ij.data;
                        d.set_motor_model(JointAxis::AngX, MotorModel::ForceBased);
                        d.set_motor(JointAxis::AngX, target, 0.0, s.kp_nm_per_rad as Real, s.kv_nm_s_per_rad as Real);
                        d.set_motor_max_force(JointAxis::AngX, s.max_torque_nm as Real);
                    }
                }
                None => {}
            }
        }
    }

    fn update_setpoints(&mut self) {
        let max_step = MAX_VELOCITY_RAD_S * self.cfg.step_s();
        let s = self.cfg.servo;
        for j in Joint::ALL {
            let Some(handle) = self.robot.joints[j] else { continue };
            let next = self.setpoints[j] + (self.targets[j] - self.setpoints[j]).clamp(-max_step, max_step);
            if next == self.setpoints[j] && self.time_s > 0.0 {
                continue;
            }
            self.setpoints[j] = next;
            let (kp, kv) = (s.kp_nm_per_rad as Real, s.kv_nm_s_per_rad as Real);
            match handle {
                JointHandle::Multibody(h) => {
                    if let Some((mb, link)) = self.state.multibody_joints.get_mut(h)
                        && let Some(l) = mb.link_mut(link)
                    {
                        l.joint.data.set_motor(JointAxis::AngX, next as Real, 0.0, kp, kv);
                    }
                }
                JointHandle::Impulse { joint, .. } => {
                    if let Some(ij) = self.state.impulse_joints.get_mut(joint, true) {
                        ij.data.set_motor(JointAxis::AngX, next as Real, 0.0, kp, kv);
                    }
                }
            }
        }
    }

    /// Advances the physics by one step.
    pub fn step(&mut self) {
        self.update_setpoints();
        let torso = self.robot.torso;
        if let Some((force, left_s)) = self.push {
            let rb = &mut self.state.bodies[torso];
            rb.reset_forces(false);
            if left_s > 0.0 {
                rb.add_force(Vector::new(force[0] as Real, force[1] as Real, force[2] as Real), true);
                self.push = Some((force, left_s - self.cfg.step_s()));
            } else {
                self.push = None;
            }
        }
        let s = &mut self.state;
        self.pipeline.step(
            Vector::new(0.0, 0.0, -GRAVITY_M_S2 as Real),
            &self.params,
            &mut s.islands,
            &mut s.broad_phase,
            &mut s.narrow_phase,
            &mut s.bodies,
            &mut s.colliders,
            &mut s.impulse_joints,
            &mut s.multibody_joints,
            &mut s.soft_bodies,
            &mut s.ccd,
            &(),
            &(),
        );
        let rb = &self.state.bodies[torso];
        let v = rb.velocity_at_point(rb.translation());
        self.imu_accel_world = (v - self.imu_velocity) / self.params.dt;
        self.imu_velocity = v;
        self.time_s += self.cfg.step_s();
    }

    /// A joint's angle and velocity.
    pub fn joint_state(&self, joint: Joint) -> (f64, f64) {
        match self.robot.joints[joint] {
            None => (self.robot.welded_at[joint], 0.0),
            Some(JointHandle::Multibody(h)) => self
                .state
                .multibody_joints
                .get(h)
                .and_then(|(mb, link)| mb.link(link).map(|l| (mb, l)))
                .map(|(mb, l)| (f64::from(l.joint().coords()[3]), f64::from(mb.joint_velocity(l)[0])))
                .unwrap_or((0.0, 0.0)),
            Some(JointHandle::Impulse { joint: h, parent, child }) => {
                let Some(ij) = self.state.impulse_joints.get(h) else { return (0.0, 0.0) };
                let (p, c) = (&self.state.bodies[parent], &self.state.bodies[child]);
                let f1 = p.rotation() * ij.data.local_frame1.rotation;
                let f2 = c.rotation() * ij.data.local_frame2.rotation;
                let rel = f1.inverse() * f2;
                let angle = 2.0 * f64::from(rel.x).atan2(f64::from(rel.w));
                let axis = f1 * Vector::X;
                let rate = (c.angvel() - p.angvel()).dot(axis);
                (wrap_angle(angle), f64::from(rate))
            }
        }
    }

    /// The normal force under each foot (N): the contact impulses of the last step over its length.
    pub fn foot_forces_n(&self) -> [f64; 2] {
        self.robot.feet.map(|foot| {
            self.state.bodies[foot]
                .colliders()
                .iter()
                .filter_map(|c| self.state.narrow_phase.contact_pair(*c, self.robot.ground))
                .map(|pair| f64::from(pair.total_impulse_magnitude()))
                .sum::<f64>()
                / self.cfg.step_s()
        })
    }

    /// Reads every sensor, with the configured IMU bias and noise.
    pub fn sense(&mut self, out: &mut SensorSample) {
        for j in Joint::ALL {
            let (a, v) = self.joint_state(j);
            out.joint_angle_rad[j] = a;
            out.joint_velocity_rad_s[j] = v;
        }
        let rb = &self.state.bodies[self.robot.torso];
        let inv = rb.rotation().inverse();
        let gyro = to_f64(inv * rb.angvel());
        let specific = self.imu_accel_world - Vector::new(0.0, 0.0, -GRAVITY_M_S2 as Real);
        let accel = to_f64(inv * specific);
        let imu = self.cfg.imu;
        for k in 0..3 {
            out.gyro_rad_s[k] = gyro[k] + imu.gyro_bias_rad_s[k] + imu.gyro_noise_rad_s * gaussian(&mut self.rng);
            out.accel_m_s2[k] = accel[k] + imu.accel_noise_m_s2 * gaussian(&mut self.rng);
        }
        out.foot_force_n = self.foot_forces_n();
        out.truth = Some(self.truth());
    }

    /// The torso's true pose and velocity, relative to where the episode started.
    pub fn truth(&self) -> GroundTruth {
        let rb = &self.state.bodies[self.robot.torso];
        let p = to_f64(rb.translation());
        let (roll, pitch, yaw) = rb.rotation().to_euler(rapier3d::glamx::EulerRot::ZYX);
        GroundTruth {
            position_m: [p[0] - self.start_position[0], p[1] - self.start_position[1], p[2]],
            roll_pitch_yaw_rad: [f64::from(yaw), f64::from(pitch), f64::from(roll)],
            velocity_m_s: to_f64(rb.linvel()),
            fallen: self.fall().is_some(),
        }
    }

    /// Whether the robot has fallen, and how.
    pub fn fall(&self) -> Option<Fall> {
        let rb = &self.state.bodies[self.robot.torso];
        let up = rb.rotation() * Vector::Z;
        let tilt = f64::from(up.z).clamp(-1.0, 1.0).acos();
        if tilt > self.cfg.fall_tilt_rad {
            return Some(Fall::Tilt(tilt));
        }
        let touching = self.robot.robot_colliders.iter().any(|(c, body)| {
            !self.robot.feet.contains(body)
                && self
                    .state
                    .narrow_phase
                    .contact_pair(*c, self.robot.ground)
                    .and_then(|p| p.find_deepest_contact())
                    .is_some_and(|(_, contact)| contact.dist <= TOUCH_DISTANCE_M)
        });
        touching.then_some(Fall::BodyContact)
    }

    /// Puts the robot in `pose`, upright, with its soles just above the ground.
    fn place(&mut self, pose: &JointAngles) {
        crate::pose::set_joint_positions(&mut self.state, &self.robot, pose);
        let lowest = self
            .robot
            .soles
            .iter()
            .map(|c| {
                let col = &self.state.colliders[*c];
                let parent = col.parent().map(|p| *self.state.bodies[p].position()).unwrap_or_default();
                let rel = col.position_wrt_parent().copied().unwrap_or_default();
                col.shape().compute_aabb(&(parent * rel)).mins.z
            })
            .fold(Real::MAX, Real::min);
        crate::pose::shift_robot(&mut self.state, &self.robot, Vector::new(0.0, 0.0, 0.0005 - lowest));
    }
}

impl std::fmt::Debug for Sim {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Sim").field("cfg", &self.cfg).field("time_s", &self.time_s).finish_non_exhaustive()
    }
}
