//! The balance task in-process (thesis §3.3, §4.2): the [`Walker`] on the simulated HOAP-2, as
//! an [`Environment`] for the learners.
//!
//! The plant is what the robot-server would give the walker over TCP, without the network: the
//! physics steps at 1 ms (or 8 ms), the joint targets move between the walker's 8 ms commands
//! exactly as the server's loop moves them ([`proto::interp`]), and the lateral tilt is the
//! server's own estimate ([`proto::tilt`]: the gyro integrated, its bias measured while the
//! robot stands at the start) from the simulated gyro, never the simulator's truth. An agent
//! step is 64 ms; its reward is −`fall_reward` on a fall and otherwise
//! `−tilt_penalty_per_rad · max(0, |tilt| − 0.05 rad)`; an episode ends at a fall or after
//! `max_steps` agent steps.

use proto::JointAngles;
use proto::backend::SensorSample;
use proto::interp::Interpolator;
use proto::msg::JointCommand;
use proto::tilt::{BiasCalibrator, TiltEstimator, TiltFilter};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use sim_backend::recording::{RecordingError, SimRecorder};
use sim_backend::{Sim, SimConfig, SimError};

use super::velocity::{TIME_CONSTANT_S, VelocityEstimator, VelocityInput};
use super::walker::{FeedbackConfig, Pathway, Sensed, TICK_S, TICKS_PER_STEP, Walker};
use crate::pcpg::gait::Gait;
use crate::rl::env::{Environment, Obs, Step};

/// Which values the agent sees.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum StateKind {
    /// Phase of the first oscillator, lateral tilt, previous feedback (runs 1 and 4).
    Three,
    /// The same and the upper body's lateral velocity (runs 2 and 3), the simulator's truth:
    /// policies on it cannot run on the robot.
    Four,
    /// The same four, the lateral velocity estimated from joint angles, tilt and foot forces
    /// ([`super::velocity`]), as the robot can.
    FourEstimated,
}

impl StateKind {
    /// How many values the agent sees.
    pub fn dims(self) -> usize {
        match self {
            StateKind::Three => 3,
            StateKind::Four | StateKind::FourEstimated => 4,
        }
    }
}

/// One push of an evaluation episode.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PushPlan {
    /// Largest lateral force (N); each episode draws its force uniformly up to this, either side.
    pub max_force_n: f64,
    /// How long it lasts (s).
    pub duration_s: f64,
    /// It starts at a time drawn uniformly from this range (s).
    pub window_s: (f64, f64),
}

impl PushPlan {
    /// One push drawn from the plan: (start time s, world force N, duration s).
    pub fn draw(&self, rng: &mut impl rand::Rng) -> (f64, [f64; 3], f64) {
        let side = if rng.random::<bool>() { 1.0 } else { -1.0 };
        let at = rng.random_range(self.window_s.0..self.window_s.1.max(self.window_s.0 + 1e-9));
        (at, [0.0, side * rng.random_range(0.0..self.max_force_n.max(1e-9)), 0.0], self.duration_s)
    }
}

/// The task's constants.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskConfig {
    /// Walking speed, a factor of the recorded speed the gait learnt (the thesis: 1.5).
    pub speed: f64,
    /// The first oscillator's phase at the start of every episode (rad).
    pub start_phase_rad: f64,
    /// The agent's state.
    pub state: StateKind,
    /// The feedback changes the actions stand for.
    pub actions: Vec<f64>,
    /// The feedback pathway and its constants.
    pub feedback: FeedbackConfig,
    /// Reward on a fall (−10; the thesis's batch run used −50).
    pub fall_reward: f64,
    /// Tilt beyond which the step's reward turns negative (rad).
    pub tilt_free_rad: f64,
    /// Reward per radian of tilt beyond that.
    pub tilt_penalty_per_rad: f64,
    /// Agent steps per episode at most (2500 = 160 s).
    pub max_steps: usize,
    /// Standing time at the start of each episode to measure the gyro bias (s).
    pub calibration_s: f64,
    /// A random lateral push per episode, if any.
    pub push: Option<PushPlan>,
    /// How the agent's tilt is estimated: `None` integrates the gyro alone (the thesis), a time
    /// constant (s) corrects it towards the accelerometer (`proto::tilt::TiltFilter`).
    pub tilt_time_constant_s: Option<f64>,
}

