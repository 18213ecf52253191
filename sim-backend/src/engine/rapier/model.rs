//! Builds the HOAP-2 in rapier from its MJCF description, with rapier's own MJCF loader.
//!
//! `config/hoap2/hoap2.xml` is compiled in; [`build`] parses it, optionally reduces it
//! ([`super::reduce`]), inserts it with multibody or impulse joints, adds the ground, and
//! returns typed handles: every [`Joint`] maps to its rapier joint (or to nothing, when welded),
//! and the feet and soles are named. Collision groups make the robot collide with the ground only.

use proto::{JOINT_COUNT, Joint, JointMap};
use rapier3d::prelude::*;
use rapier3d_mjcf::mjcf_rs::model::Model;
use rapier3d_mjcf::{MjcfLoaderOptions, MjcfMultibodyOptions, MjcfRobot};

use crate::config::{JointModel, ModelKind, PerturbationConfig};

/// Half the side of the square ground slab (m). The engine keeps the robot within
/// `SimConfig::recentre_m` (at most 10 m) of the origin, so it never reaches the edge.
const GROUND_HALF_EXTENT_M: Real = 20.0;
/// Half the thickness of the ground slab (m).
const GROUND_HALF_THICKNESS_M: Real = 0.5;
/// Collision group of every robot collider.
const ROBOT_GROUP: Group = Group::GROUP_1;
/// Collision group of the ground.
const GROUND_GROUP: Group = Group::GROUP_2;

/// The model could not be built.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The MJCF did not parse.
    #[error("the HOAP-2 MJCF description does not load")]
    Parse(#[source] rapier3d_mjcf::mjcf_rs::ParseError),
    /// A body, geom or joint the simulation needs is missing.
    #[error("the HOAP-2 MJCF description has no {0}")]
    Missing(String),
    /// The reduced model could not be made.
    #[error("cannot make the reduced model")]
    Reduce(#[from] super::reduce::ReduceError),
}

/// A rapier joint standing for one HOAP-2 joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointHandle {
    /// A reduced-coordinate joint.
    Multibody(MultibodyJointHandle),
    /// An impulse joint between two free bodies.
    Impulse {
        /// The joint.
        joint: ImpulseJointHandle,
        /// Its parent body.
        parent: RigidBodyHandle,
        /// Its child body.
        child: RigidBodyHandle,
    },
}

/// Handles into the physics sets for everything the simulation reads or drives.
#[derive(Clone, Debug)]
pub struct RobotHandles {
    /// The torso (root) body; the IMU sits at its origin.
    pub torso: RigidBodyHandle,
    /// Each joint's rapier joint; `None` when the reduced model welds it.
    pub joints: JointMap<Option<JointHandle>>,
    /// Angles at which welded joints are held (rad); 0 for free joints.
    pub welded_at: JointMap<f64>,
    /// The `[left, right]` foot bodies (sole pads merged in).
    pub feet: [RigidBodyHandle; 2],
    /// The `[left, right]` sole pad colliders.
    pub soles: [ColliderHandle; 2],
    /// The ground collider.
    pub ground: ColliderHandle,
    /// The body that carries the left hand's mass (the hand, or what it is merged into).
    pub left_hand: RigidBodyHandle,
    /// Every robot collider with its body, for contact checks.
    pub robot_colliders: Vec<(ColliderHandle, RigidBodyHandle)>,
    /// Total robot mass (kg).
    pub mass_kg: f64,
    /// Every robot body by its MJCF name.
    pub bodies_by_name: Vec<(String, RigidBodyHandle)>,
}

impl RobotHandles {
    /// The body named `name` in the MJCF description.
    pub fn body(&self, name: &str) -> Option<RigidBodyHandle> {
        self.bodies_by_name.iter().find(|(n, _)| n == name).map(|(_, h)| *h)
    }
}

/// The physics state that defines the simulation: everything a snapshot must copy.
#[derive(Clone, Default)]
pub struct PhysicsState {
    /// Bodies.
    pub bodies: RigidBodySet,
    /// Colliders.
    pub colliders: ColliderSet,
    /// Impulse joints.
    pub impulse_joints: ImpulseJointSet,
    /// Multibody joints.
    pub multibody_joints: MultibodyJointSet,
    /// Islands.
    pub islands: IslandManager,
    /// Broad phase.
    pub broad_phase: BroadPhaseBvh,
    /// Narrow phase (contacts and their warm-start impulses).
    pub narrow_phase: NarrowPhase,
    /// Soft bodies (none; rapier's step needs the set).
    pub soft_bodies: SoftBodySet,
    /// Continuous collision detection (unused, kept for the step).
    pub ccd: CCDSolver,
}

/// The parsed MJCF model for a variant.
pub fn mjcf_model(mjcf: &str, kind: ModelKind) -> Result<Model, ModelError> {
    let mut model = Model::from_str(mjcf, std::path::Path::new(".")).map_err(ModelError::Parse)?;
    if kind == ModelKind::Reduced {
        super::reduce::weld_walk_constant_joints(&mut model)?;
    }
    Ok(model)
}

fn name_of(joint: Joint) -> &'static str {
    joint.name()
}

/// The ground's orientation: level, tilted by the perturbation's roll and pitch.
pub fn ground_rotation(perturbation: &PerturbationConfig) -> Rotation {
    Rotation::from_euler(
        rapier3d::glamx::EulerRot::XYZ,
        perturbation.ground_roll_rad as Real,
        perturbation.ground_pitch_rad as Real,
        0.0,
    )
}

