//! Reinforcement-learning speed, one JSON line each:
//! - SARSA(λ) agent steps per second (features, action values, ε-greedy choice, trace and weight
//!   update; no environment) on the 4-D RBF grid of the HOAP-2 balance task: phase (periodic,
//!   12 centres), lateral tilt (9), previous feedback (7), lateral velocity (7), width 0.7
//!   spacings, truncated to the 3 nearest centres per dimension (81 active), 5 actions;
//! - one fitted-Q-iteration iteration (targets and a 50-tree Extra-Trees fit) on 10⁵ tuples,
//!   and one with the tree structures frozen (targets and leaf refit only).
//!
//!     cargo bench -p controller --bench rl_speed

use std::time::Instant;

use controller::rl::env::Obs;
use controller::rl::extra_trees::ExtraTreesParams;
use controller::rl::fqi::{FittedQ, FqiParams, Transition};
use controller::rl::policy::Exploration;
use controller::rl::rbf::RbfGrid;
use controller::rl::sarsa::{Sarsa, SarsaParams, Traces};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn balance_grid() -> RbfGrid {
    let tau = std::f64::consts::TAU;
    RbfGrid::new(&[0.0, -0.3, -0.5, -0.5], &[tau, 0.3, 0.5, 0.5], &[12, 9, 7, 7], 0.7)
        .expect("grid")
        .periodic(0)
        .normalized(true)
        // Truncated beyond the nearest centre on each side (1.4 widths = 0.98 spacings): 3
        // centres per dimension, 81 active features; the next centre out would weigh 1.7%.
        .cutoff(1.4)
}

fn sarsa_steps_per_s() -> serde_json::Value {
    let grid = balance_grid();
    let active = controller::rl::features::Features::max_active(&grid);
    let params = SarsaParams {
        alpha: 0.1,
        lambda: 0.9,
        gamma: 0.99,
        traces: Traces::Replacing,
        exploration: Exploration::EpsilonGreedy { epsilon: 0.05, decay: 1.0, min: 0.05 },
        initial_weight: 0.0,
    };
    let mut agent = Sarsa::new(grid, 5, params);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    // A smooth state trajectory, as the 64 ms balance steps produce.
    let state = |k: usize| {
        let t = k as f64 * 0.064;
        Obs::new(&[
            (2.5 * t) % std::f64::consts::TAU,
            0.1 * (2.5 * t).sin(),
            0.2 * (0.3 * t).sin(),
            0.2 * (2.5 * t).cos(),
        ])
    };
    let mut a = agent.begin(&state(0), &mut rng);
    let n = 300_000;
    let t0 = Instant::now();
    for k in 1..=n {
        a = agent.step(a, -0.01, Some(&state(k)), &mut rng);
    }
    let s = t0.elapsed().as_secs_f64();
    serde_json::json!({ "bench": "sarsa_agent_steps", "grid": [12, 9, 7, 7], "actions": 5, "active_features": active,
        "steps": n, "steps_per_s": n as f64 / s })
}

/// One FQI iteration's cost, and where it goes.
#[derive(serde::Serialize)]
struct FqiBench {
    bench: &'static str,
    tuples: usize,
    trees: usize,
    k: usize,
    n_min: usize,
    threads: usize,
    first_iteration_s: f64,
    /// The second iteration: targets from the first Q, then new trees grown.
    iteration_s: f64,
    iteration_targets_s: f64,
    iteration_tree_growth_s: f64,
    /// The third: the structures kept, the leaves refitted.
    iteration_frozen_structure_s: f64,
}

fn fqi_iteration_s() -> serde_json::Value {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let data: Vec<Transition> = (0..100_000)
        .map(|_| {
            let s: [f64; 4] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
            let a = rng.random_range(0..5);
            let s2: [f64; 4] = std::array::from_fn(|i| s[i] + 0.05 * rng.random_range(-1.0..1.0));
            Transition { s: Obs::new(&s), a, r: -(s[1] * s[1]), s2: Obs::new(&s2), terminal: false, last: false }
        })
        .collect();
    // Iterations 1 and 2 grow new trees; iteration 3 keeps their structure and refits the leaves.
    let params = FqiParams {
        trees: ExtraTreesParams { trees: 50, k: 5, n_min: 2 },
        iterations: 3,
        gamma: 0.95,
        freeze_after: Some(2),
    };
    let mut q = FittedQ::new(5, 4, params);
    let mut times = Vec::new();
    q.fit(&data, 3, |_, s| times.push(s));
    serde_json::to_value(FqiBench {
        bench: "fqi_iteration",
        tuples: data.len(),
        trees: 50,
        k: 5,
        n_min: 2,
        threads: rayon::current_num_threads(),
        first_iteration_s: times[0].total_s(),
        iteration_s: times[1].total_s(),
        iteration_targets_s: times[1].targets_s,
        iteration_tree_growth_s: times[1].regression_s,
        iteration_frozen_structure_s: times[2].total_s(),
    })
    .expect("plain numbers serialise")
}

fn main() {
    println!("{}", sarsa_steps_per_s());
    println!("{}", fqi_iteration_s());
}
