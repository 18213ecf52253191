//! Posing the robot directly (not by simulation): joint positions and a rigid shift of the
//! whole robot. Used to place the start stance before it settles, and to bring a walking robot
//! back to the origin (`SimConfig::recentre_m`).

use proto::{Joint, JointAngles};
use rapier3d::prelude::*;

use super::model::{JointHandle, PhysicsState, RobotHandles};

/// Sets every joint to `pose` and moves the links accordingly (velocities are left at rest).
pub fn set_joint_positions(state: &mut PhysicsState, robot: &RobotHandles, pose: &JointAngles) {
    if let Some(link) = state.multibody_joints.rigid_body_link(robot.torso).copied() {
        let mut disp: Option<Vec<Real>> = None;
        for j in Joint::ALL {
            if let Some(JointHandle::Multibody(h)) = robot.joints[j]
                && let Some((mb, id)) = state.multibody_joints.get(h)
                && let Some(l) = mb.link(id)
            {
                let d = disp.get_or_insert_with(|| vec![0.0; mb.ndofs()]);
                d[l.assembly_id()] = pose[j] as Real - l.joint().coords()[3];
            }
        }
        if let (Some(d), Some(mb)) = (disp, state.multibody_joints.get_multibody_mut(link.multibody)) {
            mb.apply_displacements(&d);
            mb.forward_kinematics(&state.bodies, false);
            mb.update_rigid_bodies(&mut state.bodies, true);
        }
        return;
    }
    // Impulse joints: forward kinematics over the tree, parents before children.
    let mut placed = vec![robot.torso];
    let mut pending: Vec<Joint> = Joint::ALL.iter().copied().filter(|j| robot.joints[*j].is_some()).collect();
    while !pending.is_empty() {
        let before = pending.len();
        pending.retain(|j| {
            let Some(JointHandle::Impulse { joint, parent, child }) = robot.joints[*j] else { return false };
            if !placed.contains(&parent) {
                return true;
            }
            let Some(ij) = state.impulse_joints.get(joint) else { return false };
            let (f1, f2) = (ij.data.local_frame1, ij.data.local_frame2);
            let parent_pose = *state.bodies[parent].position();
            let turn = Pose::from_rotation(Rotation::from_axis_angle(Vector::X, pose[*j] as Real));
            let child_pose = parent_pose * f1 * turn * f2.inverse();
            state.bodies[child].set_position(child_pose, true);
            placed.push(child);
            false
        });
        if pending.len() == before {
            break; // Unreachable joints: nothing more can be placed.
        }
    }
}

/// Moves the whole robot by `delta` (world frame), its velocities unchanged. `scratch` holds
/// the multibody's displacement vector: given one of the right length, this does not allocate.
pub fn shift_robot(state: &mut PhysicsState, robot: &RobotHandles, delta: Vector, scratch: &mut Vec<Real>) {
    if let Some(link) = state.multibody_joints.rigid_body_link(robot.torso).copied()
        && let Some(mb) = state.multibody_joints.get_multibody_mut(link.multibody)
    {
        let d = scratch;
        d.clear();
        d.resize(mb.ndofs(), 0.0);
        d[0] = delta.x;
        d[1] = delta.y;
        d[2] = delta.z;
        mb.apply_displacements(d);
        mb.forward_kinematics(&state.bodies, false);
        mb.update_rigid_bodies(&mut state.bodies, true);
        return;
    }
    let bodies = &robot.bodies_by_name;
    for (i, (_, b)) in bodies.iter().enumerate() {
        // Each body once: a reduced model may name one body by several names.
        if !bodies[..i].iter().any(|(_, other)| other == b) {
            let rb = &mut state.bodies[*b];
            let p = *rb.position();
            rb.set_position(Pose::from_parts(p.translation + delta, p.rotation), true);
        }
    }
}
