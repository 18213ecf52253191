//! The balance task: the walker's feedback pathways and ramps, the environment's episodes and
//! rewards, the policy file, determinism of training and of rounds, and the shipped policy
//! against no feedback (rapier, the default engine).

use controller::balance::env::{BalanceEnv, StateKind, TaskConfig, episode_rng};
use controller::balance::eval::{EvalPlan, evaluate};
use controller::balance::policy::{BalancePolicy, LinearPolicy, PolicyFile};
use controller::balance::train::{self, window_stats};
use controller::balance::walker::{FeedbackConfig, Pathway, Walker};
use controller::pcpg::gait::Gait;
use controller::rl::curve::Episode;
use controller::rl::env::Environment;
use proto::Joint;
use sim_backend::SimConfig;

fn gait() -> Gait {
    Gait::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/hoap2/gait.json"), None)
        .expect("the shipped gait loads")
}

fn shipped() -> PolicyFile {
    PolicyFile::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/hoap2/balance-policy.bin"))
        .expect("the shipped policy loads")
}

fn feedback(pathway: Pathway) -> FeedbackConfig {
    FeedbackConfig {
        pathway,
        gain: 5.0,
        limit: 0.8,
        ticks_per_step: 8,
        start_ramp_s: 0.0,
        step_scale: 1.0,
        sway_scale: 1.0,
        hip: 1.0,
        ankle: -1.0,
    }
}

#[test]
fn the_offset_pathway_moves_the_roll_joints_by_the_feedback_ramped_over_an_agent_step() {
    let mut with = Walker::new(gait(), 1.5, 0.0, feedback(Pathway::Offset));
    let mut without = with.clone();
    with.act(0.08);
    without.act(0.0);
    for k in 1..=10 {
        let (a, b) = (with.tick(), without.tick());
        // Linear over the 8 ticks of the agent step, then held.
        let f = 0.08 * f64::from(k.min(8)) / 8.0;
        for j in [Joint::LlegJoint2, Joint::RlegJoint2] {
            assert!((a[j] - b[j] - f).abs() < 1e-12, "tick {k}, {j}: {} vs {}", a[j] - b[j], f);
        }
        for j in [Joint::LlegJoint6, Joint::RlegJoint6] {
            assert!((a[j] - b[j] + f).abs() < 1e-12, "tick {k}, {j}");
        }
        // The other joints do not see it.
        assert_eq!(a[Joint::LlegJoint3], b[Joint::LlegJoint3]);
    }
    assert_eq!(with.feedback(), 0.08);
    // The limit holds.
    with.act(5.0);
    assert_eq!(with.feedback(), 0.8);
}

#[test]
fn the_amplitude_pathway_scales_the_roll_oscillation_and_the_ramp_grows_the_gait_from_its_mean() {
    // F = −0.5 with gain 5: each roll oscillator's radius settles where the Hopf term and the
    // feedback term cancel, (μ − r²)r + 5[(1 − 0.5)√μ − r] = 0 with μ = γ = 1, so the hip
    // roll's swing about its mean shrinks by that r (0.577), not by exactly 1 + F.
    let f = |r: f64| (1.0 - r * r) * r + 5.0 * (0.5 - r);
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 { lo = mid } else { hi = mid }
    }
    let r_star = 0.5 * (lo + hi);
    let mut cfg = feedback(Pathway::Amplitude);
    cfg.ankle = 1.0;
    let mut damped = Walker::new(gait(), 1.0, 0.0, cfg);
    let mut free = damped.clone();
    damped.act(-0.5);
    let (mut swing_d, mut swing_f) = (0.0f64, 0.0f64);
    let mean = free.gait().network.pcpg_offset(1);
    for k in 0..2000 {
        let (a, b) = (damped.tick(), free.tick());
        if k > 1000 {
            swing_d = swing_d.max((a[Joint::LlegJoint2] - mean).abs());
            swing_f = swing_f.max((b[Joint::LlegJoint2] - mean).abs());
        }
    }
    assert!((swing_d / swing_f - r_star).abs() < 0.02 * r_star, "{swing_d} vs {swing_f}, r* = {r_star}");
    // A 4 s ramp: the start pose is the cycle's mean, and halfway the swing is half.
    cfg.start_ramp_s = 4.0;
    let w = Walker::new(gait(), 1.0, 0.0, cfg);
    let start = w.start_pose();
    for (p, j) in controller::pcpg::gait::LEARNT_JOINTS.iter().enumerate() {
        assert!((start[*j] - w.gait().network.pcpg_offset(p)).abs() < 1e-12, "{j}");
    }
    let mut w = w;
    for _ in 0..250 {
        w.tick();
    }
    assert!((w.amplitude() - 0.5).abs() < 1e-9);
}

