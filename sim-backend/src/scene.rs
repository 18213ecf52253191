//! The robot as a 3D scene for Foxglove: its collision boxes as a `foxglove.SceneUpdate`
//! (JSON encoding), from a simulation's own boxes or from a sensor frame by forward kinematics.
//!
//! The types serialise to the field names of Foxglove's schema; only the parts a box needs are
//! filled, the other primitive lists are empty.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use proto::msg::SensorFrame;
use serde::Serialize;

use crate::engine::LinkBox;
use crate::kinematics::Kinematics;

/// The schema name Foxglove's 3D panel reads.
pub const SCHEMA: &str = "foxglove.SceneUpdate";
/// The frame the boxes are given in.
pub const FRAME_ID: &str = "world";

/// `foxglove.SceneUpdate`.
#[derive(Clone, Debug, Serialize)]
pub struct SceneUpdate {
    /// Entities to delete (none).
    pub deletions: Vec<()>,
    /// The robot.
    pub entities: Vec<SceneEntity>,
}

/// `foxglove.Time`.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Time {
    /// Seconds.
    pub sec: u32,
    /// Nanoseconds within the second.
    pub nsec: u32,
}

impl Time {
    fn from_ns(ns: u64) -> Time {
        Time { sec: u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX), nsec: (ns % 1_000_000_000) as u32 }
    }
}

/// `foxglove.SceneEntity`, with cubes only.
#[derive(Clone, Debug, Serialize)]
pub struct SceneEntity {
    /// When the robot was there.
    pub timestamp: Time,
    /// The frame of the poses.
    pub frame_id: &'static str,
    /// The entity's id: a new message replaces the last one of the same id.
    pub id: &'static str,
    /// Zero: until replaced.
    pub lifetime: Time,
    /// The poses are in `frame_id` at `timestamp`.
    pub frame_locked: bool,
    /// Unused.
    pub metadata: Vec<()>,
    /// The collision boxes.
    pub cubes: Vec<Cube>,
    /// Unused.
    pub arrows: Vec<()>,
    /// Unused.
    pub spheres: Vec<()>,
    /// Unused.
    pub cylinders: Vec<()>,
    /// Unused.
    pub lines: Vec<()>,
    /// Unused.
    pub triangles: Vec<()>,
    /// Unused.
    pub texts: Vec<()>,
    /// Unused.
    pub models: Vec<()>,
}

/// `foxglove.CubePrimitive`.
#[derive(Clone, Debug, Serialize)]
pub struct Cube {
    /// Its centre and orientation.
    pub pose: Pose,
    /// Full edge lengths (m).
    pub size: Xyz,
    /// RGBA in 0..1.
    pub color: Color,
}

/// `foxglove.Pose`.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Pose {
    /// Position (m).
    pub position: Xyz,
    /// Orientation.
    pub orientation: Quaternion,
}

/// `foxglove.Vector3`.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Xyz {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// `foxglove.Quaternion`.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

/// `foxglove.Color`.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Color {
    /// Red.
    pub r: f64,
    /// Green.
    pub g: f64,
    /// Blue.
    pub b: f64,
    /// Opacity.
    pub a: f64,
}

/// The model's grey, as the MJCF colours the robot's geoms.
const ROBOT_COLOR: Color = Color { r: 0.75, g: 0.75, b: 0.8, a: 1.0 };

/// The boxes `boxes` at `time_ns` as one scene entity, `hoap2`.
pub fn boxes_scene(boxes: &[LinkBox], time_ns: u64) -> SceneUpdate {
    let cubes = boxes
        .iter()
        .map(|b| {
            let (p, q) = (b.position_m, b.rotation);
            Cube {
                pose: Pose {
                    position: Xyz { x: p.x, y: p.y, z: p.z },
                    orientation: Quaternion { x: q.i, y: q.j, z: q.k, w: q.w },
                },
                size: Xyz { x: 2.0 * b.half_extents_m.x, y: 2.0 * b.half_extents_m.y, z: 2.0 * b.half_extents_m.z },
                color: ROBOT_COLOR,
            }
        })
        .collect();
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![SceneEntity {
            timestamp: Time::from_ns(time_ns),
            frame_id: FRAME_ID,
            id: "hoap2",
            lifetime: Time { sec: 0, nsec: 0 },
            frame_locked: false,
            metadata: Vec::new(),
            cubes,
            arrows: Vec::new(),
            spheres: Vec::new(),
            cylinders: Vec::new(),
            lines: Vec::new(),
            triangles: Vec::new(),
            texts: Vec::new(),
            models: Vec::new(),
        }],
    }
}