impl TaskConfig {
    /// The thesis's task: 150%, radius feedback with g = 1, three state values, five actions.
    pub fn thesis(state: StateKind) -> TaskConfig {
        TaskConfig {
            speed: 1.5,
            start_phase_rad: 0.0,
            state,
            actions: vec![-0.02, -0.005, 0.0, 0.005, 0.02],
            feedback: FeedbackConfig {
                pathway: Pathway::Radius,
                gain: 1.0,
                limit: 0.5,
                ticks_per_step: TICKS_PER_STEP,
                start_ramp_s: 0.0,
                step_scale: 1.0,
                sway_scale: 1.0,
                hip: 1.0,
                ankle: -1.0,
            },
            fall_reward: -10.0,
            tilt_free_rad: 0.05,
            tilt_penalty_per_rad: 1.0,
            max_steps: 2500,
            calibration_s: 0.2,
            push: None,
            tilt_time_constant_s: None,
        }
    }

    /// This project's task (`docs/decisions.md` §36–37): the thesis's lateral radius feedback
    /// read as an amplitude feedback with gain 5 on hip and ankle roll alike, the steps at half
    /// the learnt gait's length at 150%, the gait grown from the mean stance over 4 s, five
    /// actions.
    pub fn project(state: StateKind) -> TaskConfig {
        TaskConfig {
            speed: 1.5,
            start_phase_rad: 0.087,
            state,
            actions: vec![-0.1, -0.02, 0.0, 0.02, 0.1],
            feedback: FeedbackConfig {
                pathway: Pathway::Amplitude,
                gain: 5.0,
                limit: 0.8,
                ticks_per_step: TICKS_PER_STEP,
                start_ramp_s: 4.0,
                step_scale: 0.5,
                sway_scale: 1.0,
                hip: 1.0,
                ankle: 1.0,
            },
            fall_reward: -10.0,
            tilt_free_rad: 0.05,
            tilt_penalty_per_rad: 1.0,
            max_steps: 2500,
            calibration_s: 0.2,
            push: None,
            tilt_time_constant_s: None,
        }
    }

    /// The tilt estimator's filter.
    pub fn tilt_filter(&self) -> TiltFilter {
        match self.tilt_time_constant_s {
            None => TiltFilter::Gyro,
            Some(time_constant_s) => TiltFilter::Complementary { time_constant_s },
        }
    }

    /// Bounds of each observation value, for the RBF grid.
    pub fn obs_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let l = self.feedback.limit;
        let mut lo = vec![0.0, -0.2, -l];
        let mut hi = vec![std::f64::consts::TAU, 0.2, l];
        if self.state.dims() == 4 {
            lo.push(-0.3);
            hi.push(0.3);
        }
        (lo, hi)
    }
}

/// What an episode did, beyond its steps and return.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct EpisodeOutcome {
    /// Agent steps taken.
    pub steps: usize,
    /// Whether it ended in a fall.
    pub fell: bool,
    /// Forward travel of the torso (m).
    pub walked_m: f64,
    /// Sideways travel (m).
    pub drift_m: f64,
}

/// The balance task on a simulated HOAP-2.
pub struct BalanceEnv {
    sim: Sim,
    walker: Walker,
    cfg: TaskConfig,
    tilt: TiltEstimator,
    velocity: VelocityEstimator,
    interp: Interpolator,
    sample: SensorSample,
    steps: usize,
    physics_per_tick: u64,
    push: Option<(f64, [f64; 3], f64)>,
    pushed: bool,
    time_s: f64,
    fell: bool,
    trace: Option<Vec<TraceRow>>,
    recording: Option<Recording>,
}

/// An episode being recorded: the recorder, the commands sent, the first error.
struct Recording {
    recorder: SimRecorder,
    commands: u64,
    error: Option<RecordingError>,
}

/// One agent step of an episode, for the thesis's Figs 4.8–4.11.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct TraceRow {
    /// Time (s).
    pub t_s: f64,
    /// Phase of the first oscillator (rad).
    pub phase_rad: f64,
    /// Estimated lateral tilt (rad).
    pub tilt_rad: f64,
    /// True lateral tilt (rad), for comparison.
    pub true_roll_rad: f64,
    /// Lateral velocity of the upper body, true (m/s, world y).
    pub lateral_velocity_m_s: f64,
    /// Lateral velocity of the upper body as the robot estimates it ([`super::velocity`]; m/s,
    /// across its heading).
    pub estimated_lateral_velocity_m_s: f64,
    /// The feedback after this step's action.
    pub feedback: f64,
    /// The left hip-roll PCPG's output (rad).
    pub hip_roll_rad: f64,
}