#[test]
fn an_episode_ends_at_the_cap_or_a_fall_with_the_thesis_rewards() {
    let mut task = TaskConfig::project(StateKind::Four);
    task.max_steps = 5;
    let mut env = BalanceEnv::new(gait(), SimConfig::default(), task.clone()).expect("builds");
    let obs = env.reset(&mut episode_rng(0, 0));
    assert_eq!(obs.as_slice().len(), 4);
    for k in 1..=5 {
        let s = env.step(2);
        assert!(!s.terminated);
        assert_eq!(s.truncated, k == 5);
        // Standing still, the tilt stays within the free band: no penalty.
        assert_eq!(s.reward, 0.0);
    }
    // The thesis's task with no feedback, full steps and no ramp, falls within 3 s at 150%,
    // and the fall pays the fall reward.
    let mut task = TaskConfig::thesis(StateKind::Three);
    task.max_steps = 100;
    let mut env = BalanceEnv::new(gait(), SimConfig::default(), task).expect("builds");
    env.reset(&mut episode_rng(0, 1));
    let mut last = None;
    for _ in 0..100 {
        let s = env.step(2);
        if s.terminated {
            last = Some(s);
            break;
        }
    }
    let s = last.expect("falls");
    assert_eq!(s.reward, -10.0);
    assert!(env.outcome().steps * 64 < 3000, "{:?}", env.outcome());
}

#[test]
fn policy_files_round_trip_and_refuse_other_versions_and_shapes() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("p.policy");
    let task = TaskConfig::project(StateKind::Three);
    let file = PolicyFile {
        task: task.clone(),
        policy: BalancePolicy::Linear(LinearPolicy {
            bias: -0.5,
            tilt: 1.0,
            tilt_rate: 0.1,
            ..LinearPolicy::default()
        }),
        made_by: "test".into(),
    };
    file.save(&path).expect("saves");
    assert_eq!(PolicyFile::load(&path).expect("loads"), file);
    let mut bytes = std::fs::read(&path).expect("read");
    bytes[8] = 7;
    std::fs::write(&path, &bytes).expect("write");
    assert!(PolicyFile::load(&path).expect_err("version").to_string().contains("version 7"));
    std::fs::write(&path, b"HOAP2RL\0\x01\0\0\0").expect("write");
    assert!(PolicyFile::load(&path).expect_err("magic").to_string().contains("not a balance policy"));
    // A SARSA policy whose weights do not fit its features and actions.
    let features = train::rbf_features(&task);
    let bad = PolicyFile {
        task,
        policy: BalancePolicy::Sarsa(controller::balance::policy::SarsaPolicy { features, weights: vec![0.0; 7] }),
        made_by: "test".into(),
    };
    bad.save(&path).expect("saves");
    assert!(PolicyFile::load(&path).expect_err("shape").to_string().contains("weights"));
}

#[test]
fn a_training_smoke_run_repeats_exactly_by_seed() {
    let mut task = TaskConfig::project(StateKind::Three);
    task.max_steps = 40;
    let sim = SimConfig::default();
    let a = train::train_sarsa(&gait(), &sim, &task, train::sarsa_params(), 4, 2, 7, |_| {}).expect("trains");
    let b = train::train_sarsa(&gait(), &sim, &task, train::sarsa_params(), 4, 2, 7, |_| {}).expect("trains");
    assert_eq!(a.history.len(), 4);
    let steps = |t: &train::Trained| t.history.iter().map(|e| (e.steps, e.ret)).collect::<Vec<_>>();
    assert_eq!(steps(&a), steps(&b));
    assert_eq!(a.policy, b.policy);
    let c = train::train_fqi(&gait(), &sim, &task, 4, 2, 7, None, |_| {}).expect("trains");
    assert_eq!(c.history.len(), 4);
}