/// The boxes of a scene read back as JSON (the first entity's cubes); `None` if it is not one.
pub fn cubes_of(scene: &serde_json::Value) -> Option<Vec<LinkBox>> {
    let xyz = |v: &serde_json::Value| Some(Vector3::new(v["x"].as_f64()?, v["y"].as_f64()?, v["z"].as_f64()?));
    scene["entities"][0]["cubes"]
        .as_array()?
        .iter()
        .map(|c| {
            let o = &c["pose"]["orientation"];
            let q = nalgebra::Quaternion::new(o["w"].as_f64()?, o["x"].as_f64()?, o["y"].as_f64()?, o["z"].as_f64()?);
            Some(LinkBox {
                half_extents_m: xyz(&c["size"])? / 2.0,
                position_m: xyz(&c["pose"]["position"])?,
                rotation: UnitQuaternion::from_quaternion(q),
            })
        })
        .collect()
}

/// Where a frame puts the torso: the simulation's true pose when the frame carries it (its
/// position relative to the start), otherwise the estimated tilt, heading zero, standing on
/// its lowest sole at the origin.
pub fn torso_pose(kinematics: &Kinematics, frame: &SensorFrame) -> Isometry3<f64> {
    match &frame.truth {
        Some(t) => {
            let [r, p, y] = t.roll_pitch_yaw_rad;
            let [x, yy, z] = t.position_m;
            Isometry3::from_parts(Translation3::new(x, yy, z), UnitQuaternion::from_euler_angles(r, p, y))
        }
        None => {
            let rotation = UnitQuaternion::from_euler_angles(frame.tilt.roll_rad, frame.tilt.pitch_rad, 0.0);
            kinematics.grounded_torso(rotation, [0.0, 0.0], &frame.joint_angle_rad)
        }
    }
}

/// The robot of `frame` as a scene: its boxes by forward kinematics from the measured joint
/// angles, at [`torso_pose`].
pub fn frame_scene(kinematics: &Kinematics, frame: &SensorFrame) -> SceneUpdate {
    let torso = torso_pose(kinematics, frame);
    boxes_scene(&kinematics.link_boxes(&torso, &frame.joint_angle_rad), frame.time_ns)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_without_truth_stands_on_the_ground_in_foxgloves_field_names() {
        let fk = Kinematics::hoap2();
        let mut frame = SensorFrame { time_ns: 2_500_000_001, ..SensorFrame::default() };
        frame.tilt.roll_rad = 0.1;
        let json = serde_json::to_value(frame_scene(&fk, &frame)).expect("JSON");
        let entity = &json["entities"][0];
        assert_eq!(entity["timestamp"]["sec"], 2);
        assert_eq!(entity["timestamp"]["nsec"], 500_000_001);
        let cubes = entity["cubes"].as_array().expect("cubes");
        assert_eq!(cubes.len(), fk.link_boxes(&Isometry3::identity(), &frame.joint_angle_rad).len());
        // Grounded: the lowest corner of any box is on the floor (z = 0), none below it.
        let torso = torso_pose(&fk, &frame);
        let lowest = fk
            .link_boxes(&torso, &frame.joint_angle_rad)
            .iter()
            .flat_map(|b| {
                let h = b.half_extents_m;
                [-1.0, 1.0].into_iter().flat_map(move |sx| {
                    [-1.0, 1.0].into_iter().flat_map(move |sy| {
                        [-1.0, 1.0].map(move |sz| {
                            (b.position_m + b.rotation * h.component_mul(&nalgebra::Vector3::new(sx, sy, sz))).z
                        })
                    })
                })
            })
            .fold(f64::INFINITY, f64::min);
        assert!(lowest.abs() < 1e-12, "lowest corner at {lowest} m");
        // The tilt is the torso's.
        let (roll, _, _) = torso.rotation.euler_angles();
        assert!((roll - 0.1).abs() < 1e-12);
        let size = &cubes[0]["size"];
        assert!(size["x"].as_f64().is_some_and(|x| x > 0.0));
    }
}
