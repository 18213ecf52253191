//! The rapier3d engine: the HOAP-2 from its MJCF description with rapier's own loader
//! ([`model`]), optionally reduced ([`reduce`]), posed directly ([`pose`]), stepped with
//! multibody joints, one solver iteration and friction in the stabilisation pass
//! (`docs/decisions.md` §14). Each joint's servo is a rapier force-based motor.
//!
//! rapier computes in `f32`, whose resolution 30 m from the origin (4 µm) is coarser than a
//! slow body's motion in one step. So the engine keeps the robot near rapier's origin: when the
//! torso strays [`SimConfig::recentre_m`] (1 m, where `f32` resolves 0.12 µm) from it, the robot
//! moves back along the ground's plane, and the move is added to [`RapierEngine::origin_m`], in
//! `f64`, which every position it reports includes (`docs/decisions.md` §47).

pub mod model;
pub mod pose;
pub mod reduce;

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use proto::{Joint, JointAngles};
use rapier3d::prelude::*;

use self::model::{JointHandle, PhysicsState, RobotHandles};
use super::{BodyPose, BodyState, Engine, EngineKind};
use crate::config::{ServoConfig, SimConfig};

const GRAVITY_M_S2: Real = 9.81;
/// A collider this close to the ground (m) touches it; the solver's speculative contacts reach
/// further than that.
const TOUCH_DISTANCE_M: Real = 0.001;

/// The HOAP-2 in rapier.
pub struct RapierEngine {
    state: PhysicsState,
    start: PhysicsState,
    pipeline: PhysicsPipeline,
    params: IntegrationParameters,
    robot: RobotHandles,
    servo: ServoConfig,
    setpoints: JointAngles,
    start_setpoints: JointAngles,
    torso_force: Option<[f64; 3]>,
    step_s: f64,
    /// [`SimConfig::recentre_m`].
    recentre_m: f64,
    /// Where rapier's origin is in the world (m): the sum of the moves back to it.
    origin_m: Vector3<f64>,
    start_origin_m: Vector3<f64>,
    /// The ground's normal, along whose plane the robot is moved back.
    ground_normal: Vector3<f64>,
    /// The multibody displacement buffer of [`pose::shift_robot`], kept so that stepping never
    /// allocates.
    shift_scratch: Vec<Real>,
}

fn to_na(v: Vector) -> Vector3<f64> {
    Vector3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z))
}

fn to_na_rotation(q: Rotation) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(f64::from(q.w), f64::from(q.x), f64::from(q.y), f64::from(q.z)))
}

/// `angle` in (−π, π].
fn wrap_angle(angle: f64) -> f64 {
    let a = angle.rem_euclid(2.0 * std::f64::consts::PI);
    if a > std::f64::consts::PI { a - 2.0 * std::f64::consts::PI } else { a }
}

impl RapierEngine {
    /// Every box-shaped robot collider, where it is now (other shapes are left out).
    pub fn link_boxes(&self) -> Vec<super::LinkBox> {
        self.robot
            .robot_colliders
            .iter()
            .filter_map(|(c, _)| {
                let col = &self.state.colliders[*c];
                let cuboid = col.shape().as_cuboid()?;
                let pose = col.position();
                Some(super::LinkBox {
                    half_extents_m: to_na(cuboid.half_extents),
                    position_m: self.origin_m + to_na(pose.translation),
                    rotation: to_na_rotation(pose.rotation),
                })
            })
            .collect()
    }

    /// Builds the robot from the MJCF text `mjcf` and the ground, as `cfg` describes them,
    /// servos at rest at zero.
    pub fn new(mjcf: &str, cfg: &SimConfig) -> Result<RapierEngine, model::ModelError> {
        let (state, robot) = model::build(mjcf, cfg.model, cfg.joints, &cfg.perturbation)?;
        let mut params = IntegrationParameters { dt: cfg.step_s() as Real, ..IntegrationParameters::default() };
        params.num_solver_iterations = cfg.solver_iterations;
        // Friction also in the stabilisation pass: without it the standing robot creeps in yaw
        // (−0.02 rad in 5 s) and the 100% walk curves 0.78 m to the right (docs/decisions.md).
        params.friction_in_bias_pass = true;
        let mut engine = RapierEngine {
            start: PhysicsState::default(),
            state,
            pipeline: PhysicsPipeline::new(),
            params,
            robot,
            servo: cfg.servo,
            setpoints: JointAngles::splat(0.0),
            start_setpoints: JointAngles::splat(0.0),
            torso_force: None,
            step_s: cfg.step_s(),
            recentre_m: cfg.recentre_m,
            origin_m: Vector3::zeros(),
            start_origin_m: Vector3::zeros(),
            ground_normal: to_na(model::ground_rotation(&cfg.perturbation) * Vector::Z),
            shift_scratch: Vec::new(),
        };
        engine.configure_servos();
        Ok(engine)
    }

    /// Where rapier's origin is in the world (m). The robot's positions in [`Self::state`] are
    /// relative to it; the [`Engine`] methods report world positions.
    pub fn origin_m(&self) -> Vector3<f64> {
        self.origin_m
    }