#[test]
fn rounds_from_scratch_repeat_exactly_by_seed_and_pass_each_fit_on_as_the_next_prior() {
    use controller::balance::analysis::VelocitySource;
    use controller::balance::rounds::{self, RoundsPlan};
    let mut task = TaskConfig::project(StateKind::FourEstimated);
    task.max_steps = 25;
    let plan = RoundsPlan {
        rounds: 2,
        first_episodes: 2,
        episodes: 2,
        per_fit: 2,
        fit: EvalPlan::standard(2, 0),
        select: EvalPlan::standard(2, 100),
        velocity: VelocitySource::Estimated,
        seed: 5,
    };
    let sim = SimConfig::default();
    let run = || {
        let mut progress = Vec::new();
        let all =
            rounds::run(&gait(), &sim, &task, &plan, |r, p| progress.push((r, p.episodes)), |_| {}).expect("runs");
        (all, progress)
    };
    let (a, progress) = run();
    let (b, _) = run();
    assert_eq!(progress, [(1, 2), (2, 2)]);
    assert_eq!(a.len(), 2);
    let outline = |rs: &[rounds::Round]| {
        rs.iter()
            .map(|r| {
                let steps: Vec<usize> = r.trained.history.iter().map(|e| e.steps).collect();
                (steps, r.fqi_select.mean_steps, r.fit_select.as_ref().map(|f| f.mean_steps), r.trained.policy.clone())
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(outline(&a), outline(&b));
    // Round 2 collects its first episodes under round 1's fit: the same seed from scratch would
    // have repeated round 1.
    assert_ne!(a[0].trained.policy, a[1].trained.policy);
}

#[test]
fn window_statistics_follow_the_thesis_measure() {
    let history: Vec<Episode> =
        (0..300).map(|k| Episode { ret: 0.0, steps: if k < 150 { 100 } else { 400 } }).collect();
    let wall: Vec<f64> = (0..300).map(f64::from).collect();
    let (best, to_250, wall_250) = window_stats(&history, &wall, 150, 250.0);
    assert_eq!(best, 400.0);
    // The window ending at episode k has (k − 150) episodes of 400: mean ≥ 250 from k = 225.
    assert_eq!(to_250, Some(225));
    assert_eq!(wall_250, Some(224.0));
}

#[test]
fn the_shipped_policies_walk_further_than_no_feedback_at_150_percent() {
    // rapier, 1 ms: 16 s episodes, two seeds each, with noise and no push. The tuned constant,
    // and the linear fits of two learnt policies (one learnt from scratch) that read the
    // estimated lateral velocity.
    let load = |name: &str| {
        let file =
            PolicyFile::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/hoap2").join(name))
                .expect("the shipped policy loads");
        assert_eq!(file.task.state, StateKind::FourEstimated, "{name}");
        file
    };
    let plan = EvalPlan { push: None, ..EvalPlan::standard(2, 3) };
    let sim = SimConfig::default();
    for file in [shipped(), load("balance-policy-fit.bin"), load("balance-policy-scratch.bin")] {
        let mut task = file.task.clone();
        task.max_steps = 250;
        let (policy, _) = evaluate(&gait(), &sim, &task, &file.policy, &plan).expect("evaluates");
        let (none, _) = evaluate(&gait(), &sim, &task, &BalancePolicy::None, &plan).expect("evaluates");
        assert!(none.falls == 2 && none.mean_steps < 120.0, "no feedback: {none:?}");
        assert!(policy.falls == 0 && policy.mean_steps == 250.0, "{}: {policy:?}", file.made_by);
    }
}
