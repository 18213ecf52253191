//! rapier and MuJoCo held to the same conventions on the one model file (feature `mujoco`):
//! joint order and signs, sensor frames and units, the settled stance, mass and standing
//! height, the stance's foot forces against the weight, pushes, reset and determinism.

#![cfg(feature = "mujoco")]

use proto::Joint;
use proto::backend::SensorSample;
use sim_backend::engine::EngineKind;
use sim_backend::{Sim, SimConfig};

fn both(cfg: SimConfig) -> [Sim; 2] {
    [EngineKind::Rapier, EngineKind::Mujoco]
        .map(|engine| Sim::new(SimConfig { engine, ..cfg.clone() }).expect("builds"))
}

fn sample(sim: &mut Sim) -> SensorSample {
    let mut s = SensorSample::default();
    sim.sense(&mut s);
    s
}

fn position_of(sim: &mut Sim, body: &str) -> nalgebra::Vector3<f64> {
    sim.body_poses().into_iter().find(|b| b.name == body).unwrap_or_else(|| panic!("no body {body}")).position_m
}

#[test]
fn both_engines_have_the_same_robot_standing_in_the_same_place() {
    let [mut r, mut m] = both(SimConfig::default());
    // §4 of the fact sheet: 7.160 kg.
    assert!((r.mass_kg() - m.mass_kg()).abs() < 1e-6, "{} vs {}", r.mass_kg(), m.mass_kg());
    let (tr, tm) = (r.truth(), m.truth());
    // Settled on the soles in the crouch: the torso at the same height within 3 mm.
    assert!((tr.position_m[2] - tm.position_m[2]).abs() < 0.003, "{tr:?} vs {tm:?}");
    let (sr, sm) = (sample(&mut r), sample(&mut m));
    for j in Joint::ALL {
        // Both hold the start pose within the servos' sag, and agree within 0.015 rad.
        let (a, b, start) = (sr.joint_angle_rad[j], sm.joint_angle_rad[j], r.start_pose()[j]);
        assert!((a - start).abs() < 0.03 && (b - start).abs() < 0.03, "{j}: {a} {b} vs {start}");
        assert!((a - b).abs() < 0.015, "{j}: rapier {a}, MuJoCo {b}");
    }
    // Every body in the same place relative to the torso, within 5 mm.
    let (pr, pm) = (r.body_poses(), m.body_poses());
    assert_eq!(pr.len(), 26);
    assert_eq!(pr.iter().map(|b| &b.name).collect::<Vec<_>>(), pm.iter().map(|b| &b.name).collect::<Vec<_>>());
    let (torso_r, torso_m) = (position_of(&mut r, "torso"), position_of(&mut m, "torso"));
    for (a, b) in pr.iter().zip(&pm) {
        let d = ((a.position_m - torso_r) - (b.position_m - torso_m)).norm();
        assert!(d < 0.005, "{}: {d} m apart", a.name);
    }
}

#[test]
fn sensors_have_the_same_frames_and_units_and_the_feet_carry_the_weight() {
    let [mut r, mut m] = both(SimConfig::default());
    for sim in [&mut r, &mut m] {
        for _ in 0..200 {
            sim.step();
        }
        let s = sample(sim);
        let weight = sim.mass_kg() * 9.81;
        let total = s.foot_force_n[0] + s.foot_force_n[1];
        let engine = sim.config().engine;
        assert!((total - weight).abs() < 0.03 * weight, "{engine:?}: feet carry {total} N of {weight} N");
        assert!((s.foot_force_n[0] - s.foot_force_n[1]).abs() < 0.1 * weight, "{engine:?}: {:?}", s.foot_force_n);
        // Specific force: +1 g along the torso's z, gyro near zero.
        assert!((s.accel_m_s2[2] - 9.81).abs() < 0.15 && s.accel_m_s2[0].abs() < 0.5, "{engine:?}: {:?}", s.accel_m_s2);
        assert!(s.gyro_rad_s.iter().all(|w| w.abs() < 0.05), "{engine:?}: {:?}", s.gyro_rad_s);
    }
}

#[test]
fn joint_signs_agree_a_hip_roll_tilts_the_same_way_and_a_push_moves_the_same_way() {
    // Both hip rolls one way and both ankle rolls the other shift the trunk sideways: the two
    // engines must shift it the same way.
    let mut pose = sim_backend::sim::vendor_start_pose();
    pose[Joint::LlegJoint2] += 0.1;
    pose[Joint::RlegJoint2] += 0.1;
    pose[Joint::LlegJoint6] -= 0.1;
    pose[Joint::RlegJoint6] -= 0.1;
    let [mut r, mut m] = both(SimConfig::default());
    let mut rolls = Vec::new();
    for sim in [&mut r, &mut m] {
        sim.set_targets(&pose);
        for _ in 0..300 {
            sim.step();
        }
        let s = sample(sim);
        for j in [Joint::LlegJoint2, Joint::RlegJoint2] {
            assert!((s.joint_angle_rad[j] - pose[j]).abs() < 0.03, "{j}: {} vs {}", s.joint_angle_rad[j], pose[j]);
        }
        rolls.push(sim.truth());
    }
    let (yr, ym) = (rolls[0].position_m[1], rolls[1].position_m[1]);
    assert!(yr.abs() > 0.003 && ym.abs() > 0.003 && yr.signum() == ym.signum(), "torso shifts {yr} vs {ym} m");
    // A push to the left (+y) moves both torsos left.
    let [mut r, mut m] = both(SimConfig::default());
    for sim in [&mut r, &mut m] {
        sim.push([0.0, 30.0, 0.0], 0.1);
        for _ in 0..150 {
            sim.step();
        }
        let t = sim.truth();
        assert!(t.position_m[1] > 0.003, "{:?}: {t:?}", sim.config().engine);
        // The trunk leans left: a negative roll about +x (positive is the right side down).
        assert!(t.roll_pitch_yaw_rad[0] < -0.01, "{:?}: {t:?}", sim.config().engine);
    }
}

#[test]
fn both_engines_reset_and_repeat_bit_for_bit() {
    let cfg = SimConfig {
        imu: sim_backend::config::ImuConfig {
            gyro_bias_rad_s: [0.01, 0.0, 0.0],
            gyro_noise_rad_s: 0.01,
            accel_noise_m_s2: 0.1,
        },
        ..SimConfig::default()
    };
    for engine in [EngineKind::Rapier, EngineKind::Mujoco] {
        let run = |sim: &mut Sim| {
            let mut pose = *sim.start_pose();
            let mut out = Vec::new();
            for k in 0..500 {
                pose[Joint::LlegJoint3] = sim.start_pose()[Joint::LlegJoint3] + 0.1 * (k as f64 * 0.01).sin();
                sim.set_targets(&pose);
                sim.step();
                out.push(sample(sim));
            }
            out
        };
        let mut a = Sim::new(SimConfig { engine, ..cfg.clone() }).expect("builds");
        let mut b = Sim::new(SimConfig { engine, ..cfg.clone() }).expect("builds");
        let first = run(&mut a);
        assert_eq!(first, run(&mut b), "{engine:?}: the same seed repeats");
        a.reset();
        a.reseed(cfg.seed);
        assert_eq!(first, run(&mut a), "{engine:?}: a reset repeats");
        assert_eq!(a.truth().position_m, b.truth().position_m);
    }
}
