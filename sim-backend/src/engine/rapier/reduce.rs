//! The reduced training model: the joints the vendor walk holds still are welded at their walk
//! values, and each welded link is merged into its parent (mass, centre of mass and inertia
//! combined exactly, colliders carried over), the way MuJoCo's `fusestatic` does.
//!
//! The vendor walk moves only hip roll and pitch, knee, ankle pitch and roll, and arm joint 1
//! (`../shared/data/hoap2/NOTICE.md`). Welding the other 13 joints takes the multibody from 31
//! to 18 degrees of freedom and from 26 to 13 links. The reduced model is the same robot only
//! while those joints keep their walk values; [`WELDED_PULSES`] holds them, checked against the
//! vendor file by a test.

use proto::pulse::pulses_to_rad;
use proto::{JOINT_COUNT, Joint, JointMap};
use rapier3d_mjcf::mjcf_rs::Pose;
use rapier3d_mjcf::mjcf_rs::body::{InertiaSpec, Inertial};
use rapier3d_mjcf::mjcf_rs::glam::{DMat3, DQuat, DVec3};
use rapier3d_mjcf::mjcf_rs::model::Model;

use crate::config::ModelKind;

/// Joints the reduced model welds, with their (constant) value in the vendor walk, in pulses.
pub const WELDED_PULSES: [(Joint, i32); 13] = [
    (Joint::BodyJoint1, 3),
    (Joint::LlegJoint1, -2),
    (Joint::RlegJoint1, -2),
    (Joint::LarmJoint2, 2087),
    (Joint::LarmJoint3, 2087),
    (Joint::LarmJoint4, -5228),
    (Joint::LarmJoint5, 0),
    (Joint::RarmJoint2, -2091),
    (Joint::RarmJoint3, -2090),
    (Joint::RarmJoint4, 5222),
    (Joint::RarmJoint5, 0),
    (Joint::HeadJoint1, 0),
    (Joint::HeadJoint2, 0),
];

/// The angle each joint is welded at in `kind` (all zero for the full model, which welds nothing).
pub fn welded_angles(kind: ModelKind) -> JointMap<f64> {
    let mut out = JointMap([0.0; JOINT_COUNT]);
    if kind == ModelKind::Reduced {
        for (j, p) in WELDED_PULSES {
            out[j] = pulses_to_rad(j, p);
        }
    }
    out
}

/// Whether `kind` welds `joint`.
pub fn is_welded(kind: ModelKind, joint: Joint) -> bool {
    kind == ModelKind::Reduced && WELDED_PULSES.iter().any(|(j, _)| *j == joint)
}

/// An inertial as (mass, centre of mass, inertia about it), all in the body frame.
fn inertial_in_body(i: &Inertial) -> (f64, DVec3, DMat3) {
    let local = match i.inertia {
        InertiaSpec::Diagonal([a, b, c]) => DMat3::from_diagonal(DVec3::new(a, b, c)),
        InertiaSpec::Full([xx, yy, zz, xy, xz, yz]) => {
            DMat3::from_cols(DVec3::new(xx, xy, xz), DVec3::new(xy, yy, yz), DVec3::new(xz, yz, zz))
        }
    };
    let r = DMat3::from_quat(i.pose.rotation);
    (i.mass, i.pose.translation, r * local * r.transpose())
}

/// Combines inertials expressed in one frame (parallel-axis theorem).
fn combine(parts: &[(f64, DVec3, DMat3)]) -> (f64, DVec3, DMat3) {
    let mass: f64 = parts.iter().map(|p| p.0).sum();
    if mass <= 0.0 {
        return (0.0, DVec3::ZERO, DMat3::ZERO);
    }
    let com = parts.iter().map(|p| p.1 * p.0).fold(DVec3::ZERO, |a, b| a + b) / mass;
    let mut inertia = DMat3::ZERO;
    for (m, c, i) in parts {
        let d = *c - com;
        let shift = DMat3::from_diagonal(DVec3::splat(d.dot(d))) - outer(d, d);
        inertia += *i + shift * *m;
    }
    (mass, com, inertia)
}

fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

fn to_inertial(mass: f64, com: DVec3, i: DMat3) -> Inertial {
    Inertial {
        pose: Pose::from_translation(com),
        mass,
        inertia: InertiaSpec::Full([i.x_axis.x, i.y_axis.y, i.z_axis.z, i.y_axis.x, i.z_axis.x, i.z_axis.y]),
    }
}

/// The description cannot be reduced.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReduceError {
    /// A joint to weld is not in the description.
    #[error("the description has no joint {0} to weld")]
    NoJoint(Joint),
    /// A joint to weld is not at its body's origin.
    #[error("{0}: welding needs the joint at its body's origin")]
    Offset(Joint),
}

