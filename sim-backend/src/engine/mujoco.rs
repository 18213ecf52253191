//! The MuJoCo engine (cargo feature `mujoco`): MuJoCo 3.17 through `mujoco-rs`, on the same
//! model file as rapier.
//!
//! The file's figures stand as they are; the configuration's settings that differ from the
//! file's defaults (servo gains and torque, physics step, friction, ground tilt, added hand
//! mass) are written into its text before MuJoCo compiles it, at the places the file marks, so
//! that MuJoCo computes every derived quantity itself. Each joint's servo is the file's
//! `<position>` actuator, its control the set-point.
//!
//! State is read straight from `qpos` and `qvel`, which `mj_step` leaves at the new time: the
//! torso's pose and the velocity of its origin from the free joint, its angular velocity turned
//! from the joint's body frame into the world's. Foot forces and unwanted contacts come from the
//! contacts the step solved, as rapier's do.

use std::sync::Arc;

use mujoco_rs::prelude::*;
use mujoco_rs::wrappers::mj_auxiliary::MjContact;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use proto::{JOINT_COUNT, Joint, JointAngles, JointMap};

use super::{BodyPose, BodyState, Engine, EngineKind};
use crate::config::SimConfig;

/// A contact this close (m) touches, as in the rapier engine.
const TOUCH_DISTANCE_M: f64 = 0.001;