/// Builds the robot and the ground into a fresh [`PhysicsState`].
pub fn build(
    mjcf: &str,
    kind: ModelKind,
    joints: JointModel,
    perturbation: &PerturbationConfig,
) -> Result<(PhysicsState, RobotHandles), ModelError> {
    let model = mjcf_model(mjcf, kind)?;
    let welded_at = super::reduce::welded_angles(kind);
    let options = MjcfLoaderOptions {
        collider_blueprint: ColliderBuilder::default()
            .density(0.0)
            .friction(perturbation.friction as Real)
            .restitution(0.0),
        ..MjcfLoaderOptions::default()
    };
    let robot = MjcfRobot::from_model(&model, options, std::path::Path::new("."));
    let body_index = |name: &str| {
        robot.body_name_to_idx.get(name).copied().ok_or_else(|| ModelError::Missing(format!("body {name}")))
    };
    let torso_i = body_index("torso")?;
    let feet_i = [body_index("lleg_foot")?, body_index("rleg_foot")?];
    // In the reduced model the hand is merged into its arm's first link, which then carries the
    // added mass at the merged arm's centre of mass (an approximation of a mass in the hand).
    let hand_i = body_index("larm_hand").or_else(|_| body_index("larm_link1"))?;
    let sole_geoms = ["lleg_sole", "rleg_sole"].map(|g| robot.geom_name_to_collider.get(g).copied());
    let joint_index: Vec<Option<usize>> =
        Joint::ALL.iter().map(|j| robot.joint_name_to_idx.get(name_of(*j)).copied()).collect();
    let mass_kg: f64 = robot.bodies.iter().map(|b| f64::from(b.mass)).sum();
    let names = robot.body_name_to_idx.clone();

    let mut state = PhysicsState::default();
    let mut handles_joints = JointMap([None; JOINT_COUNT]);
    let body_handles = match joints {
        JointModel::Multibody => {
            let h = robot.insert_using_multibody_joints(
                &mut state.bodies,
                &mut state.colliders,
                &mut state.multibody_joints,
                &mut state.impulse_joints,
                MjcfMultibodyOptions::DISABLE_SELF_CONTACTS,
            );
            for (j, idx) in Joint::ALL.iter().zip(&joint_index) {
                if let Some(i) = idx {
                    handles_joints[*j] = h.joints[*i].joint.map(JointHandle::Multibody);
                }
            }
            h.bodies
        }
        JointModel::Impulse => {
            let h =
                robot.insert_using_impulse_joints(&mut state.bodies, &mut state.colliders, &mut state.impulse_joints);
            for (j, idx) in Joint::ALL.iter().zip(&joint_index) {
                if let Some(i) = idx {
                    let jh = &h.joints[*i];
                    handles_joints[*j] =
                        Some(JointHandle::Impulse { joint: jh.joint, parent: jh.link1, child: jh.link2 });
                }
            }
            h.bodies
        }
    };
    let body = |i: usize| {
        body_handles
            .get(i)
            .and_then(|b| b.as_ref())
            .map(|b| b.body)
            .ok_or_else(|| ModelError::Missing(format!("inserted body {i}")))
    };
    let torso = body(torso_i)?;
    let feet = [body(feet_i[0])?, body(feet_i[1])?];
    let mut soles = [ColliderHandle::invalid(); 2];
    for (k, g) in sole_geoms.iter().enumerate() {
        let (bi, ci) = g.ok_or_else(|| ModelError::Missing("sole geom".into()))?;
        soles[k] = body_handles
            .get(bi)
            .and_then(|b| b.as_ref())
            .and_then(|b| b.colliders.get(ci))
            .map(|c| c.handle)
            .ok_or_else(|| ModelError::Missing("sole collider".into()))?;
    }
    let robot_colliders: Vec<(ColliderHandle, RigidBodyHandle)> =
        body_handles.iter().flatten().flat_map(|b| b.colliders.iter().map(move |c| (c.handle, b.body))).collect();
    // The loader maps MJCF contype/conaffinity its own way; state ours: robot against ground only.
    for (c, _) in &robot_colliders {
        state.colliders[*c].set_collision_groups(InteractionGroups::new(
            ROBOT_GROUP,
            GROUND_GROUP,
            InteractionTestMode::And,
        ));
    }

    // The ground: a fixed slab whose top face passes through the origin, tilted by the
    // perturbation. A slab rather than a half-space, so that only the parts near the ground
    // (the feet, mostly) pass the broad phase.
    let tilt = ground_rotation(perturbation);
    let ground_body = state.bodies.insert(RigidBodyBuilder::fixed());
    let ground = state.colliders.insert_with_parent(
        ColliderBuilder::cuboid(GROUND_HALF_EXTENT_M, GROUND_HALF_EXTENT_M, GROUND_HALF_THICKNESS_M)
            .position(Pose::from_parts(tilt * Vector::new(0.0, 0.0, -GROUND_HALF_THICKNESS_M), tilt))
            .friction(perturbation.friction as Real)
            .restitution(0.0)
            .collision_groups(InteractionGroups::new(GROUND_GROUP, ROBOT_GROUP, InteractionTestMode::And)),
        ground_body,
        &mut state.bodies,
    );
    let left_hand = body(hand_i)?;
    let mut bodies_by_name = Vec::new();
    for (name, i) in &names {
        if let Ok(h) = body(*i) {
            bodies_by_name.push((name.clone(), h));
        }
    }
    bodies_by_name.sort_by(|a: &(String, RigidBodyHandle), b| a.0.cmp(&b.0));
    if perturbation.left_hand_mass_kg > 0.0 {
        state.bodies[left_hand].set_additional_mass(perturbation.left_hand_mass_kg as Real, true);
    }
    Ok((
        state,
        RobotHandles {
            torso,
            joints: handles_joints,
            welded_at,
            feet,
            soles,
            ground,
            left_hand,
            robot_colliders,
            mass_kg,
            bodies_by_name,
        },
    ))
}
