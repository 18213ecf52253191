//! The lateral velocity the robot can estimate (joint angles, tilt, foot forces) against the
//! simulator's truth, on the 150% walk with the shipped policy (rapier).

use controller::balance::env::BalanceEnv;
use controller::balance::eval::{EvalPlan, episode_watched};
use controller::balance::policy::PolicyFile;
use controller::pcpg::gait::Gait;
use sim_backend::SimConfig;

fn gait() -> Gait {
    Gait::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/hoap2/gait.json"), None)
        .expect("the shipped gait loads")
}

/// (estimate, truth across the heading, truth world y) at every agent step past the start ramp.
fn walk(seconds: f64) -> Vec<(f64, f64, f64)> {
    let file =
        PolicyFile::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/hoap2/balance-policy.bin"))
            .expect("the shipped policy loads");
    let mut task = file.task.clone();
    task.max_steps = (seconds / 0.064) as usize;
    let plan = EvalPlan::standard(1, 11);
    let mut env: BalanceEnv = plan.env(&gait(), &SimConfig::default(), &task).expect("builds");
    let mut rows = Vec::new();
    let (outcome, _) = episode_watched(&mut env, &file.policy, &plan, 0, false, |env, t| {
        let truth = env.sim().truth();
        let [vx, vy, _] = truth.velocity_m_s;
        let yaw = truth.roll_pitch_yaw_rad[2];
        if t > 5.0 {
            rows.push((env.estimated_lateral_velocity_m_s(), -yaw.sin() * vx + yaw.cos() * vy, vy));
        }
    });
    assert!(!outcome.fell, "{outcome:?}");
    rows
}

fn stats(rows: &[(f64, f64, f64)], truth: impl Fn(&(f64, f64, f64)) -> f64) -> (f64, f64, f64) {
    let n = rows.len() as f64;
    let rms = (rows.iter().map(|r| truth(r).powi(2)).sum::<f64>() / n).sqrt();
    let err = (rows.iter().map(|r| (r.0 - truth(r)).powi(2)).sum::<f64>() / n).sqrt();
    let (me, mt) = (rows.iter().map(|r| r.0).sum::<f64>() / n, rows.iter().map(&truth).sum::<f64>() / n);
    let cov: f64 = rows.iter().map(|r| (r.0 - me) * (truth(r) - mt)).sum();
    let ve: f64 = rows.iter().map(|r| (r.0 - me).powi(2)).sum();
    let vt: f64 = rows.iter().map(|r| (truth(r) - mt).powi(2)).sum();
    (rms, err, cov / (ve * vt).sqrt())
}

#[test]
fn the_estimate_follows_the_true_lateral_velocity_across_the_heading() {
    // 30 s at 150%, a push and gyro noise, sampled every agent step after the start ramp.
    // Measured: truth across the heading 0.110 m/s RMS; the estimate is off by 0.014 m/s RMS
    // (correlation 0.993); the world's y is 0.050 m/s away from it, as the heading turns.
    let rows = walk(30.0);
    let (rms, err, r) = stats(&rows, |r| r.1);
    let (_, err_world, r_world) = stats(&rows, |r| r.2);
    eprintln!(
        "lateral velocity across the heading: truth {rms:.4} m/s RMS, estimate off by {err:.4} m/s RMS, \
         correlation {r:.3}; against the world's y: off by {err_world:.4}, correlation {r_world:.3}"
    );
    assert!(rows.len() > 300 && rms > 0.05, "the walk sways: {rms} m/s over {} steps", rows.len());
    assert!(r > 0.95 && err < 0.25 * rms, "estimate off by {err} m/s RMS (truth {rms}), correlation {r}");
}