/// The MuJoCo model could not be made.
#[derive(Debug, thiserror::Error)]
pub enum MujocoError {
    /// The model file does not have a place the configuration writes to.
    #[error("the HOAP-2 model file has no {0} for the MuJoCo engine to set")]
    Marker(&'static str),
    /// MuJoCo did not compile the model.
    #[error("MuJoCo does not load the HOAP-2 model")]
    Load(#[source] MjModelError),
    /// A body, geom, joint or actuator the simulation needs is missing.
    #[error("the HOAP-2 model has no {0}")]
    Missing(String),
}

/// Ids of everything the engine reads or drives.
#[derive(Clone, Debug)]
struct Ids {
    qpos: JointMap<usize>,
    dof: JointMap<usize>,
    actuator: JointMap<usize>,
    torso: usize,
    feet: [usize; 2],
    floor: usize,
}

/// The HOAP-2 in MuJoCo.
pub struct MujocoEngine {
    data: MjData<Arc<MjModel>>,
    start: MjData<Arc<MjModel>>,
    ids: Ids,
    mass_kg: f64,
    step_s: f64,
}

/// Replaces the one occurrence of `from` in `text` by `to`.
fn replace_once(text: &mut String, from: &str, to: &str, what: &'static str) -> Result<(), MujocoError> {
    let at = text.find(from).ok_or(MujocoError::Marker(what))?;
    text.replace_range(at..at + from.len(), to);
    Ok(())
}

/// The MJCF text `mjcf` with the configuration's settings written in.
pub fn configured_mjcf(mjcf: &str, cfg: &SimConfig) -> Result<String, MujocoError> {
    let mut xml = mjcf.to_owned();
    let s = cfg.servo;
    replace_once(
        &mut xml,
        r#"<position kp="100" kv="2" forcerange="-9 9"/>"#,
        &format!(
            r#"<position kp="{}" kv="{}" forcerange="-{t} {t}"/>"#,
            s.kp_nm_per_rad,
            s.kv_nm_s_per_rad,
            t = s.max_torque_nm
        ),
        "default <position> servo",
    )?;
    replace_once(&mut xml, r#"timestep="0.001""#, &format!(r#"timestep="{}""#, cfg.step_s()), "<option timestep>")?;
    let p = cfg.perturbation;
    replace_once(
        &mut xml,
        r#"friction="1 0.005 0.0001""#,
        &format!(r#"friction="{} 0.005 0.0001""#, p.friction),
        "default geom friction",
    )?;
    replace_once(
        &mut xml,
        r#"<geom name="floor" type="plane""#,
        &format!(r#"<geom name="floor" euler="{} {} 0" type="plane""#, p.ground_roll_rad, p.ground_pitch_rad),
        "floor geom",
    )?;
    if p.left_hand_mass_kg > 0.0 {
        // The hand's inertial is the first `mass="…"` after its body tag.
        let body = xml.find(r#"<body name="larm_hand""#).ok_or(MujocoError::Marker("larm_hand body"))?;
        let key = xml[body..].find(r#"mass=""#).ok_or(MujocoError::Marker("larm_hand mass"))? + body + 6;
        let end = xml[key..].find('"').ok_or(MujocoError::Marker("larm_hand mass"))? + key;
        let mass: f64 = xml[key..end].parse().map_err(|_| MujocoError::Marker("larm_hand mass"))?;
        xml.replace_range(key..end, &format!("{}", mass + p.left_hand_mass_kg));
    }
    Ok(xml)
}

fn id(model: &MjModel, kind: MjtObjBase, name: &str) -> Result<usize, MujocoError> {
    model.name_to_id(kind, name).ok_or_else(|| MujocoError::Missing(format!("{kind:?} {name}")))
}

impl MujocoEngine {
    /// Compiles the MJCF text `mjcf` as `cfg` configures it.
    pub fn new(mjcf: &str, cfg: &SimConfig) -> Result<MujocoEngine, MujocoError> {
        let model = Arc::new(MjModel::from_xml_string(&configured_mjcf(mjcf, cfg)?).map_err(MujocoError::Load)?);
        let mut qpos = JointMap([0; JOINT_COUNT]);
        let mut dof = JointMap([0; JOINT_COUNT]);
        let mut actuator = JointMap([0; JOINT_COUNT]);
        for j in Joint::ALL {
            let jid = id(&model, MjtObjBase::mjOBJ_JOINT, j.name())?;
            qpos[j] = model.jnt_qposadr()[jid] as usize;
            dof[j] = model.jnt_dofadr()[jid] as usize;
            actuator[j] = id(&model, MjtObjBase::mjOBJ_ACTUATOR, j.name())?;
        }
        let ids = Ids {
            qpos,
            dof,
            actuator,
            torso: id(&model, MjtObjBase::mjOBJ_BODY, "torso")?,
            feet: [id(&model, MjtObjBase::mjOBJ_BODY, "lleg_foot")?, id(&model, MjtObjBase::mjOBJ_BODY, "rleg_foot")?],
            floor: id(&model, MjtObjBase::mjOBJ_GEOM, "floor")?,
        };
        // Body 0 is the world.
        let mass_kg = model.body_mass()[1..].iter().sum();
        let data = MjData::new(model.clone());
        let start = MjData::new(model);
        Ok(MujocoEngine { data, start, ids, mass_kg, step_s: cfg.step_s() })
    }

    /// The MuJoCo data (read only), for cross-checks.
    pub fn data(&self) -> &MjData<Arc<MjModel>> {
        &self.data
    }

    fn foot_of_geom(&self, geom: i32) -> Option<usize> {
        let body = *self.data.model().geom_bodyid().get(usize::try_from(geom).ok()?)? as usize;
        self.ids.feet.iter().position(|f| *f == body)
    }

    /// The robot geom of a contact with the floor, if it is one.
    fn floor_contact_geom(&self, c: &MjContact) -> Option<i32> {
        let floor = self.ids.floor as i32;
        match (c.geom[0], c.geom[1]) {
            (a, b) if a == floor => Some(b),
            (a, b) if b == floor => Some(a),
            _ => None,
        }
    }
}

impl Engine for MujocoEngine {
    fn kind(&self) -> EngineKind {
        EngineKind::Mujoco
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }

    fn step_s(&self) -> f64 {
        self.step_s
    }

    fn mass_kg(&self) -> f64 {
        self.mass_kg
    }

    fn welded_at(&self, _joint: Joint) -> Option<f64> {
        None
    }

    fn set_setpoints(&mut self, setpoints: &JointAngles) {
        let ctrl = self.data.ctrl_mut();
        for j in Joint::ALL {
            ctrl[self.ids.actuator[j]] = setpoints[j];
        }
    }

    fn set_torso_force(&mut self, force_n: Option<[f64; 3]>) {
        let f = force_n.unwrap_or([0.0; 3]);
        let torso = self.ids.torso;
        self.data.xfrc_applied_mut()[torso] = [f[0], f[1], f[2], 0.0, 0.0, 0.0];
    }

    fn step(&mut self) {
        self.data.step();
    }

    fn joint_state(&self, joint: Joint) -> (f64, f64) {
        (self.data.qpos()[self.ids.qpos[joint]], self.data.qvel()[self.ids.dof[joint]])
    }

    fn torso(&self) -> BodyState {
        // The free joint: qpos = position, quaternion (w, x, y, z); qvel = linear velocity of the
        // body origin (world), angular velocity (body frame).
        let (q, v) = (self.data.qpos(), self.data.qvel());
        let rotation = UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[4], q[5], q[6]));
        BodyState {
            position_m: Vector3::new(q[0], q[1], q[2]),
            rotation,
            velocity_m_s: Vector3::new(v[0], v[1], v[2]),
            angular_velocity_rad_s: rotation * Vector3::new(v[3], v[4], v[5]),
        }
    }

    fn foot_forces_n(&self) -> [f64; 2] {
        let mut f = [0.0; 2];
        for (i, c) in self.data.contact().iter().enumerate() {
            if let Some(foot) = self.floor_contact_geom(c).and_then(|g| self.foot_of_geom(g)) {
                // The contact frame's first axis is the normal.
                f[foot] += self.data.contact_force(i)[0].abs();
            }
        }
        f
    }

    fn body_touches_ground(&self) -> bool {
        self.data.contact().iter().any(|c| {
            c.dist <= TOUCH_DISTANCE_M && self.floor_contact_geom(c).is_some_and(|g| self.foot_of_geom(g).is_none())
        })
    }

    fn body_poses(&mut self) -> Vec<BodyPose> {
        // mj_step leaves the Cartesian poses at the step's start: bring them to the new state.
        self.data.forward_kinematics();
        let model = self.data.model();
        let mut out: Vec<BodyPose> = (1..model.ffi().nbody as usize)
            .filter_map(|b| {
                let name = model.id_to_name(MjtObjBase::mjOBJ_BODY, b)?.to_owned();
                let (p, q) = (self.data.xpos()[b], self.data.xquat()[b]);
                Some(BodyPose {
                    name,
                    position_m: Vector3::new(p[0], p[1], p[2]),
                    rotation: UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3])),
                })
            })
            .collect();
        out.sort_by(|a, b| a.name.cmp(&b.name));
        out
    }

    fn place(&mut self, pose: &JointAngles) {
        self.data.reset();
        {
            let qpos = self.data.qpos_mut();
            for j in Joint::ALL {
                qpos[self.ids.qpos[j]] = pose[j];
            }
        }
        self.data.forward();
        let model = self.data.model();
        let mut lowest = f64::MAX;
        for g in 0..model.ffi().ngeom as usize {
            if self.ids.feet.contains(&(model.geom_bodyid()[g] as usize)) {
                // A box's lowest point: its centre less its half-extents projected on z.
                let (p, m, size) = (self.data.geom_xpos()[g], self.data.geom_xmat()[g], model.geom_size()[g]);
                lowest = lowest.min(p[2] - (m[6].abs() * size[0] + m[7].abs() * size[1] + m[8].abs() * size[2]));
            }
        }
        self.data.qpos_mut()[2] += 0.0005 - lowest;
        self.set_setpoints(pose);
        self.data.forward();
    }

    fn save_start(&mut self) {
        // Both data come from one model, so the copy cannot be incompatible.
        let _ = self.data.copy_to(&mut self.start);
    }

    fn restore_start(&mut self) {
        let _ = self.start.copy_to(&mut self.data);
    }
}
