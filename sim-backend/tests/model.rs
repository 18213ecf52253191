//! The model against the fact sheet (`../shared/docs/hoap2-model.md`): mass, standing height,
//! link positions at zero pose; and the reduced model against the full one.

use proto::JointAngles;
use rapier3d::prelude::*;
use sim_backend::config::ModelKind;
use sim_backend::{Sim, SimConfig};

/// A sim posed at zero joint angles, not settled (bodies where the description puts them).
fn zero_pose(kind: ModelKind) -> Sim {
    Sim::with_start_pose(SimConfig { model: kind, settle_s: 0.0, ..SimConfig::default() }, &JointAngles::splat(0.0))
        .expect("model builds")
}

#[test]
fn total_mass_is_the_sheets() {
    let sim = zero_pose(ModelKind::Full);
    // §4: 7.160 kg (7.1598898), pads merged into the feet.
    assert!(
        (sim.rapier().expect("rapier").robot().mass_kg - 7.159_889_8).abs() < 1e-4,
        "{}",
        sim.rapier().expect("rapier").robot().mass_kg
    );
    assert_eq!(sim.rapier().expect("rapier").robot().bodies_by_name.len(), 26, "26 rigid bodies");
}

#[test]
fn zero_pose_link_positions_match_the_sheet() {
    let sim = zero_pose(ModelKind::Full);
    let torso = sim.rapier().expect("rapier").state().bodies[sim.rapier().expect("rapier").robot().torso].translation();
    let at = |name: &str| {
        let h = sim.rapier().expect("rapier").robot().body(name).unwrap_or_else(|| panic!("no body {name}"));
        sim.rapier().expect("rapier").state().bodies[h].translation() - torso
    };
    // §1.3, torso frame.
    let expected: [(&str, [Real; 3]); 10] = [
        ("lleg_thigh", [-0.034, 0.039, -0.055]),
        ("rleg_thigh", [-0.034, -0.039, -0.055]),
        ("lleg_shin", [-0.034, 0.039, -0.155]),
        ("rleg_ankle", [-0.034, -0.039, -0.255]),
        ("lleg_foot", [-0.034, 0.039, -0.255]),
        ("larm_shoulder", [-0.034, 0.0995, 0.09]),
        ("rarm_forearm", [0.067, -0.0995, 0.09]),
        ("larm_hand", [0.167, 0.0995, 0.09]),
        ("neck", [-0.034, 0.0, 0.09]),
        ("head", [-0.026, 0.0, 0.171]),
    ];
    for (name, [x, y, z]) in expected {
        let p = at(name);
        assert!((p - Vector::new(x, y, z)).length() < 1e-5, "{name}: {p:?}");
    }
}

/// A collider's bounding box where its body is now (colliders follow their bodies at the next step).
fn world_aabb(sim: &Sim, c: &Collider) -> parry3d::bounding_volume::Aabb {
    let body = c.parent().map(|p| *sim.rapier().expect("rapier").state().bodies[p].position()).unwrap_or_default();
    c.shape().compute_aabb(&(body * c.position_wrt_parent().copied().unwrap_or_default()))
}

#[test]
fn standing_height_is_the_sheets() {
    let sim = zero_pose(ModelKind::Full);
    let st = sim.rapier().expect("rapier").state();
    let robot_colliders: Vec<(ColliderHandle, &Collider)> = st
        .colliders
        .iter()
        .filter(|(h, _)| sim.rapier().expect("rapier").robot().robot_colliders.iter().any(|(c, _)| c == h))
        .collect();
    let top = robot_colliders.iter().map(|(_, c)| world_aabb(&sim, c).maxs.z).fold(Real::MIN, Real::max);
    let bottom = sim
        .rapier()
        .expect("rapier")
        .robot()
        .soles
        .iter()
        .map(|c| world_aabb(&sim, &st.colliders[*c]).mins.z)
        .fold(Real::MAX, Real::min);
    // §4: 0.4975 m from the pad bottoms to the top of the head sphere; the robot is placed
    // 0.5 mm above the ground.
    assert!(((top - bottom) - 0.4975).abs() < 1e-4, "height {}", top - bottom);
    assert!((bottom - 0.0005).abs() < 1e-5, "placed {bottom} m above the ground");
    // Only the sole pads are that low: the foot boxes end 6 mm higher.
    for (h, c) in robot_colliders {
        if !sim.rapier().expect("rapier").robot().soles.contains(&h) {
            let z = world_aabb(&sim, c).mins.z;
            assert!(z > bottom + 0.0059, "a collider reaches {z}");
        }
    }
}

#[test]
fn the_reduced_model_has_the_full_models_mass_and_centre_of_mass() {
    let com = |kind| {
        let mut sim = Sim::with_start_pose(
            SimConfig { model: kind, settle_s: 0.0, ..SimConfig::default() },
            &sim_backend::sim::vendor_start_pose(),
        )
        .expect("builds");
        sim.step(); // rapier computes world mass properties during a step
        let (mut m, mut c) = (0.0, Vector::ZERO);
        for (_, rb) in sim.rapier().expect("rapier").state().bodies.iter().filter(|(_, rb)| rb.is_dynamic()) {
            m += rb.mass();
            c += rb.center_of_mass() * rb.mass();
        }
        (m, c / m, sim.rapier().expect("rapier").state().bodies.len())
    };
    let (m_full, c_full, n_full) = com(ModelKind::Full);
    let (m_red, c_red, n_red) = com(ModelKind::Reduced);
    assert_eq!((n_full, n_red), (27, 14), "26 and 13 robot bodies, plus the ground");
    assert!((m_full - m_red).abs() < 1e-4);
    assert!((c_full - c_red).length() < 1e-4, "{c_full:?} vs {c_red:?}");
}
