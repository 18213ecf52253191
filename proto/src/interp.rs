//! Joint targets between commands: linear interpolation over the command's horizon, then the
//! 5 rad/s speed limit and the joint limits.
//!
//! The thesis's kernel module did the same between the controller's commands (§4.1.1): the
//! controller sends a pose every 8 ms and the robot gets a new position every 1 ms. It lives in
//! `proto` so that the robot-server's loop and the controller's in-process simulation move the
//! joints between commands in exactly the same way.

use crate::joint::{Joint, JointAngles, MAX_VELOCITY_RAD_S};

/// The loop's current joint targets and where they are heading. Allocation-free.
#[derive(Clone, Debug)]
pub struct Interpolator {
    output: JointAngles,
    start: JointAngles,
    goal: JointAngles,
    horizon_cycles: u64,
    elapsed_cycles: u64,
    max_step_rad: f64,
}

impl Interpolator {
    /// Holds `pose` (clamped into the limits); `period_s` sets the per-cycle speed limit.
    pub fn new(pose: &JointAngles, period_s: f64) -> Self {
        let pose = pose.clamped_to_limits();
        Interpolator {
            output: pose,
            start: pose,
            goal: pose,
            horizon_cycles: 0,
            elapsed_cycles: 0,
            max_step_rad: MAX_VELOCITY_RAD_S * period_s,
        }
    }

    /// The targets of the last step.
    pub fn output(&self) -> &JointAngles {
        &self.output
    }

    /// Stops where the targets are now: never extrapolates, never finishes a move.
    pub fn hold(&mut self) {
        self.start = self.output;
        self.goal = self.output;
        self.horizon_cycles = 0;
        self.elapsed_cycles = 0;
    }

    /// Jumps to `pose` (clamped) and holds it; for a reset, when the robot is already there.
    pub fn reset_to(&mut self, pose: &JointAngles) {
        self.output = pose.clamped_to_limits();
        self.hold();
    }

    /// Heads from the current targets to `goal` (clamped), reaching it after `horizon_cycles`.
    pub fn set_goal(&mut self, goal: &JointAngles, horizon_cycles: u64) {
        self.start = self.output;
        self.goal = goal.clamped_to_limits();
        self.horizon_cycles = horizon_cycles;
        self.elapsed_cycles = 0;
    }

    /// Advances by `periods` cycles and returns the new targets.
    pub fn step(&mut self, periods: u64) -> &JointAngles {
        self.elapsed_cycles = (self.elapsed_cycles + periods).min(self.horizon_cycles);
        let frac = if self.horizon_cycles == 0 { 1.0 } else { self.elapsed_cycles as f64 / self.horizon_cycles as f64 };
        let max_step = self.max_step_rad * periods as f64;
        for j in Joint::ALL {
            let ideal = self.start[j] + (self.goal[j] - self.start[j]) * frac;
            let step = (ideal - self.output[j]).clamp(-max_step, max_step);
            self.output[j] = j.limits().clamp(self.output[j] + step);
        }
        &self.output
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PERIOD_S: f64 = 0.001;

    #[test]
    fn reaches_the_goal_linearly_over_the_horizon() {
        let mut i = Interpolator::new(&JointAngles::splat(0.0), PERIOD_S);
        let mut goal = JointAngles::splat(0.0);
        goal[Joint::LlegJoint4] = 0.02; // 2.5 rad/s over 8 ms: under the speed limit
        i.set_goal(&goal, 8);
        for k in 1..=8 {
            let out = i.step(1)[Joint::LlegJoint4];
            assert!((out - 0.02 * f64::from(k) / 8.0).abs() < 1e-12, "cycle {k}: {out}");
        }
        assert_eq!(i.step(1)[Joint::LlegJoint4], 0.02);
    }

    #[test]
    fn speed_is_limited_to_five_rad_per_second() {
        let mut i = Interpolator::new(&JointAngles::splat(0.0), PERIOD_S);
        let mut goal = JointAngles::splat(0.0);
        goal[Joint::LlegJoint4] = 1.0;
        i.set_goal(&goal, 0);
        let mut prev = 0.0;
        for _ in 0..100 {
            let out = i.step(1)[Joint::LlegJoint4];
            assert!(out - prev <= 0.005 + 1e-12);
            prev = out;
        }
        assert!((prev - 0.5).abs() < 1e-9, "100 ms at 5 rad/s is 0.5 rad, got {prev}");
        // Skipped periods allow proportionally more travel, never more speed.
        assert!((i.step(3)[Joint::LlegJoint4] - 0.515).abs() < 1e-9);
    }

    #[test]
    fn hold_stops_mid_move_and_limits_are_kept() {
        let mut i = Interpolator::new(&JointAngles::splat(0.0), PERIOD_S);
        let mut goal = JointAngles::splat(0.0);
        goal[Joint::LlegJoint4] = 0.04;
        i.set_goal(&goal, 8);
        i.step(4);
        i.hold();
        let held = i.output()[Joint::LlegJoint4];
        assert!((held - 0.02).abs() < 1e-12);
        for _ in 0..10 {
            assert_eq!(i.step(1)[Joint::LlegJoint4], held);
        }
        // A pose beyond the limits is clamped, however it arrives.
        let mut wild = JointAngles::splat(0.0);
        wild[Joint::LlegJoint4] = -3.0;
        i.reset_to(&wild);
        assert_eq!(i.output()[Joint::LlegJoint4], Joint::LlegJoint4.limits().min_rad);
    }
}
