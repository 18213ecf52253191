//! Forward kinematics over the model file: where every body and collision box of the robot is,
//! given the joint angles and the torso's pose.
//!
//! A simulation knows its bodies' poses; the real robot only measures its joint angles and
//! (through the server's estimator) its tilt. [`Kinematics`] gives both the same picture: it reads
//! the body tree, the hinge joints and the box geoms of the MJCF, and places them from the torso
//! outwards. [`Kinematics::grounded_torso`] puts a torso whose position nobody measures where its
//! lowest sole touches the ground.

use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use proto::{Joint, JointAngles};
use rapier3d_mjcf::mjcf_rs::body::{GeomType, JointType};
use rapier3d_mjcf::mjcf_rs::model::Model;

use crate::engine::rapier::model::ModelError;
use crate::engine::{BodyPose, LinkBox};

/// One body of the tree.
#[derive(Clone, Debug)]
struct Body {
    name: String,
    /// Index of the parent in [`Kinematics::bodies`] (`None` for the root, the torso).
    parent: Option<usize>,
    /// The body's frame in its parent's frame, with its joint at zero.
    offset: Isometry3<f64>,
    /// The hinge that moves it: the joint, its anchor and axis in the body's frame.
    hinge: Option<(Joint, Point3<f64>, Unit<Vector3<f64>>)>,
    /// Its box geoms: pose in the body's frame and half extents (m).
    boxes: Vec<(Isometry3<f64>, Vector3<f64>)>,
}

/// The robot's kinematic tree, read from an MJCF model.
#[derive(Clone, Debug)]
pub struct Kinematics {
    /// Parents before children.
    bodies: Vec<Body>,
}

fn isometry(p: &rapier3d_mjcf::mjcf_rs::Pose) -> Isometry3<f64> {
    let t = p.translation;
    let q = p.rotation;
    Isometry3::from_parts(
        Translation3::new(t.x, t.y, t.z),
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z)),
    )
}

impl Kinematics {
    /// The tree of the MJCF text `mjcf`: every body below the world, its hinges by HOAP-2 joint
    /// name, its box geoms.
    pub fn from_mjcf(mjcf: &str) -> Result<Kinematics, ModelError> {
        let model = Model::from_str(mjcf, std::path::Path::new(".")).map_err(ModelError::Parse)?;
        let mut bodies: Vec<Body> = Vec::new();
        let mut index_of = vec![None; model.bodies.len()];
        for (id, entry) in model.bodies_iter() {
            let b = &entry.body;
            let name = b.name.clone().unwrap_or_else(|| format!("body{id}"));
            let parent = entry.parent.and_then(|p| index_of[p]);
            let mut hinge = None;
            for j in &b.joints {
                if j.type_ != JointType::Hinge {
                    continue;
                }
                let jname = j.name.as_deref().unwrap_or("");
                let joint = Joint::ALL
                    .into_iter()
                    .find(|k| k.name() == jname)
                    .ok_or_else(|| ModelError::Missing(format!("HOAP-2 joint named {jname:?} (body {name})")))?;
                let axis = Unit::try_new(Vector3::from(j.axis), 1e-9)
                    .ok_or_else(|| ModelError::Missing(format!("axis of joint {jname}")))?;
                hinge = Some((joint, Point3::from(j.pos), axis));
            }
            let boxes = b
                .geoms
                .iter()
                .filter(|g| g.type_ == GeomType::Box)
                .map(|g| (isometry(&g.pose), Vector3::from(g.size)))
                .collect();
            index_of[id] = Some(bodies.len());
            bodies.push(Body { name, parent, offset: isometry(&b.pose), hinge, boxes });
        }
        if bodies.first().is_none_or(|b| b.parent.is_some()) {
            return Err(ModelError::Missing("root body".into()));
        }
        Ok(Kinematics { bodies })
    }

    /// The tree of the shipped model, `config/hoap2/hoap2.xml`.
    pub fn hoap2() -> Kinematics {
        // The shipped model is compiled in, and a test builds it.
        #[allow(clippy::expect_used)]
        Kinematics::from_mjcf(crate::engine::HOAP2_MJCF).expect("the shipped model's kinematics")
    }