    /// Moves the robot back to rapier's origin, along the ground's plane, once its torso is
    /// [`SimConfig::recentre_m`] away.
    fn recentre(&mut self) {
        let p = to_na(self.state.bodies[self.robot.torso].translation());
        if self.recentre_m <= 0.0 || p.x.hypot(p.y) < self.recentre_m {
            return;
        }
        let n = self.ground_normal;
        // Horizontally back to the origin, and up or down so as to stay in the ground's plane.
        let delta = Vector3::new(-p.x, -p.y, (n.x * p.x + n.y * p.y) / n.z);
        let delta_real = Vector::new(delta.x as Real, delta.y as Real, delta.z as Real);
        pose::shift_robot(&mut self.state, &self.robot, delta_real, &mut self.shift_scratch);
        self.origin_m -= to_na(delta_real);
    }

    /// Handles into the physics sets.
    pub fn robot(&self) -> &RobotHandles {
        &self.robot
    }

    /// The physics state (read only), in rapier's frame: its positions are relative to
    /// [`Self::origin_m`].
    pub fn state(&self) -> &PhysicsState {
        &self.state
    }

    /// Sets every motor's model, target, gains and torque limit.
    fn configure_servos(&mut self) {
        let s = self.servo;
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
}

impl Engine for RapierEngine {
    fn kind(&self) -> EngineKind {
        EngineKind::Rapier
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }

    fn step_s(&self) -> f64 {
        self.step_s
    }

    fn mass_kg(&self) -> f64 {
        self.robot.mass_kg
    }

    fn welded_at(&self, joint: Joint) -> Option<f64> {
        self.robot.joints[joint].is_none().then_some(self.robot.welded_at[joint])
    }

    fn set_setpoints(&mut self, setpoints: &JointAngles) {
        let (kp, kv) = (self.servo.kp_nm_per_rad as Real, self.servo.kv_nm_s_per_rad as Real);
        for j in Joint::ALL {
            let next = setpoints[j];
            if next == self.setpoints[j] {
                continue;
            }
            self.setpoints[j] = next;
            match self.robot.joints[j] {
                Some(JointHandle::Multibody(h)) => {
                    if let Some((mb, link)) = self.state.multibody_joints.get_mut(h)
                        && let Some(l) = mb.link_mut(link)
                    {
                        l.joint.data.set_motor(JointAxis::AngX, next as Real, 0.0, kp, kv);
                    }
                }
                Some(JointHandle::Impulse { joint, .. }) => {
                    if let Some(ij) = self.state.impulse_joints.get_mut(joint, true) {
                        ij.data.set_motor(JointAxis::AngX, next as Real, 0.0, kp, kv);
                    }
                }
                None => {}
            }
        }
    }

    fn set_torso_force(&mut self, force_n: Option<[f64; 3]>) {
        self.torso_force = force_n;
    }

    fn step(&mut self) {
        let rb = &mut self.state.bodies[self.robot.torso];
        rb.reset_forces(false);
        if let Some(f) = self.torso_force {
            rb.add_force(Vector::new(f[0] as Real, f[1] as Real, f[2] as Real), true);
        }
        let s = &mut self.state;
        self.pipeline.step(
            Vector::new(0.0, 0.0, -GRAVITY_M_S2),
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
        self.recentre();
    }

    fn joint_state(&self, joint: Joint) -> (f64, f64) {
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

    fn torso(&self) -> BodyState {
        let rb = &self.state.bodies[self.robot.torso];
        BodyState {
            position_m: self.origin_m + to_na(rb.translation()),
            rotation: to_na_rotation(*rb.rotation()),
            velocity_m_s: to_na(rb.velocity_at_point(rb.translation())),
            angular_velocity_rad_s: to_na(rb.angvel()),
        }
    }

    fn foot_forces_n(&self) -> [f64; 2] {
        self.robot.feet.map(|foot| {
            self.state.bodies[foot]
                .colliders()
                .iter()
                .filter_map(|c| self.state.narrow_phase.contact_pair(*c, self.robot.ground))
                .map(|pair| f64::from(pair.total_impulse_magnitude()))
                .sum::<f64>()
                / self.step_s
        })
    }

    fn body_touches_ground(&self) -> bool {
        self.robot.robot_colliders.iter().any(|(c, body)| {
            !self.robot.feet.contains(body)
                && self
                    .state
                    .narrow_phase
                    .contact_pair(*c, self.robot.ground)
                    .and_then(|p| p.find_deepest_contact())
                    .is_some_and(|(_, contact)| contact.dist <= TOUCH_DISTANCE_M)
        })
    }

    fn body_poses(&mut self) -> Vec<BodyPose> {
        self.robot
            .bodies_by_name
            .iter()
            .map(|(name, h)| {
                let rb = &self.state.bodies[*h];
                BodyPose {
                    name: name.clone(),
                    position_m: self.origin_m + to_na(rb.translation()),
                    rotation: to_na_rotation(*rb.rotation()),
                }
            })
            .collect()
    }

    fn place(&mut self, pose: &JointAngles) {
        pose::set_joint_positions(&mut self.state, &self.robot, pose);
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
        pose::shift_robot(
            &mut self.state,
            &self.robot,
            Vector::new(0.0, 0.0, 0.0005 - lowest),
            &mut self.shift_scratch,
        );
        self.origin_m = Vector3::zeros();
        self.setpoints = *pose;
        self.configure_servos();
    }

    fn save_start(&mut self) {
        self.start = self.state.clone();
        self.start_setpoints = self.setpoints;
        self.start_origin_m = self.origin_m;
    }

    fn restore_start(&mut self) {
        self.state.clone_from(&self.start);
        self.origin_m = self.start_origin_m;
        self.torso_force = None;
        self.setpoints = self.start_setpoints;
        self.configure_servos();
    }
}