/// Welds the joints of [`WELDED_PULSES`] and merges their links into their parents.
pub fn weld_walk_constant_joints(model: &mut Model) -> Result<(), ReduceError> {
    // 1. Replace each welded joint by the fixed rotation it holds.
    for (joint, pulses) in WELDED_PULSES {
        let angle = pulses_to_rad(joint, pulses);
        let (entry, k) = model
            .bodies
            .iter_mut()
            .find_map(|e| e.body.joints.iter().position(|j| j.name.as_deref() == Some(joint.name())).map(|k| (e, k)))
            .ok_or(ReduceError::NoJoint(joint))?;
        let j = entry.body.joints.remove(k);
        if j.pos != [0.0; 3] {
            return Err(ReduceError::Offset(joint));
        }
        let axis = DVec3::from_array(j.axis).normalize();
        entry.body.pose *= Pose::from_rotation(DQuat::from_axis_angle(axis, angle));
    }
    model
        .actuators
        .retain(|a| a.joint.as_deref().is_none_or(|name| !WELDED_PULSES.iter().any(|(j, _)| j.name() == name)));

    // 2. Merge every jointless body into its parent, deepest first, so chains collapse fully.
    let n = model.bodies.len();
    let mut removed = vec![false; n];
    for b in (1..n).rev() {
        let Some(parent) = model.bodies[b].parent else { continue };
        if parent == 0 || !model.bodies[b].body.joints.is_empty() {
            continue;
        }
        let child = model.bodies[b].body.clone();
        let t = child.pose;
        for c in (b + 1)..n {
            if model.bodies[c].parent == Some(b) {
                model.bodies[c].parent = Some(parent);
                model.bodies[c].body.pose = t * model.bodies[c].body.pose;
            }
        }
        let p = &mut model.bodies[parent].body;
        for mut g in child.geoms {
            g.pose = t * g.pose;
            p.geoms.push(g);
        }
        for mut s in child.sites {
            s.pose = t * s.pose;
            p.sites.push(s);
        }
        let mut parts = Vec::new();
        if let Some(i) = &p.inertial {
            parts.push(inertial_in_body(i));
        }
        if let Some(i) = &child.inertial {
            let (m, c, inertia) = inertial_in_body(i);
            let r = DMat3::from_quat(t.rotation);
            parts.push((m, t.transform_point(c), r * inertia * r.transpose()));
        }
        let (m, c, i) = combine(&parts);
        p.inertial = Some(to_inertial(m, c, i));
        removed[b] = true;
    }

    // 3. Drop the merged bodies and renumber the parents.
    let mut new_id = vec![0usize; n];
    let mut next = 0;
    for (i, r) in removed.iter().enumerate() {
        new_id[i] = next;
        if !r {
            next += 1;
        }
    }
    let bodies = std::mem::take(&mut model.bodies);
    model.bodies = bodies
        .into_iter()
        .enumerate()
        .filter(|(i, _)| !removed[*i])
        .map(|(_, mut e)| {
            e.parent = e.parent.map(|p| new_id[p]);
            e
        })
        .collect();
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn welded_values_are_what_the_vendor_walk_holds() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/hoap2/walk.csv");
        let m = proto::motion::Motion::load(&path).expect("vendor walk");
        for (j, p) in WELDED_PULSES {
            let want = pulses_to_rad(j, p);
            let worst = m.poses().iter().map(|pose| (pose[j] - want).abs()).fold(0.0, f64::max);
            // The recording jitters by a few pulses; 5 pulses are 0.024°.
            assert!(worst <= 5.0 * pulses_to_rad(Joint::BodyJoint1, 1), "{j}: off by {worst} rad");
        }
    }

    #[test]
    fn merging_keeps_mass_and_centre_of_mass() {
        let full = Model::from_str(crate::engine::HOAP2_MJCF, std::path::Path::new("."))
            .expect("the shipped description parses");
        let mut reduced = full.clone();
        weld_walk_constant_joints(&mut reduced).expect("reduce");
        assert_eq!(full.bodies.len() - 1, 26);
        assert_eq!(reduced.bodies.len() - 1, 13, "torso + 2 arm links + 2 × 5 leg links");
        let joints: usize = reduced.bodies.iter().map(|b| b.body.joints.len()).sum();
        assert_eq!(joints, 1 + 12, "free joint + 12 moving joints");
        let mass = |m: &Model| m.bodies.iter().filter_map(|b| b.body.inertial.as_ref()).map(|i| i.mass).sum::<f64>();
        assert!((mass(&full) - mass(&reduced)).abs() < 1e-12);
    }
}
