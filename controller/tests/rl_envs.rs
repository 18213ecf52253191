//! The benchmark environments against their reference definitions: Gymnasium's traces
//! (recorded by `scripts/rl/gym_traces.py`, committed) replayed within 1e-9, and
//! car-on-the-hill against Ernst et al.'s definition.

use controller::rl::env::Environment;
use controller::rl::envs::car_on_hill::{self, ValueGrid};
use controller::rl::envs::{Acrobot, CarOnTheHill, CartPole, MountainCar};
use serde_json::Value;

fn traces() -> Value {
    serde_json::from_str(include_str!("data/gym_traces.json")).expect("trace file")
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().expect("array").iter().map(|x| x.as_f64().expect("number")).collect()
}

/// Replays one recorded trace on `env` (already set to the recorded initial state).
fn replay<E: Environment>(env: &mut E, trace: &Value, state: impl Fn(&E) -> Vec<f64>) -> usize {
    let name = trace["env"].as_str().expect("env");
    let steps = trace["steps"].as_array().expect("steps");
    for (k, step) in steps.iter().enumerate() {
        let a = step["action"].as_u64().expect("action") as usize;
        let s = env.step(a);
        let (got, want) = (state(env), floats(&step["state"]));
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() <= 1e-9, "{name} seed {} step {k}: {got:?} vs {want:?}", trace["seed"]);
        }
        assert_eq!(s.reward, step["reward"].as_f64().expect("reward"), "{name} step {k} reward");
        assert_eq!(s.terminated, step["terminated"].as_bool().expect("terminated"), "{name} step {k}");
        assert_eq!(s.truncated, step["truncated"].as_bool().expect("truncated"), "{name} step {k}");
    }
    steps.len()
}

#[test]
fn gymnasium_traces_replay_within_1e9() {
    let t = traces();
    let mut checked = 0;
    for trace in t["traces"].as_array().expect("traces") {
        let init = floats(&trace["initial"]);
        checked += match trace["env"].as_str().expect("env") {
            "mountaincar" => {
                let mut e = MountainCar::default();
                e.set_state([init[0], init[1]]);
                replay(&mut e, trace, |e| e.state.to_vec())
            }
            "cartpole" => {
                let mut e = CartPole::default();
                e.set_state([init[0], init[1], init[2], init[3]]);
                replay(&mut e, trace, |e| e.state.to_vec())
            }
            "acrobot" => {
                let mut e = Acrobot::default();
                e.set_state([init[0], init[1], init[2], init[3]]);
                replay(&mut e, trace, |e| e.state.to_vec())
            }
            other => panic!("unknown env {other}"),
        };
    }
    assert!(checked > 1500, "{checked} steps checked");
}

#[test]
fn car_on_the_hill_follows_ernst_et_al() {
    // The hill and its regimes.
    assert_eq!(car_on_hill::hill(-0.5), -0.25);
    assert!((car_on_hill::hill(0.5) - 0.5 / 2.25f64.sqrt()).abs() < 1e-15);
    assert_eq!(car_on_hill::reward(1.01, 0.0), (1.0, true));
    assert_eq!(car_on_hill::reward(1.01, 3.1), (-1.0, true));
    assert_eq!(car_on_hill::reward(-1.01, 0.0), (-1.0, true));
    assert_eq!(car_on_hill::reward(0.3, -2.0), (0.0, false));
    // Released at rest at the bottom of the valley (H′(−0.5) = 0), with no force it stays.
    let (p, s) = car_on_hill::transition(-0.5, 0.0, 0.0);
    assert!((p + 0.5).abs() < 1e-12 && s.abs() < 1e-12);
    // Pushing right from rest: x ≈ x0 + ½ a t², a = u/m at the flat bottom.
    let (p, _) = car_on_hill::transition(-0.5, 0.0, 4.0);
    assert!((p - (-0.5 + 0.5 * 4.0 * 0.01)).abs() < 2e-3, "{p}");
    let mut env = CarOnTheHill::default();
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
    assert_eq!(env.eval_reset(&mut rng).as_slice(), &[-0.5, 0.0]);
}

#[test]
fn value_iteration_converges_with_the_grid() {
    let coarse = ValueGrid::solve(101, 101, 0.95, 1e-7).value(-0.5, 0.0);
    let fine = ValueGrid::solve(201, 201, 0.95, 1e-7).value(-0.5, 0.0);
    // The optimal policy reaches the top from (−0.5, 0) in 17 steps: γ¹⁶ = 0.4401.
    assert!((fine - 0.95f64.powi(16)).abs() < 0.005, "{fine}");
    assert!((fine - coarse).abs() < 0.005);
}
