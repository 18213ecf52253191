//! The episode API: standing, sensors, reset, determinism, falls, and a short vendor walk.

use proto::backend::SensorSample;
use proto::motion::Motion;
use sim_backend::playback::play;
use sim_backend::{Fall, Sim, SimConfig};

fn vendor_walk() -> Motion {
    Motion::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/hoap2/walk.csv"))
        .expect("vendor walk")
}

fn first_seconds(m: &Motion, seconds: f64) -> Motion {
    let n = (seconds * 1000.0) as usize;
    Motion::from_poses(m.poses()[..n].to_vec(), 0.001).expect("non-empty")
}

#[test]
fn the_settled_stance_carries_the_robots_weight_on_both_feet() {
    let mut sim = Sim::new(SimConfig::default()).expect("builds");
    for _ in 0..200 {
        sim.step();
    }
    let mut s = SensorSample::default();
    sim.sense(&mut s);
    let weight = sim.mass_kg() * 9.81;
    let total = s.foot_force_n[0] + s.foot_force_n[1];
    assert!((total - weight).abs() < 0.02 * weight, "feet carry {total} N of {weight} N");
    assert!((s.foot_force_n[0] - s.foot_force_n[1]).abs() < 0.1 * weight, "{:?}", s.foot_force_n);
    // Standing still: the accelerometer reads 1 g upward, the gyro (no bias configured) ~0.
    let g = (s.accel_m_s2.iter().map(|a| a * a).sum::<f64>()).sqrt();
    assert!((g - 9.81).abs() < 0.1, "{:?}", s.accel_m_s2);
    assert!(s.gyro_rad_s.iter().all(|w| w.abs() < 0.05), "{:?}", s.gyro_rad_s);
    assert_eq!(sim.fall(), None);
    // The start pose is held within a hobby servo's sag: under 0.03 rad everywhere.
    let start = *sim.start_pose();
    for j in proto::Joint::ALL {
        assert!((s.joint_angle_rad[j] - start[j]).abs() < 0.03, "{j}: {} vs {}", s.joint_angle_rad[j], start[j]);
    }
}

#[test]
fn same_seed_same_commands_give_bit_identical_sensor_streams() {
    let cfg = SimConfig {
        imu: sim_backend::config::ImuConfig {
            gyro_bias_rad_s: [0.01, 0.0, 0.0],
            gyro_noise_rad_s: 0.005,
            accel_noise_m_s2: 0.05,
        },
        seed: 42,
        ..SimConfig::default()
    };
    let motion = first_seconds(&vendor_walk(), 1.0);
    let record = |sim: &mut Sim| {
        let mut out = Vec::new();
        let mut s = SensorSample::default();
        for k in 0..1000 {
            if k % 8 == 0 {
                sim.set_targets(&motion.sample(k as f64 * 0.001));
            }
            sim.step();
            sim.sense(&mut s);
            out.push(s);
        }
        out
    };
    let mut a = Sim::new(cfg.clone()).expect("builds");
    let mut b = Sim::new(cfg).expect("builds");
    let run_a = record(&mut a);
    assert_eq!(run_a, record(&mut b), "two sims, same seed");
    // After a reset (and the same seed again) the episode repeats exactly.
    a.reset();
    a.reseed(42);
    assert_eq!(run_a, record(&mut a), "reset and replay");
}

#[test]
fn a_hard_push_is_detected_as_a_fall() {
    let mut sim = Sim::new(SimConfig::default()).expect("builds");
    sim.push([0.0, 60.0, 0.0], 0.3);
    let mut fell = None;
    for _ in 0..3000 {
        sim.step();
        if let Some(f) = sim.fall() {
            fell = Some(f);
            break;
        }
    }
    assert!(matches!(fell, Some(Fall::Tilt(_)) | Some(Fall::BodyContact)), "{fell:?}");
    assert!(sim.truth().position_m[1] > 0.02, "pushed to the left: {:?}", sim.truth().position_m);
    // A reset stands it up again.
    sim.reset();
    assert_eq!(sim.fall(), None);
    assert_eq!(sim.time_s(), 0.0);
}

#[test]
fn the_first_seconds_of_the_vendor_walk_move_the_robot_forward() {
    let motion = first_seconds(&vendor_walk(), 5.0);
    let mut sim = Sim::new(SimConfig::default()).expect("builds");
    let r = play(&mut sim, &motion, 1.0, 0.008, None);
    assert_eq!(r.fell, None);
    // The vendor walk shifts its weight for about 1.5 s, then steps: 5 s hold two steps or more.
    assert!(r.steps >= 2, "{r:?}");
    assert!(r.walked_m > 0.05, "{r:?}");
}

