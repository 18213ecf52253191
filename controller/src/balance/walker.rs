//! The walking controller: the learnt PCPG gait, the lateral feedback on its hip-roll and
//! ankle-roll PCPGs, and the agent-step bookkeeping; sensor readings in, joint targets out.
//!
//! It knows nothing about where its sensors come from. The in-process environment
//! ([`super::env`]) and the TCP walker drive the same type; only the plant differs.
//!
//! Time runs in controller ticks of 8 ms (the network integrates one RK4 step per tick) and
//! agent steps of 8 ticks (64 ms, thesis §3.3). At each agent step an action changes the
//! feedback F by Δ from a small discrete set; over the next 8 ticks the applied feedback moves
//! linearly from its old value to the new one. How F enters the network is the pathway
//! ([`Pathway`], `docs/decisions.md` §36):
//!
//! - radius (the thesis's): both hip-roll PCPGs get the percentage-radius feedback
//!   `g·[(1 + w_h·F·s)√μ − r]` and both ankle-roll PCPGs `g·[(1 + w_a·F·s)√μ − r]`, where `s`
//!   is the side of its mean the left hip roll's oscillation is on (±1);
//! - offset: both hip rolls get `w_h·F` added to their output and both ankle rolls `w_a·F`.
//!
//! The thesis's weights are `w_h = 1`, `w_a = −1`.

use proto::JointAngles;
use serde::{Deserialize, Serialize};

use crate::pcpg::Feedback;
use crate::pcpg::gait::{Gait, LEARNT_JOINTS};

/// Controller tick (s): the network's step and the command period.
pub const TICK_S: f64 = 0.008;
/// Ticks per agent step in the thesis: 64 ms.
pub const TICKS_PER_STEP: u32 = 8;

/// Network indices (in [`crate::pcpg::gait::LEARNT_JOINTS`]) of the left and right hip roll.
const HIP_ROLL: [usize; 2] = [1, 6];
/// Network indices of the left and right ankle roll.
const ANKLE_ROLL: [usize; 2] = [4, 9];
/// Network indices of the sagittal PCPGs: hip pitch, knee and ankle pitch of both legs, and the
/// arm swing.
const SAGITTAL: [usize; 8] = [0, 2, 3, 5, 7, 8, 10, 11];

/// How the balance feedback F enters the gait.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Pathway {
    /// The thesis's percentage-radius feedback on the roll PCPGs' oscillators (gain g).
    Radius,
    /// An angle added to the roll PCPGs' outputs (rad).
    Offset,
    /// The percentage-radius feedback without the side factor: F scales the roll PCPGs'
    /// oscillation (1 + w·F).
    Amplitude,
}

/// The feedback's constants.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FeedbackConfig {
    /// The pathway.
    pub pathway: Pathway,
    /// The radius pathway's gain g (1/s); the thesis used 1.
    pub gain: f64,
    /// |F| never exceeds this (a fraction of √μ for the radius pathway, rad for the offset).
    pub limit: f64,
    /// Controller ticks per agent step: the feedback ramps to its new value over this many
    /// (the thesis: 8, 64 ms).
    pub ticks_per_step: u32,
    /// The gait's oscillation grows from nothing to its full amplitude over this long at the
    /// start of an episode (s), from the stance at the cycle's mean; 0 starts at full amplitude.
    pub start_ramp_s: f64,
    /// Scales the oscillation of the sagittal PCPGs (hip pitch, knee, ankle pitch, arm swing):
    /// the step length. 1 keeps the learnt gait.
    pub step_scale: f64,
    /// Scales the oscillation of the roll PCPGs (hip and ankle roll): the lateral sway the
    /// feedback starts from. 1 keeps the learnt gait.
    pub sway_scale: f64,
    /// How much of F goes to both hip rolls (the thesis: +1).
    pub hip: f64,
    /// How much of F goes to both ankle rolls (the thesis: −1).
    pub ankle: f64,
}

/// What the walker needs to know of the robot at an agent step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sensed {
    /// Lateral tilt of the upper body (rad; positive: the right side down), from the gyro.
    pub roll_rad: f64,
    /// Lateral (world y) velocity of the upper body (m/s), if the policy uses it.
    pub lateral_velocity_m_s: f64,
}

/// The gait with its balance feedback.
#[derive(Clone, Debug)]
pub struct Walker {
    gait: Gait,
    start: Vec<f64>,
    start_speed: f64,
    speed: f64,
    config: FeedbackConfig,
    from: f64,
    to: f64,
    tick: u32,
    time_s: f64,
}

impl Walker {
    /// A walker over `gait` running at `speed` times the speed the gait learnt. Every episode
    /// starts from the network state the gait reaches, running free at its own speed, when the
    /// first oscillator's phase first passes `start_phase_rad` (from the state it holds now).
    pub fn new(gait: Gait, speed: f64, start_phase_rad: f64, config: FeedbackConfig) -> Walker {
        let mut gait = gait;
        gait.network.set_learning(false);
        gait.network.set_coupling(true);
        advance_to_phase(&mut gait, start_phase_rad);
        let start = gait.network.state().to_vec();
        let start_speed = gait.network.speed();
        let mut w = Walker { gait, start, start_speed, speed, config, from: 0.0, to: 0.0, tick: 0, time_s: 0.0 };
        w.reset();
        w
    }

    /// Back to the start: the network's start state at the walker's speed, no feedback.
    pub fn reset(&mut self) {
        // The start state came from this network, so its length fits.
        let _ = self.gait.network.set_state(&self.start);
        self.gait.network.set_speed_factor_unscaled(self.start_speed);
        self.gait.network.set_speed(self.speed);
        self.from = 0.0;
        self.to = 0.0;
        self.tick = self.config.ticks_per_step;
        self.time_s = 0.0;
        self.apply(0.0);
    }

