//! The benchmark environments against their reference definitions: Gymnasium's traces
//! (recorded by `scripts/rl/gym_traces.py`, committed) replayed bit for bit, and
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

/// Replays one recorded trace on `env` (already set to the recorded initial state) and returns
/// the largest state difference at each step; rewards and flags must match exactly.
fn replay<E: Environment>(env: &mut E, trace: &Value, state: impl Fn(&E) -> Vec<f64>) -> Vec<f64> {
    let name = trace["env"].as_str().expect("env");
    let steps = trace["steps"].as_array().expect("steps");
    let mut distance = Vec::with_capacity(steps.len());
    for (k, step) in steps.iter().enumerate() {
        let a = step["action"].as_u64().expect("action") as usize;
        let s = env.step(a);
        let (got, want) = (state(env), floats(&step["state"]));
        distance.push(got.iter().zip(&want).map(|(g, w)| (g - w).abs()).fold(0.0, f64::max));
        assert_eq!(s.reward, step["reward"].as_f64().expect("reward"), "{name} step {k} reward");
        assert_eq!(s.terminated, step["terminated"].as_bool().expect("terminated"), "{name} step {k}");
        assert_eq!(s.truncated, step["truncated"].as_bool().expect("truncated"), "{name} step {k}");
    }
    distance
}

/// Replays `trace` on the environment it names.
fn replay_named(trace: &Value) -> Vec<f64> {
    let init = floats(&trace["initial"]);
    match trace["env"].as_str().expect("env") {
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
    }
}

fn named<'a>(t: &'a Value, name: &str) -> &'a Value {
    t["traces"].as_array().expect("traces").iter().find(|x| x["name"] == name).expect("named trace")
}

#[test]
fn gymnasium_traces_replay_bit_for_bit() {
    // Same operations in the same order as Gymnasium's f64 code: every state of every trace,
    // 500 balanced CartPole steps included, is the same double.
    let t = traces();
    let mut checked = 0;
    for trace in t["traces"].as_array().expect("traces") {
        let d = replay_named(trace);
        let worst = d.iter().copied().fold(0.0, f64::max);
        assert_eq!(worst, 0.0, "{} seed {}", trace["env"], trace["seed"]);
        checked += d.len();
    }
    assert!(checked > 2500, "{checked} steps checked");
}

#[test]
fn an_episode_that_ends_on_its_last_step_is_terminated_and_truncated() {
    // Gymnasium's TimeLimit sets truncated on step 200 even when that step reaches the goal.
    let t = traces();
    let trace = named(&t, "mountaincar-last-step");
    let steps = trace["steps"].as_array().expect("steps");
    assert_eq!(steps.len(), 200);
    assert_eq!((steps[199]["terminated"].as_bool(), steps[199]["truncated"].as_bool()), (Some(true), Some(true)));
    // replay() asserts both flags at every step.
    assert!(replay_named(trace).iter().all(|d| *d <= 1e-9));
}

#[test]
fn over_500_cartpole_steps_one_ulp_grows_to_a_millimetre() {
    // Why bit-for-bit matters: Gymnasium itself, started one ulp away in the pole angle and
    // given the same actions, ends 1.3e-3 away after 500 steps. A replay that only matched
    // to rounding would drift as far; a check "within 1e-9" holds for short traces only.
    let t = traces();
    let twin = floats(&named(&t, "cartpole-long")["ulp_twin_distance"]);
    assert!(twin[99] < 1e-15 && twin[299] > 1e-11 && twin[499] > 1e-4, "{} {} {}", twin[99], twin[299], twin[499]);
    eprintln!("Gymnasium vs its 1-ulp twin: step 100 {:e}, 300 {:e}, 500 {:e}", twin[99], twin[299], twin[499]);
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
fn value_iteration_converges_with_the_grid_and_its_policy_takes_19_steps() {
    let coarse = ValueGrid::solve(101, 101, 0.95, 1e-7);
    let fine = ValueGrid::solve(201, 201, 0.95, 1e-7);
    // With Ernst et al.'s force term u / (m (1 + H′²)) the fastest way up from (−0.5, 0) takes
    // 19 steps (the implementations that cite them agree): V = γ¹⁸ = 0.3972.
    let v = fine.value(-0.5, 0.0);
    assert!((v - 0.95f64.powi(18)).abs() < 0.005, "{v}");
    assert!((v - coarse.value(-0.5, 0.0)).abs() < 0.005);
    // Acting greedily on the grid's values gets there in that many steps.
    let greedy = |s: &[f64]| {
        let value = |u: f64| {
            let (p, v) = car_on_hill::transition(s[0], s[1], u);
            match car_on_hill::reward(p, v) {
                (r, true) => r,
                (r, false) => r + 0.95 * fine.value(p, v),
            }
        };
        usize::from(value(4.0) > value(-4.0))
    };
    let (ret, steps) = car_on_hill::discounted_return([-0.5, 0.0], greedy);
    assert_eq!(steps, 19, "return {ret}");
    assert!((ret - 0.95f64.powi(18)).abs() < 1e-12);
    eprintln!("value iteration: V(−0.5, 0) = {v:.4}, greedy policy {steps} steps, grid mean {:.4}", fine.grid_mean());
}