#[test]
fn the_backend_steps_on_its_own_thread_and_honours_reset_and_push() {
    use proto::backend::Backend;
    use proto::msg::Push;
    let mut b = sim_backend::backend::SimBackend::new(SimConfig::default()).expect("builds");
    let start = *b.start_pose();
    let mut s = SensorSample::default();
    b.read(&mut s).expect("read");
    let at_start = s.truth.expect("sim truth");
    b.push(&Push { force_n: [0.0, 40.0, 0.0], duration_us: 200_000 }).expect("push");
    for _ in 0..300 {
        b.write(&start, 0.001).expect("step");
    }
    // Two cycles' worth in one write, as after an overrun: 302 steps in all.
    b.write(&start, 0.002).expect("step");
    assert!(b.wait_idle(std::time::Duration::from_secs(10)), "the physics thread keeps up");
    assert_eq!(b.steps(), (302, 302));
    b.read(&mut s).expect("read");
    assert!(s.truth.expect("sim truth").position_m[1] > 0.01, "pushed left: {:?}", s.truth);
    // Right after a reset, before the thread has applied it, reads give the start stance.
    b.reset().expect("reset");
    b.read(&mut s).expect("read");
    assert_eq!(s.truth.expect("sim truth"), at_start);
    b.write(&start, 0.001).expect("step");
    assert!(b.wait_idle(std::time::Duration::from_secs(10)));
    b.read(&mut s).expect("read");
    assert!(s.truth.expect("sim truth").position_m[1].abs() < 1e-3, "back at the start: {:?}", s.truth);
    // Resets in a row are queued, not refused.
    b.reset().expect("reset");
    b.reset().expect("reset");
}

#[test]
fn the_built_in_start_pose_is_the_vendor_walks_first_line() {
    assert_eq!(sim_backend::sim::vendor_start_pose(), *vendor_walk().first_pose());
}

#[test]
fn perturbations_change_what_the_feet_carry() {
    use sim_backend::config::PerturbationConfig;
    let feet_after_settling = |perturbation: PerturbationConfig| {
        let mut sim = Sim::new(SimConfig { perturbation, ..SimConfig::default() }).expect("builds");
        for _ in 0..300 {
            sim.step();
        }
        let mut s = SensorSample::default();
        sim.sense(&mut s);
        (s.foot_force_n[0] + s.foot_force_n[1], sim.fall())
    };
    let base =
        PerturbationConfig { ground_roll_rad: 0.0, ground_pitch_rad: 0.0, left_hand_mass_kg: 0.0, friction: 1.0 };
    let g = 9.81;
    // One more kilogram in the left hand: one more kilogram on the feet.
    let (total, fall) = feet_after_settling(PerturbationConfig { left_hand_mass_kg: 1.0, ..base });
    assert_eq!(fall, None);
    assert!((total - (7.1599 + 1.0) * g).abs() < 0.02 * 8.16 * g, "{total} N");
    // On ground tilted 0.05 rad (2.9°) sideways the normal forces carry m g cos θ. (The robot is
    // placed upright, its soles level; from about 0.1 rad on, the uphill sole starts inside the
    // ground and the robot is thrown over at once.)
    for roll in [0.05, -0.05] {
        let (total, fall) = feet_after_settling(PerturbationConfig { ground_roll_rad: roll, ..base });
        assert_eq!(fall, None);
        assert!((total - 7.1599 * g * roll.cos()).abs() < 0.02 * 7.16 * g, "{total} N");
    }
}

#[test]
fn the_gyro_integrates_to_the_torsos_orientation_through_a_walk() {
    // A perfect gyro (no bias, no noise), integrated from the start of a 20 s vendor walk, must
    // give the orientation the engine reports: the gyro is the rotation the torso made. rapier's
    // angular velocity is not (it corrects contacts on positions): reading it as the gyro left
    // this estimate 0.087 rad off within these 20 s.
    use nalgebra::UnitQuaternion;
    use proto::tilt::{TiltEstimator, TiltFilter};
    let mut sim = Sim::new(SimConfig::default()).expect("builds");
    let motion = vendor_walk();
    let start = {
        let [r, p, y] = sim.truth().roll_pitch_yaw_rad;
        UnitQuaternion::from_euler_angles(r, p, y)
    };
    let mut tilt = TiltEstimator::new(TiltFilter::Gyro, [0.0; 3]);
    let mut s = SensorSample::default();
    let mut worst = 0.0_f64;
    for k in 0..20_000 {
        if k % 8 == 0 {
            sim.set_targets(&motion.sample(f64::from(k) * 0.001));
        }
        sim.step();
        sim.sense(&mut s);
        let est = tilt.update(s.gyro_rad_s, s.accel_m_s2, sim.step_s());
        let [r, p, y] = sim.truth().roll_pitch_yaw_rad;
        let (roll, pitch, _) = (start.inverse() * UnitQuaternion::from_euler_angles(r, p, y)).euler_angles();
        worst = worst.max((est.roll_rad - roll).abs()).max((est.pitch_rad - pitch).abs());
    }
    assert!(sim.fall().is_none());
    assert!(worst < 1e-3, "the integrated gyro strayed {worst} rad from the torso's orientation");
}
