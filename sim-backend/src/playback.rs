//! Open-loop playback of a vendor motion on the simulated robot, and step counting.
//!
//! [`play`] streams a [`Motion`] to a [`Sim`] at a speed factor (1.0 is the recorded speed; the
//! thesis walked at 1.5), commanding a new pose every `command_period_s` as a controller would,
//! and reports how far and how long the robot walked, how many steps it took and whether it fell.

use proto::motion::Motion;
use serde::Serialize;

use crate::sim::{Fall, Sim};

/// Counts steps from the foot forces: a step is a touchdown, a foot going from unloaded
/// (< 2 N) to loaded (> 10 N). The HOAP-2 weighs about 70 N.
#[derive(Clone, Copy, Debug, Default)]
pub struct StepCounter {
    airborne: [bool; 2],
    steps: u32,
}

impl StepCounter {
    /// Unloaded below this force (N).
    pub const LIFT_N: f64 = 2.0;
    /// Loaded above this force (N).
    pub const TOUCH_N: f64 = 10.0;

    /// Feeds one `[left, right]` foot-force reading; returns the steps so far.
    pub fn update(&mut self, foot_force_n: [f64; 2]) -> u32 {
        for (airborne, f) in self.airborne.iter_mut().zip(foot_force_n) {
            if *airborne && f > Self::TOUCH_N {
                *airborne = false;
                self.steps += 1;
            } else if !*airborne && f < Self::LIFT_N {
                *airborne = true;
            }
        }
        self.steps
    }

    /// Steps counted.
    pub fn steps(&self) -> u32 {
        self.steps
    }
}

/// A push during playback.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PlannedPush {
    /// When it starts (s after the start).
    pub at_s: f64,
    /// Force on the torso, world frame (N).
    pub force_n: [f64; 3],
    /// How long (s).
    pub duration_s: f64,
}

/// What a playback did.
#[derive(Clone, Debug, Serialize)]
pub struct WalkResult {
    /// Forward travel of the torso (m, world x).
    pub walked_m: f64,
    /// Sideways drift of the torso (m, world y).
    pub drift_m: f64,
    /// Time until the fall, or the whole motion (s).
    pub duration_s: f64,
    /// Touchdowns counted.
    pub steps: u32,
    /// Whether and how it fell.
    pub fell: Option<String>,
}

fn describe(f: Fall) -> String {
    match f {
        Fall::Tilt(t) => format!("torso tilted {t:.2} rad"),
        Fall::BodyContact => "a body other than a foot touched the ground".to_owned(),
    }
}

/// Plays `motion` at `speed` from the current state of `sim` (reset it first), commanding a new
/// pose every `command_period_s`, with an optional push. Stops at the first fall.
pub fn play(
    sim: &mut Sim,
    motion: &Motion,
    speed: f64,
    command_period_s: f64,
    push: Option<PlannedPush>,
) -> WalkResult {
    play_watched(sim, motion, speed, command_period_s, push, |_, _| {})
}

/// [`play`], calling `watch(sim, t)` after every physics step (at time `t` s, the step's end).
pub fn play_watched(
    sim: &mut Sim,
    motion: &Motion,
    speed: f64,
    command_period_s: f64,
    push: Option<PlannedPush>,
    mut watch: impl FnMut(&Sim, f64),
) -> WalkResult {
    let duration_s = motion.duration_s() / speed;
    let steps = (duration_s / sim.step_s()).round() as u64;
    let per_command = ((command_period_s / sim.step_s()).round() as u64).max(1);
    let mut counter = StepCounter::default();
    let mut fell = None;
    let mut pushed = false;
    let mut t = 0.0;
    for k in 0..steps {
        t = k as f64 * sim.step_s();
        if k % per_command == 0 {
            sim.set_targets(&motion.sample(t * speed));
        }
        if let Some(p) = push
            && !pushed
            && t >= p.at_s
        {
            sim.push(p.force_n, p.duration_s);
            pushed = true;
        }
        sim.step();
        watch(sim, t + sim.step_s());
        counter.update(sim.foot_forces_n());
        if let Some(f) = sim.fall() {
            fell = Some(describe(f));
            break;
        }
    }
    let truth = sim.truth();
    WalkResult {
        walked_m: truth.position_m[0],
        drift_m: truth.position_m[1],
        duration_s: t + sim.step_s(),
        steps: counter.steps(),
        fell,
    }
}

#[cfg(test)]
mod tests {
    use super::StepCounter;

    #[test]
    fn touchdowns_are_counted_once_with_hysteresis() {
        let mut c = StepCounter::default();
        // Both feet loaded; the left lifts, jitters around 5 N in the air, lands; the right does the same.
        for f in [[35.0, 35.0], [1.0, 69.0], [5.0, 65.0], [1.5, 68.0], [30.0, 40.0], [40.0, 1.0], [40.0, 12.0]] {
            c.update(f);
        }
        assert_eq!(c.steps(), 2);
    }
}
