//! rapier's robot is moved back to its origin as it walks (`SimConfig::recentre_m`), and the move
//! changes nothing the simulation reports: `docs/decisions.md` §47.

use proto::Joint;
use proto::backend::SensorSample;
use proto::motion::Motion;
use sim_backend::{Sim, SimConfig};

/// The first 10 s of the vendor walk at 100% (about 0.6 m forward), with every sensor sample and
/// the torso's world position after every step, and the torso in rapier's own frame.
struct Run {
    samples: Vec<SensorSample>,
    torso_world_m: Vec<[f64; 3]>,
    torso_rapier_m: Vec<[f64; 3]>,
    origin_m: [f64; 3],
    /// Steps after which the robot was moved back.
    moves: Vec<usize>,
}

/// The walk, moved back past `recentre_m` (0: never), on ground pitched by `ground_pitch_rad`,
/// with a sideways push of `nudge.1` N during step `nudge.0`.
fn walk(recentre_m: f64, ground_pitch_rad: f64, nudge: Option<(usize, f64)>) -> Run {
    let motion = Motion::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/hoap2/walk.csv"))
        .expect("vendor walk");
    let mut cfg = SimConfig { recentre_m, ..SimConfig::default() };
    cfg.perturbation.ground_pitch_rad = ground_pitch_rad;
    let mut sim = Sim::new(cfg).expect("builds");
    let mut run = Run {
        samples: Vec::new(),
        torso_world_m: Vec::new(),
        torso_rapier_m: Vec::new(),
        origin_m: [0.0; 3],
        moves: Vec::new(),
    };
    let mut s = SensorSample::default();
    for k in 0..10_000 {
        if let Some((at, force_n)) = nudge
            && at == k
        {
            sim.push([0.0, force_n, 0.0], 0.001);
        }
        if k % 8 == 0 {
            sim.set_targets(&motion.sample(k as f64 * 0.001));
        }
        sim.step();
        sim.sense(&mut s);
        run.samples.push(s);
        let p = sim.engine().torso().position_m;
        run.torso_world_m.push([p.x, p.y, p.z]);
        let rapier = sim.rapier().expect("rapier");
        let q = rapier.state().bodies[rapier.robot().torso].translation();
        run.torso_rapier_m.push([f64::from(q.x), f64::from(q.y), f64::from(q.z)]);
        if rapier.origin_m().x != run.origin_m[0] {
            run.moves.push(k);
            run.origin_m[0] = rapier.origin_m().x;
        }
    }
    assert_eq!(sim.fall(), None, "the vendor walk at 100% stands");
    let o = sim.rapier().expect("rapier").origin_m();
    run.origin_m = [o.x, o.y, o.z];
    run
}

/// The largest difference between two runs: torso world position (m), joint angles (rad), gyro
/// (rad/s), foot forces (N).
fn differences(a: &Run, b: &Run) -> [f64; 4] {
    let worst = |x: &mut dyn Iterator<Item = (f64, f64)>| x.map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
    let pairs = a.samples.iter().zip(&b.samples);
    [
        worst(&mut a.torso_world_m.iter().flatten().zip(b.torso_world_m.iter().flatten()).map(|(p, q)| (*p, *q))),
        worst(&mut pairs.clone().flat_map(|(s, t)| Joint::ALL.map(|j| (s.joint_angle_rad[j], t.joint_angle_rad[j])))),
        worst(&mut pairs.clone().flat_map(|(s, t)| (0..3).map(|i| (s.gyro_rad_s[i], t.gyro_rad_s[i])))),
        worst(&mut pairs.flat_map(|(s, t)| (0..2).map(|i| (s.foot_force_n[i], t.foot_force_n[i])))),
    ]
}

/// Moved back every 0.2 m, or never: the two walks report the same robot, as far as a walk with
/// contacts can be the same. Rapier's contact solution is so sensitive that a push of 1 mN for
/// 1 ms (a millionth of a newton-second) parts two walks by a millimetre and a milliradian in
/// 6 s, so the moved walk must stay about as close to the kept one as nudged ones do.
fn moving_back_is_invisible(ground_pitch_rad: f64) {
    let moved = walk(0.2, ground_pitch_rad, None);
    let kept = walk(0.0, ground_pitch_rad, None);
    // It was moved back (0.6 m walked, so at least twice) and stayed near rapier's origin.
    let forward = moved.torso_world_m.last().expect("steps")[0];
    assert!(forward > 0.4, "walked {forward} m");
    assert!(moved.moves.len() >= 2 && moved.origin_m[0] > 0.35, "moved {:?}, origin {:?}", moved.moves, moved.origin_m);
    assert!(kept.moves.is_empty());
    let farthest = moved.torso_rapier_m.iter().map(|p| p[0].hypot(p[1])).fold(0.0, f64::max);
    assert!(farthest < 0.2 + 1e-3, "the torso strayed {farthest} m from rapier's origin");
    // Along the ground's plane, uphill or down: the world position never jumped.
    let worst_step = moved
        .torso_world_m
        .windows(2)
        .map(|w| ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2) + (w[1][2] - w[0][2]).powi(2)).sqrt())
        .fold(0.0, f64::max);
    assert!(worst_step < 1e-3, "the torso's world position jumped {worst_step} m in one step");
    // Bit for bit the same walk until the first move (at the end of step `first`).
    let first = moved.moves[0];
    assert!(moved.samples[..first] == kept.samples[..first], "the walks parted before the first move");
    assert!(moved.torso_world_m[..first] == kept.torso_world_m[..first]);
    // Moved along the ground's plane: the ground, seen from the world, did not move off it.
    let normal = [ground_pitch_rad.sin(), 0.0, ground_pitch_rad.cos()];
    let off_plane: f64 = (0..3).map(|i| normal[i] * moved.origin_m[i]).sum();
    assert!(off_plane.abs() < 1e-6, "moved {off_plane} m off the ground's plane");
    // Then no further from the kept walk than walks nudged at the same step. The divergence of
    // nudged walks hardly depends on the nudge (1 mN or 1 N), and varies by a factor of about
    // two between them: hence three times the larger.
    let by_moving = differences(&moved, &kept);
    let by_nudging =
        [0.001, 1.0].map(|force_n| differences(&walk(0.0, ground_pitch_rad, Some((first, force_n))), &kept));
    println!(
        "pitch {ground_pitch_rad}: moved back {by_moving:?}, nudged {by_nudging:?} (position m, angles rad, gyro rad/s, forces N)"
    );
    for (i, what) in ["torso position", "joint angles", "gyro", "foot forces"].iter().enumerate() {
        let nudged = by_nudging[0][i].max(by_nudging[1][i]);
        assert!(by_moving[i] <= 3.0 * nudged, "{what}: {} moved back, {nudged} nudged", by_moving[i]);
    }
    assert!(by_moving[0] < 2e-3 && by_moving[1] < 5e-3, "{by_moving:?}");
}

#[test]
fn moving_the_robot_back_to_the_origin_changes_nothing_it_reports() {
    moving_back_is_invisible(0.0);
}

#[test]
fn on_sloping_ground_the_robot_is_moved_back_along_the_slope() {
    moving_back_is_invisible(0.02);
}