impl BalanceEnv {
    /// The task on `gait` in a simulation configured by `sim` (its start stance is the gait's
    /// pose at the walker's start).
    pub fn new(gait: Gait, sim: SimConfig, cfg: TaskConfig) -> Result<BalanceEnv, SimError> {
        let walker = Walker::new(gait, cfg.speed, cfg.start_phase_rad, cfg.feedback);
        let sim = Sim::with_start_pose(sim, &walker.start_pose())?;
        let physics_per_tick = ((TICK_S / sim.step_s()).round() as u64).max(1);
        let start = *sim.start_pose();
        Ok(BalanceEnv {
            interp: Interpolator::new(&start, sim.step_s()),
            tilt: TiltEstimator::new(cfg.tilt_filter(), [0.0; 3]),
            velocity: VelocityEstimator::hoap2(TIME_CONSTANT_S),
            sample: SensorSample::default(),
            sim,
            walker,
            cfg,
            steps: 0,
            physics_per_tick,
            push: None,
            pushed: false,
            time_s: 0.0,
            fell: false,
            trace: None,
            recording: None,
        })
    }

    /// Records what follows into `recorder` (the frames with this task's tilt estimate, the
    /// 8 ms commands, the scene) until [`Self::finish_recording`].
    pub fn record_to(&mut self, recorder: SimRecorder) {
        self.recording = Some(Recording { recorder, commands: 0, error: None });
    }

    /// Closes the recording; the frames it holds, or the first error writing it.
    pub fn finish_recording(&mut self) -> Result<u64, RecordingError> {
        let Some(r) = self.recording.take() else { return Ok(0) };
        if let Some(e) = r.error {
            return Err(e);
        }
        let frames = r.recorder.frames;
        r.recorder.finish()?;
        Ok(frames)
    }

    /// The task's constants.
    pub fn config(&self) -> &TaskConfig {
        &self.cfg
    }

    /// The walker.
    pub fn walker(&self) -> &Walker {
        &self.walker
    }

    /// The simulation.
    pub fn sim(&self) -> &Sim {
        &self.sim
    }

    /// Records a [`TraceRow`] per agent step from the next reset on.
    pub fn record_trace(&mut self, on: bool) {
        self.trace = on.then(Vec::new);
    }

    /// The trace recorded since the last reset.
    pub fn trace(&self) -> &[TraceRow] {
        self.trace.as_deref().unwrap_or(&[])
    }

    /// How the episode went so far.
    pub fn outcome(&self) -> EpisodeOutcome {
        let t = self.sim.truth();
        EpisodeOutcome { steps: self.steps, fell: self.fell, walked_m: t.position_m[0], drift_m: t.position_m[1] }
    }

    /// What the walker sees now: the lateral velocity is the truth's for [`StateKind::Four`],
    /// the estimate's otherwise.
    pub fn sensed(&self) -> Sensed {
        let lateral_velocity_m_s = match self.cfg.state {
            StateKind::Four => self.sim.truth().velocity_m_s[1],
            StateKind::Three | StateKind::FourEstimated => self.velocity.lateral_m_s(),
        };
        Sensed { roll_rad: self.tilt.tilt().roll_rad, lateral_velocity_m_s }
    }

    /// The lateral velocity as the robot estimates it now (m/s).
    pub fn estimated_lateral_velocity_m_s(&self) -> f64 {
        self.velocity.lateral_m_s()
    }

    /// EXPERIMENT: estimated pitch.
    pub fn sensed_pitch(&self) -> f64 {
        self.tilt.tilt().pitch_rad
    }

    /// EXPERIMENT: the walker.
    pub fn walker_mut(&mut self) -> &mut Walker {
        &mut self.walker
    }

    /// The agent's observation now.
    pub fn observation(&self) -> Obs {
        observation(&self.walker, &self.sensed(), self.cfg.state)
    }

    /// Changes the walking speed from now on (for the speed-change evaluation).
    pub fn set_speed(&mut self, factor: f64) {
        self.walker.set_speed(factor);
    }

    fn physics_step(&mut self) {
        if let Some((at, force, duration)) = self.push
            && !self.pushed
            && self.time_s >= at
        {
            self.sim.push(force, duration);
            self.pushed = true;
        }
        let targets = *self.interp.step(1);
        self.sim.set_targets(&targets);
        self.sim.step();
        self.sim.sense(&mut self.sample);
        self.tilt.update(self.sample.gyro_rad_s, self.sample.accel_m_s2, self.sim.step_s());
        self.time_s += self.sim.step_s();
        if let Some(r) = &mut self.recording
            && r.error.is_none()
        {
            r.error = r.recorder.watch(&self.sim, Some(self.tilt.tilt())).err();
        }
    }
}

