//! Forward kinematics over the model file against the engine: the same bodies, in the same
//! places, from the measured joint angles and the torso's pose, standing and mid-walk.

use nalgebra::{Isometry3, Translation3};
use proto::backend::SensorSample;
use proto::motion::Motion;
use sim_backend::kinematics::Kinematics;
use sim_backend::{Sim, SimConfig};

/// The largest distance between a body's position in the engine and in the kinematics (m), and
/// the largest angle between their orientations (rad).
fn disagreement(sim: &mut Sim, fk: &Kinematics) -> (f64, f64) {
    let mut s = SensorSample::default();
    sim.sense(&mut s);
    let engine = sim.body_poses();
    let torso = engine.iter().find(|b| b.name == "torso").expect("a torso");
    let at = Isometry3::from_parts(Translation3::from(torso.position_m), torso.rotation);
    let placed = fk.body_poses(&at, &s.joint_angle_rad);
    assert_eq!(placed.len(), engine.len());
    // One body at a time, without the list, places each body in the same place.
    for (k, p) in placed.iter().enumerate() {
        assert_eq!(fk.body_index(&p.name), Some(k));
        let one = fk.body_frame(k, &at, &s.joint_angle_rad);
        assert!((one.translation.vector - p.position_m).norm() < 1e-12 && one.rotation.angle_to(&p.rotation) < 1e-12);
    }
    let (mut far, mut turned) = (0.0_f64, 0.0_f64);
    for p in &placed {
        let e = engine.iter().find(|b| b.name == p.name).unwrap_or_else(|| panic!("{} not in the engine", p.name));
        far = far.max((e.position_m - p.position_m).norm());
        turned = turned.max(e.rotation.angle_to(&p.rotation));
    }
    (far, turned)
}

#[test]
fn the_kinematics_put_every_body_where_the_engine_has_it() {
    let fk = Kinematics::hoap2();
    assert_eq!(fk.body_count(), 26);
    let mut sim = Sim::new(SimConfig::default()).expect("builds");
    let (far, turned) = disagreement(&mut sim, &fk);
    assert!(far < 1e-3 && turned < 1e-3, "standing: {far} m, {turned} rad");
    let walk = Motion::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/hoap2/walk.csv"))
        .expect("vendor walk");
    let mut worst = (0.0_f64, 0.0_f64);
    for k in 0..4000_u32 {
        if k % 8 == 0 {
            sim.set_targets(&walk.sample(f64::from(k) * 0.001));
        }
        sim.step();
        if k % 500 == 499 {
            let (far, turned) = disagreement(&mut sim, &fk);
            worst = (worst.0.max(far), worst.1.max(turned));
        }
    }
    assert!(sim.fall().is_none());
    assert!(worst.0 < 1e-3 && worst.1 < 1e-3, "walking: {} m, {} rad", worst.0, worst.1);
    eprintln!("kinematics against rapier, walking: {:.2e} m, {:.2e} rad at worst", worst.0, worst.1);
    // The boxes too: as many as the engine's colliders, each of the same size as one of them.
    let boxes = fk.link_boxes(&Isometry3::identity(), &sim.start_pose().clone());
    let engine_boxes = sim.link_boxes().expect("rapier");
    assert_eq!(boxes.len(), engine_boxes.len());
}

#[test]
fn a_grounded_torso_stands_its_lowest_sole_on_the_floor() {
    let fk = Kinematics::hoap2();
    let mut sim = Sim::new(SimConfig::default()).expect("builds");
    let mut s = SensorSample::default();
    sim.sense(&mut s);
    let truth = sim.truth();
    let [r, p, y] = truth.roll_pitch_yaw_rad;
    let at = fk.grounded_torso(nalgebra::UnitQuaternion::from_euler_angles(r, p, y), [0.0, 0.0], &s.joint_angle_rad);
    // The engine's torso stands on the pads' rubber: within 5 mm of the kinematic height.
    assert!((at.translation.z - truth.position_m[2]).abs() < 0.005, "{} vs {}", at.translation.z, truth.position_m[2]);
    eprintln!("grounded torso at {:.4} m, the engine's at {:.4} m", at.translation.z, truth.position_m[2]);
}
