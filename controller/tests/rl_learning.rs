//! The learners on published problems: SARSA(λ) with tile coding and with RBFs on MountainCar,
//! with RBFs on CartPole-v1; Extra-Trees against scikit-learn on Friedman #1; fitted
//! Q-iteration on car-on-the-hill against value iteration; and the agent file.

use controller::rl::agent_file::{self, Agent};
use controller::rl::bench::{Algo, Outputs, run};
use controller::rl::env::Environment;
use controller::rl::envs::car_on_hill::ValueGrid;
use controller::rl::envs::{CarOnTheHill, EnvName};
use controller::rl::extra_trees::{ExtraTrees, ExtraTreesParams, Samples};
use controller::rl::fqi::{self, FittedQ, FqiParams};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[test]
fn sarsa_with_tile_coding_solves_mountaincar_for_most_seeds() {
    // Sutton and Barto's setting; solved = greedy mean of at least −110 over 100 episodes.
    let solved = (0..10)
        .filter(|&seed| run(EnvName::Mountaincar, Algo::Sarsa, seed, 500, None, |_, _| {}).expect("runs").solved)
        .count();
    assert!(solved >= 6, "{solved} of 10 seeds solved after 500 episodes");
}

#[test]
fn sarsa_with_rbf_features_solves_mountaincar() {
    for seed in 0..2 {
        let r = run(EnvName::Mountaincar, Algo::SarsaRbf, seed, 1000, None, |_, _| {}).expect("runs");
        assert!(r.solved, "{r:?}");
    }
}

#[test]
fn sarsa_with_rbf_features_solves_cartpole() {
    let r = run(EnvName::Cartpole, Algo::Sarsa, 0, 300, None, |_, _| {}).expect("runs");
    assert!(r.greedy_mean_return >= 475.0, "{r:?}");
}

#[test]
fn extra_trees_match_scikit_learn_on_friedman_1() {
    let d: serde_json::Value = serde_json::from_str(include_str!("data/friedman1.json")).expect("reference");
    let rows = |k: &str| -> Vec<f64> {
        d[k].as_array()
            .expect("rows")
            .iter()
            .flat_map(|r| r.as_array().expect("row").iter().map(|v| v.as_f64().expect("f64")))
            .collect()
    };
    let col =
        |k: &str| -> Vec<f64> { d[k].as_array().expect("col").iter().map(|v| v.as_f64().expect("f64")).collect() };
    let (x, y, xt, yt) = (rows("x_train"), col("y_train"), rows("x_test"), col("y_test"));
    let p = ExtraTreesParams {
        trees: d["trees"].as_u64().expect("M") as usize,
        k: d["k"].as_u64().expect("K") as usize,
        n_min: d["n_min"].as_u64().expect("n_min") as usize,
    };
    let ours: f64 = (0..5)
        .map(|seed| {
            let model = ExtraTrees::fit(Samples { x: &x, y: &y, d: 10 }, p, seed);
            xt.chunks(10).zip(&yt).map(|(row, t)| (model.predict(row) - t).powi(2)).sum::<f64>() / yt.len() as f64
        })
        .sum::<f64>()
        / 5.0;
    let theirs = d["sklearn_test_mse"].as_f64().expect("mse");
    assert!((ours - theirs).abs() <= 0.1 * theirs, "test MSE {ours} vs scikit-learn's {theirs}");
}

#[test]
fn fitted_q_iteration_climbs_the_hill_and_approaches_value_iteration() {
    let mut env = CarOnTheHill::default();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let data = fqi::collect(&mut env, 300, &mut rng, None);
    let mut q = FittedQ::new(
        2,
        2,
        FqiParams {
            trees: ExtraTreesParams { trees: 20, k: 3, n_min: 2 },
            // Q_N sees N steps ahead, and the top is 19 steps away.
            iterations: 30,
            gamma: 0.95,
            freeze_after: None,
        },
    );
    q.fit(&data, 1, |_, _| {});
    // The greedy policy from (−0.5, 0) reaches the top.
    let mut obs = env.eval_reset(&mut rng);
    let mut steps = 0;
    let reward = loop {
        let s = env.step(q.greedy(obs.as_slice(), &mut rng));
        steps += 1;
        if s.terminated || s.truncated {
            break s.reward;
        }
        obs = s.obs;
    };
    assert_eq!(reward, 1.0, "reached the top in {steps} steps");
    // Its value estimate is within 0.04 of the value-iteration baseline (0.40 ≈ γ¹⁸).
    let baseline = ValueGrid::solve(201, 201, 0.95, 1e-7).value(-0.5, 0.0);
    let estimate = q.value(&[-0.5, 0.0]);
    eprintln!(
        "FQI: top reached in {steps} steps; V(−0.5, 0) {estimate:.3} vs value iteration {baseline:.3}, gap {:.3}",
        (estimate - baseline).abs()
    );
    assert!((estimate - baseline).abs() < 0.04, "FQI {estimate} vs value iteration {baseline}");
}

#[test]
fn car_on_the_hill_is_solved_only_by_reaching_the_top() {
    // One SARSA episode or two FQI episodes do not teach the climb: the greedy policy times out
    // (return 0) or leaves the hill, and neither counts as solved.
    for seed in 0..3 {
        let r = run(EnvName::CarOnTheHill, Algo::Sarsa, seed, 1, None, |_, _| {}).expect("runs");
        assert!(!r.solved && r.episodes_to_solve.is_none(), "{r:?}");
        let r = run(EnvName::CarOnTheHill, Algo::Fqi, seed, 2, None, |_, _| {}).expect("runs");
        assert!(!r.solved && r.episodes_to_solve.is_none(), "{r:?}");
        let car = r.car_on_the_hill.expect("car scores");
        assert!(car.grid_discounted_return < car.grid_optimal_return, "{car:?}");
    }
}

#[test]
fn agent_files_round_trip_and_refuse_other_versions() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = Outputs::in_dir(dir.path(), "mountaincar", Algo::Sarsa, 3);
    let r = run(EnvName::Mountaincar, Algo::Sarsa, 3, 20, Some(&out), |_, _| {}).expect("runs");
    assert_eq!(r.episodes, 20);
    let (env, agent) = agent_file::load(&out.agent).expect("loads");
    assert_eq!(env, "mountaincar");
    assert!(matches!(agent, Agent::Sarsa { actions: 3, .. }));
    assert!(out.curve_json.exists() && out.curve_svg.exists());
    let mut bytes = std::fs::read(&out.agent).expect("read");
    bytes[8] = 9;
    std::fs::write(&out.agent, &bytes).expect("write");
    let e = agent_file::load(&out.agent).expect_err("version").to_string();
    assert!(e.contains("version 9"), "{e}");
    std::fs::write(&out.agent, b"not an agent").expect("write");
    assert!(agent_file::load(&out.agent).expect_err("magic").to_string().contains("not an agent file"));
}