/// The observation a walker makes of `sensed`: phase, tilt, feedback (and lateral velocity).
pub fn observation(walker: &Walker, sensed: &Sensed, state: StateKind) -> Obs {
    match state {
        StateKind::Three => Obs::new(&[walker.phase(), sensed.roll_rad, walker.feedback()]),
        StateKind::Four | StateKind::FourEstimated => {
            Obs::new(&[walker.phase(), sensed.roll_rad, walker.feedback(), sensed.lateral_velocity_m_s])
        }
    }
}

impl Environment for BalanceEnv {
    fn name(&self) -> &'static str {
        "hoap2-balance"
    }

    fn obs_dim(&self) -> usize {
        self.cfg.state.dims()
    }

    fn num_actions(&self) -> usize {
        self.cfg.actions.len()
    }

    fn obs_bounds(&self) -> (Obs, Obs) {
        let (lo, hi) = self.cfg.obs_bounds();
        (Obs::new(&lo), Obs::new(&hi))
    }

    fn gamma(&self) -> f64 {
        0.99
    }

    fn max_steps(&self) -> usize {
        self.cfg.max_steps
    }

    fn solved_at(&self) -> f64 {
        // Reaching the cap with no tilt penalty at all.
        0.0
    }

    fn reset(&mut self, rng: &mut ChaCha8Rng) -> Obs {
        self.sim.reset();
        self.sim.reseed(rng.random());
        self.walker.reset();
        let start = *self.sim.start_pose();
        self.interp.reset_to(&start);
        // The gyro bias, measured standing, as the server does at start-up.
        let mut calibrator = BiasCalibrator::default();
        let n = (self.cfg.calibration_s / self.sim.step_s()).round() as usize;
        for _ in 0..n {
            self.sim.set_targets(&start);
            self.sim.step();
            self.sim.sense(&mut self.sample);
            calibrator.add(self.sample.gyro_rad_s);
        }
        self.tilt = TiltEstimator::new(self.cfg.tilt_filter(), calibrator.mean());
        self.velocity.reset();
        self.steps = 0;
        self.time_s = 0.0;
        self.fell = false;
        self.pushed = false;
        self.push = self.cfg.push.map(|p| p.draw(rng));
        if let Some(t) = &mut self.trace {
            t.clear();
        }
        self.observation()
    }

    fn step(&mut self, action: usize) -> Step {
        let delta = self.cfg.actions.get(action).copied().unwrap_or(0.0);
        self.step_feedback(delta)
    }
}

impl BalanceEnv {
    /// One agent step that changes the feedback by `delta` (any value, not only the actions').
    pub fn step_feedback(&mut self, delta: f64) -> Step {
        self.walker.act(delta);
        for _ in 0..self.cfg.feedback.ticks_per_step {
            let targets: JointAngles = self.walker.tick();
            if let Some(r) = &mut self.recording
                && r.error.is_none()
            {
                r.commands += 1;
                let command = JointCommand { seq: r.commands, horizon_us: 8000, target_rad: targets };
                r.error = r.recorder.command(&self.sim, &command).err();
            }
            self.interp.set_goal(&targets, self.physics_per_tick);
            for _ in 0..self.physics_per_tick {
                self.physics_step();
            }
            let tilt = self.tilt.tilt();
            self.velocity.update(&VelocityInput {
                time_s: self.time_s,
                joint_angle_rad: &self.sample.joint_angle_rad,
                roll_rad: tilt.roll_rad,
                pitch_rad: tilt.pitch_rad,
                foot_force_n: self.sample.foot_force_n,
            });
            if self.sim.fall().is_some() {
                self.fell = true;
                break;
            }
        }
        self.steps += 1;
        let roll = self.tilt.tilt().roll_rad;
        if let Some(trace) = &mut self.trace {
            let truth = self.sim.truth();
            let net = &self.walker.gait().network;
            trace.push(TraceRow {
                t_s: self.time_s,
                phase_rad: self.walker.phase(),
                tilt_rad: roll,
                true_roll_rad: truth.roll_pitch_yaw_rad[0],
                lateral_velocity_m_s: truth.velocity_m_s[1],
                estimated_lateral_velocity_m_s: self.velocity.lateral_m_s(),
                feedback: self.walker.feedback(),
                hip_roll_rad: net.output(1),
            });
        }
        let reward = if self.fell {
            self.cfg.fall_reward
        } else {
            -self.cfg.tilt_penalty_per_rad * (roll.abs() - self.cfg.tilt_free_rad).max(0.0)
        };
        Step { obs: self.observation(), reward, terminated: self.fell, truncated: self.steps >= self.cfg.max_steps }
    }
}

/// A deterministic seed for episode `k` of a run seeded `seed`.
pub fn episode_rng(seed: u64, k: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ k)
}