    /// How much of the gait's oscillation is applied now (0 to 1, the start ramp).
    pub fn amplitude(&self) -> f64 {
        if self.config.start_ramp_s > 0.0 { (self.time_s / self.config.start_ramp_s).min(1.0) } else { 1.0 }
    }

    /// The targets now: the network's, with its oscillation scaled by the start ramp and by the
    /// step and sway scales.
    pub fn targets(&self) -> JointAngles {
        let mut out = self.gait.targets();
        let ramp = self.amplitude();
        if ramp < 1.0 || self.config.step_scale != 1.0 || self.config.sway_scale != 1.0 {
            let net = &self.gait.network;
            for (p, j) in LEARNT_JOINTS.iter().enumerate() {
                let k = ramp
                    * if SAGITTAL.contains(&p) {
                        self.config.step_scale
                    } else if HIP_ROLL.contains(&p) || ANKLE_ROLL.contains(&p) {
                        self.config.sway_scale
                    } else {
                        1.0
                    };
                let feedback = out[*j] - net.output_without_feedback(p);
                let mean = net.pcpg_offset(p);
                out[*j] = mean + k * (net.output_without_feedback(p) - mean) + feedback;
            }
        }
        out
    }

    /// The joint targets at the start of an episode (the pose the robot must stand in).
    pub fn start_pose(&self) -> JointAngles {
        let mut w = self.clone();
        w.reset();
        w.targets()
    }

    /// Changes the walking speed (a factor of the speed the gait learnt) smoothly, from now on;
    /// a reset goes back to the speed the walker was made with.
    pub fn set_speed(&mut self, factor: f64) {
        if factor.is_finite() && factor > 0.0 {
            self.gait.network.set_speed(factor);
        }
    }

    /// The walking speed now (a factor of the speed the gait learnt).
    pub fn speed(&self) -> f64 {
        self.gait.network.speed()
    }

    /// The feedback's constants.
    pub fn config(&self) -> &FeedbackConfig {
        &self.config
    }

    /// The feedback now (the value the current ramp is heading to).
    pub fn feedback(&self) -> f64 {
        self.to
    }

    /// The feedback applied at this tick.
    pub fn applied_feedback(&self) -> f64 {
        self.from + (self.to - self.from) * f64::from(self.tick) / f64::from(self.config.ticks_per_step.max(1))
    }

    /// The phase of the first oscillator (left hip pitch), in [0, 2π).
    pub fn phase(&self) -> f64 {
        self.gait.network.phase(0, 0).rem_euclid(std::f64::consts::TAU)
    }

    /// The gait network (read only).
    pub fn gait(&self) -> &Gait {
        &self.gait
    }

    /// EXPERIMENT: sets a PCPG's feedback directly.
    pub fn set_pcpg_feedback(&mut self, p: usize, f: crate::pcpg::Feedback) {
        self.gait.network.set_feedback(p, f);
    }

    /// Starts an agent step: the feedback moves by `delta` (within the limit) over the next
    /// `ticks_per_step` ticks.
    pub fn act(&mut self, delta: f64) {
        self.from = self.to;
        self.to = (self.to + delta).clamp(-self.config.limit, self.config.limit);
        self.tick = 0;
    }

    /// One 8 ms tick: advances the feedback ramp and the network; returns the joint targets.
    pub fn tick(&mut self) -> JointAngles {
        self.tick = (self.tick + 1).min(self.config.ticks_per_step);
        self.apply(self.applied_feedback());
        self.gait.network.step_free(TICK_S);
        self.time_s += TICK_S;
        self.targets()
    }

    fn apply(&mut self, f: f64) {
        let net = &mut self.gait.network;
        let (wh, wa) = (self.config.hip, self.config.ankle);
        let (hip, ankle) = match self.config.pathway {
            Pathway::Offset => (Feedback::OutputOffset { value: wh * f }, Feedback::OutputOffset { value: wa * f }),
            Pathway::Amplitude => {
                let g = self.config.gain;
                (Feedback::PercentRadius { gain: g, value: wh * f }, Feedback::PercentRadius { gain: g, value: wa * f })
            }
            Pathway::Radius => {
                let side = if net.output(HIP_ROLL[0]) >= net.pcpg_offset(HIP_ROLL[0]) { 1.0 } else { -1.0 };
                let g = self.config.gain;
                (
                    Feedback::PercentRadius { gain: g, value: wh * f * side },
                    Feedback::PercentRadius { gain: g, value: wa * f * side },
                )
            }
        };
        for p in HIP_ROLL {
            net.set_feedback(p, hip);
        }
        for p in ANKLE_ROLL {
            net.set_feedback(p, ankle);
        }
    }
}

/// Runs `gait` free in 1 ms steps until the first oscillator's phase (in [0, 2π)) first reaches
/// `phase_rad`, within one cycle.
fn advance_to_phase(gait: &mut Gait, phase_rad: f64) {
    let tau = std::f64::consts::TAU;
    let target = phase_rad.rem_euclid(tau);
    let start = gait.network.phase(0, 0);
    let to_go = (target - start.rem_euclid(tau)).rem_euclid(tau);
    let omega = gait.network.omega(0, 0).max(1e-3);
    let steps = (to_go / omega / 0.001).round() as usize;
    for _ in 0..steps.min(100_000) {
        gait.network.step_free(0.001);
    }
}