    /// The bodies, in model order.
    pub fn body_count(&self) -> usize {
        self.bodies.len()
    }

    /// Every body's frame in the world, the torso (the root) at `torso` and the joints at
    /// `angles`.
    pub fn body_poses(&self, torso: &Isometry3<f64>, angles: &JointAngles) -> Vec<BodyPose> {
        let frames = self.frames(torso, angles);
        self.bodies
            .iter()
            .zip(frames)
            .map(|(b, f)| BodyPose { name: b.name.clone(), position_m: f.translation.vector, rotation: f.rotation })
            .collect()
    }

    /// Every box geom in the world, as [`body_poses`](Self::body_poses) places the bodies.
    pub fn link_boxes(&self, torso: &Isometry3<f64>, angles: &JointAngles) -> Vec<LinkBox> {
        let frames = self.frames(torso, angles);
        self.bodies
            .iter()
            .zip(frames)
            .flat_map(|(b, f)| {
                b.boxes.iter().map(move |(local, half)| {
                    let w = f * local;
                    LinkBox { half_extents_m: *half, position_m: w.translation.vector, rotation: w.rotation }
                })
            })
            .collect()
    }

    /// The torso's pose with orientation `rotation` at horizontal position `xy_m`, raised so that
    /// the lowest corner of any box is at z = 0: for a robot whose position is not measured.
    pub fn grounded_torso(
        &self,
        rotation: UnitQuaternion<f64>,
        xy_m: [f64; 2],
        angles: &JointAngles,
    ) -> Isometry3<f64> {
        let at_origin = Isometry3::from_parts(Translation3::identity(), rotation);
        let lowest = self
            .link_boxes(&at_origin, angles)
            .iter()
            .flat_map(|b| {
                let h = b.half_extents_m;
                (0..8).map(move |k| {
                    let corner = Vector3::new(
                        if k & 1 == 0 { -h.x } else { h.x },
                        if k & 2 == 0 { -h.y } else { h.y },
                        if k & 4 == 0 { -h.z } else { h.z },
                    );
                    (b.position_m + b.rotation * corner).z
                })
            })
            .fold(f64::INFINITY, f64::min);
        let z = if lowest.is_finite() { -lowest } else { 0.0 };
        Isometry3::from_parts(Translation3::new(xy_m[0], xy_m[1], z), rotation)
    }

    /// The index of the body named `name`, for [`body_frame`](Self::body_frame).
    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == name)
    }

    /// One body's frame in the world, the torso at `torso` and the joints at `angles`: the same
    /// as its entry in [`body_poses`](Self::body_poses), without allocating. An index past the
    /// last body gives the torso's frame.
    pub fn body_frame(&self, body: usize, torso: &Isometry3<f64>, angles: &JointAngles) -> Isometry3<f64> {
        match self.bodies.get(body) {
            Some(b) => match b.parent {
                Some(p) => self.body_frame(p, torso, angles) * b.offset * Self::joint_motion(b, angles),
                None => *torso,
            },
            None => *torso,
        }
    }

    /// The motion of a body's hinge at `angles`, in the body's frame.
    fn joint_motion(b: &Body, angles: &JointAngles) -> Isometry3<f64> {
        match b.hinge {
            None => Isometry3::identity(),
            Some((j, anchor, axis)) => {
                let a = anchor.coords;
                Translation3::from(a) * UnitQuaternion::from_axis_angle(&axis, angles[j]) * Translation3::from(-a)
            }
        }
    }

    fn frames(&self, torso: &Isometry3<f64>, angles: &JointAngles) -> Vec<Isometry3<f64>> {
        let mut frames: Vec<Isometry3<f64>> = Vec::with_capacity(self.bodies.len());
        for b in &self.bodies {
            let joint = Self::joint_motion(b, angles);
            frames.push(match b.parent {
                // Parents come first in the model's flat list.
                Some(p) => frames[p] * b.offset * joint,
                None => *torso,
            });
        }
        frames
    }
}
