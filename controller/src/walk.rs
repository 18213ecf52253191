//! `controller walk`: the balanced walk over TCP, in real time: the same [`Walker`] and policy
//! the in-process training drives, now against a robot-server.
//!
//! Every 8 ms (the controller's own absolute-deadline timer, `docs/decisions.md` §39) the
//! walker steps its network and the targets go out with an 8 ms horizon, which the server
//! interpolates at 1 ms. Every agent step (64 ms) the policy reads the newest sensor frame,
//! after draining what queued and waiting up to 20 ms for one younger than 10 ms (§41): the
//! lateral tilt is the server's own gyro integration, taken relative to its value when the gait
//! starts; the lateral velocity, for policies that use it, is the controller's own estimate from
//! the frames' joint angles, tilt and foot forces ([`crate::balance::velocity`], fed every tick)
//! or, for policies learnt on the simulator's truth, the truth in the frame (a real robot sends
//! none, and such a policy is refused before the robot moves). Before the gait starts, the
//! walker brings the robot from wherever it stands to the gait's start stance in 2 s and holds
//! it 1 s, as the in-process episodes start from that stance settled.

use std::time::Duration;

use proto::client::{Client, ClientError, FrameAge};
use proto::msg::{ClientMsg, JointCommand, Push, SensorFrame, ServerMsg, ServerState};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use tokio::time::Instant;

use crate::balance::env::StateKind;
use crate::balance::policy::{Actor, PolicyFile};
use crate::balance::velocity::{TIME_CONSTANT_S, VelocityEstimator, VelocityInput};
use crate::balance::walker::{Sensed, TICK_S, Walker};
use crate::pcpg::gait::Gait;
use crate::remote::{self, RemoteError};

/// Time to move from the robot's pose to the start stance (s).
const APPROACH_S: f64 = 2.0;
/// Time the start stance is held before the gait starts (s).
const HOLD_S: f64 = 1.0;
/// A command sent this much after its deadline is late (half a period).
const LATE_US: f64 = 4000.0;

/// What to walk.
#[derive(Clone, Debug)]
pub struct WalkPlan {
    /// Walking speed (a factor of the recorded speed).
    pub speed: f64,
    /// Stop after this long walking (s).
    pub seconds: f64,
    /// One push to apply (a simulated robot only): (time after the gait's start s, world
    /// force N, duration s), as [`crate::balance::env::PushPlan::draw`] makes them.
    pub push: Option<(f64, [f64; 3], f64)>,
    /// What times the 8 ms ticks.
    pub clock: CadenceClock,
}

/// What times the walk's 8 ms ticks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum CadenceClock {
    /// The controller's own absolute-deadline timer (tokio's `sleep_until`).
    #[default]
    Timer,
    /// The server's frames: a tick on every 8th frame, phase-locked to the server's loop.
    Frames,
}

/// What a walk did: the last stdout line of `controller walk`.
#[derive(Clone, Debug, Default, Serialize)]
pub struct WalkReport {
    /// Time walked, from the gait's start to the end or a fall (s).
    pub walked_s: f64,
    /// Agent steps taken (64 ms each).
    pub agent_steps: u64,
    /// Forward travel (m), when the server sends ground truth.
    pub walked_m: Option<f64>,
    /// Whether the robot fell.
    pub fell: bool,
    /// Why the walk stopped.
    pub stopped: String,
    /// Commands sent.
    pub commands: u64,
    /// Commands sent more than half a period after their deadline.
    pub late_commands: u64,
    /// The 8 ms cadence: lateness of each command against its deadline (µs).
    pub cadence_p50_us: f64,
    /// 99th percentile (µs).
    pub cadence_p99_us: f64,
    /// Worst (µs).
    pub cadence_max_us: f64,
    /// Periods the server's loop skipped during the walk.
    pub server_overruns: u64,
    /// The server's worst loop wake-up lateness (µs).
    pub server_worst_lateness_us: u32,
    /// What timed the ticks.
    pub clock: CadenceClock,
    /// The cadence as the server saw it: the intervals between the loop's taking one command
    /// and the next, from the frames' `last_command_seq` and `time_ns` (µs; the median should
    /// be 8000, whatever the clock).
    pub applied_interval_p50_us: f64,
    /// 99th percentile (µs).
    pub applied_interval_p99_us: f64,
    /// Longest (µs).
    pub applied_interval_max_us: f64,
    /// Intervals longer than 1.5 periods (12 ms): a command that came late to the server.
    pub applied_late: u64,
    /// Frames read and skipped because a newer one had arrived behind them.
    pub skipped_frames: u64,
    /// Agent steps that had to act on a frame older than [`STALE_FRAME`], because no fresh
    /// one came within [`FRESH_WAIT`].
    pub stale_agent_steps: u64,
}

/// A frame older than this on arrival is stale for an agent step (two loop-to-controller
/// hops of a loaded machine; frames come every 1 ms).
pub const STALE_FRAME: Duration = Duration::from_millis(10);
/// How long an agent step waits for a fresh frame before it acts on a stale one.
pub const FRESH_WAIT: Duration = Duration::from_millis(20);

/// The walk's view of the telemetry: the newest frame, and how old frames are on arrival.
struct Frames {
    newest: Option<SensorFrame>,
    ages: FrameAge,
    overruns_at_start: u64,
    /// The newest `last_command_seq` seen, and the server time it first showed.
    applied: Option<(u64, u64)>,
    /// Server-time intervals between commands taken (µs).
    applied_intervals_us: Vec<f64>,
}

impl Frames {
    /// Takes one message from the server; the age of the frame, if it was one.
    fn take(&mut self, msg: ServerMsg, report: &mut WalkReport, walking: bool) -> Result<Option<Duration>, WalkError> {
        match msg {
            ServerMsg::Frame(f) => {
                let age = self.ages.observe(f.time_ns);
                match self.applied {
                    Some((seq, at_ns)) if f.last_command_seq != seq => {
                        self.applied_intervals_us.push(f.time_ns.saturating_sub(at_ns) as f64 / 1e3);
                        self.applied = Some((f.last_command_seq, f.time_ns));
                    }
                    None if f.last_command_seq > 0 => self.applied = Some((f.last_command_seq, f.time_ns)),
                    _ => {}
                }
                report.server_overruns = f.health.overruns.saturating_sub(self.overruns_at_start);
                report.server_worst_lateness_us = f.health.worst_lateness_us;
                if let Some(truth) = f.truth {
                    report.walked_m = Some(truth.position_m[0]);
                    if truth.fallen && walking {
                        report.fell = true;
                        report.stopped = "the simulation's fall detector fired".into();
                    }
                }
                if f.state == ServerState::Faulted {
                    return Err(WalkError::Fault(format!("{:?}", f.fault)));
                }
                self.newest = Some(f);
                Ok(Some(age))
            }
            ServerMsg::Error(e) => Err(WalkError::Remote(RemoteError::Refused(e.code, e.detail))),
            _ => Ok(None),
        }
    }
}

/// Drains what has arrived; if the newest frame is older than [`STALE_FRAME`], waits up to
/// [`FRESH_WAIT`] for a fresher one. Returns the age of the newest frame.
async fn fresh_frame(
    client: &mut Client,
    frames: &mut Frames,
    report: &mut WalkReport,
    mut age: Duration,
) -> Result<Duration, WalkError> {
    // Agent steps come only once the gait walks: a fall counts.
    let walking = true;
    let drained = client.drain().map_err(WalkError::Lost)?;
    for msg in drained.other {
        frames.take(msg, report, walking)?;
    }
    report.skipped_frames += drained.frames.saturating_sub(1) as u64;
    if let Some(f) = drained.newest {
        age = frames.take(ServerMsg::Frame(f), report, walking)?.unwrap_or(age);
    }
    let give_up = Instant::now() + FRESH_WAIT;
    while age > STALE_FRAME && !report.fell {
        match tokio::time::timeout_at(give_up, client.recv()).await {
            Err(_) => break,
            Ok(msg) => {
                if let Some(a) = frames.take(msg.map_err(WalkError::Lost)?, report, walking)? {
                    age = a;
                }
            }
        }
    }
    Ok(age)
}

/// Why a walk could not go on.
#[derive(Debug, thiserror::Error)]
pub enum WalkError {
    /// Connecting, the handshake or arming failed.
    #[error(transparent)]
    Remote(#[from] RemoteError),
    /// The connection broke mid-walk: the server is gone or restarted.
    #[error("the robot-server connection broke mid-walk")]
    Lost(#[source] ClientError),
    /// The server latched a fault mid-walk.
    #[error("the robot-server latched a fault mid-walk: {0}")]
    Fault(String),
    /// The policy reads the simulator's true lateral velocity and the server sends no truth.
    #[error(
        "the policy reads the simulator's true lateral velocity (state `four`) and this server sends no \
         ground truth (a real robot): use a policy on the estimated velocity (`four_estimated`, e.g. \
         `controller balance analyse --velocity estimated`)"
    )]
    NeedsTruth,
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let rank = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[rank - 1]
}

/// Walks `gait` with `policy` on the server at `server` until `plan.seconds`, a fall, a fault, or
/// `stop` resolves (Ctrl-C); disarms before returning. `progress` sees every agent step.
pub async fn walk_remote(
    server: &str,
    token: Option<String>,
    gait: Gait,
    policy: &PolicyFile,
    plan: &WalkPlan,
    stop: impl std::future::Future<Output = ()>,
    mut progress: impl FnMut(&WalkReport),
) -> Result<WalkReport, WalkError> {
    let mut client = remote::connect(server, token).await?;
    // A latched fault is the operator's to clear: the walk does not arm over it.
    loop {
        match client.recv().await.map_err(|e| WalkError::Remote(e.into()))? {
            ServerMsg::Frame(f) if f.state == ServerState::Faulted => {
                return Err(WalkError::Fault(format!("{:?} (latched before the walk)", f.fault)));
            }
            ServerMsg::Frame(f) => {
                if policy.task.state == StateKind::Four && f.truth.is_none() {
                    return Err(WalkError::NeedsTruth);
                }
                break;
            }
            _ => {}
        }
    }
    // Everything slow (the network's set-up, the policy) before arming: once armed, the
    // server's watchdog wants a message every 50 ms.
    let task = &policy.task;
    let walker = Walker::new(gait, plan.speed, task.start_phase_rad, task.feedback);
    let actor = Actor::new(policy.policy.clone(), task);
    let start = remote::prepare(&mut client).await?;
    let result = walk(&mut client, walker, actor, policy, plan, start, stop, &mut progress).await;
    // Leave the robot holding still whatever happened (the server may be gone already).
    let _ = client.send(&ClientMsg::Disarm).await;
    result
}

#[allow(clippy::too_many_arguments)] // One call site; the pieces of a walk, each named.
async fn walk(
    client: &mut Client,
    mut walker: Walker,
    mut actor: Actor,
    policy: &PolicyFile,
    plan: &WalkPlan,
    start: SensorFrame,
    stop: impl std::future::Future<Output = ()>,
    progress: &mut impl FnMut(&WalkReport),
) -> Result<WalkReport, WalkError> {
    let task = &policy.task;
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let stance = walker.start_pose();
    let from = start.joint_angle_rad;
    let mut report = WalkReport::default();
    let mut frames = Frames {
        newest: None,
        ages: FrameAge::new(),
        overruns_at_start: start.health.overruns,
        applied: None,
        applied_intervals_us: Vec::new(),
    };
    // On the frames' clock, a tick is due at every 8th frame from the first one read.
    let frames_per_tick = (TICK_S * 1e3).round() as u64; // the loop's 1 ms period
    let mut next_tick_seq = start.seq + frames_per_tick;
    let far = Duration::from_secs(3600);
    let mut newest_age = Duration::ZERO;
    let mut lateness = Vec::new();
    let period = Duration::from_secs_f64(TICK_S);
    let t0 = Instant::now();
    let mut deadline = if plan.clock == CadenceClock::Frames { t0 + far } else { t0 };
    let mut k: u64 = 0;
    let mut seq = 0;
    let prelude_ticks = ((APPROACH_S + HOLD_S) / TICK_S).round() as u64;
    let approach_ticks = (APPROACH_S / TICK_S).round() as u64;
    let ticks_per_step = u64::from(task.feedback.ticks_per_step.max(1));
    let mut roll_offset = 0.0;
    let mut velocity = VelocityEstimator::hoap2(TIME_CONSTANT_S);
    let mut velocity_seq = 0;
    let mut pushed = false;
    tokio::pin!(stop);
    loop {
        tokio::select! {
            biased;
            () = &mut stop => {
                report.stopped = "interrupted (Ctrl-C)".into();
                break;
            }
            () = tokio::time::sleep_until(deadline) => {
                let late_us = deadline.elapsed().as_secs_f64() * 1e6;
                lateness.push(late_us);
                if late_us > LATE_US {
                    report.late_commands += 1;
                }
                let target_rad = if k < prelude_ticks {
                    // Approach the start stance, then hold it.
                    let w = (k as f64 / approach_ticks as f64).min(1.0);
                    let mut t = from;
                    for j in proto::Joint::ALL {
                        t[j] = from[j] + w * (stance[j] - from[j]);
                    }
                    t
                } else {
                    let g = k - prelude_ticks;
                    if g == 0 {
                        roll_offset = frames.newest.as_ref().unwrap_or(&start).tilt.roll_rad;
                    }
                    if let Some(f) = frames.newest.as_ref().filter(|f| f.seq != velocity_seq) {
                        velocity_seq = f.seq;
                        velocity.update(&VelocityInput {
                            time_s: f.time_ns as f64 * 1e-9,
                            joint_angle_rad: &f.joint_angle_rad,
                            roll_rad: f.tilt.roll_rad - roll_offset,
                            pitch_rad: f.tilt.pitch_rad,
                            foot_force_n: f.foot_force_n,
                        });
                    }
                    if g.is_multiple_of(ticks_per_step) {
                        // Act on the present: read what queued while this task was busy,
                        // and if even the newest frame is old, wait (briefly) for a fresh one.
                        newest_age = fresh_frame(client, &mut frames, &mut report, newest_age).await?;
                        if report.fell {
                            break;
                        }
                        if newest_age > STALE_FRAME {
                            report.stale_agent_steps += 1;
                        }
                        let newest = frames.newest.as_ref().unwrap_or(&start);
                        let sensed = Sensed {
                            roll_rad: newest.tilt.roll_rad - roll_offset,
                            lateral_velocity_m_s: match task.state {
                                StateKind::Four => newest.truth.map_or(0.0, |t| t.velocity_m_s[1]),
                                StateKind::Three | StateKind::FourEstimated => velocity.lateral_m_s(),
                            },
                        };
                        let delta = actor.act(&walker, &sensed, &mut rng);
                        walker.act(delta);
                        report.agent_steps += 1;
                        progress(&report);
                    }
                    report.walked_s = (g + 1) as f64 * TICK_S;
                    if let Some((at_s, force_n, duration_s)) = plan.push
                        && !pushed
                        && g as f64 * TICK_S >= at_s
                    {
                        pushed = true;
                        let duration_us = (duration_s * 1e6).round() as u32;
                        client.send(&ClientMsg::Push(Push { force_n, duration_us })).await.map_err(WalkError::Lost)?;
                    }
                    walker.tick()
                };
                seq += 1;
                let command = JointCommand { seq, horizon_us: 8000, target_rad: target_rad.clamped_to_limits() };
                client.send(&ClientMsg::Command(command)).await.map_err(WalkError::Lost)?;
                report.commands += 1;
                k += 1;
                if plan.clock == CadenceClock::Frames {
                    deadline = Instant::now() + far;
                } else {
                    deadline += period;
                }
                if plan.clock == CadenceClock::Timer && Instant::now() > deadline + period {
                    // Too far behind: skip the missed deadlines rather than burst.
                    let behind = (Instant::now() - deadline).as_secs_f64() / TICK_S;
                    deadline += period.mul_f64(behind.floor());
                }
                if report.walked_s >= plan.seconds {
                    report.stopped = format!("walked {} s", plan.seconds);
                    break;
                }
            }
            msg = client.recv() => {
                let msg = msg.map_err(WalkError::Lost)?;
                if let Some(age) = frames.take(msg, &mut report, k >= prelude_ticks)? {
                    newest_age = age;
                    let seq = frames.newest.as_ref().map_or(0, |f| f.seq);
                    if plan.clock == CadenceClock::Frames && seq >= next_tick_seq {
                        // This frame is the tick: due now. Ticks missed are skipped, not burst.
                        deadline = Instant::now();
                        next_tick_seq += frames_per_tick * (1 + (seq - next_tick_seq) / frames_per_tick);
                    }
                }
                if report.fell {
                    break;
                }
            }
        }
    }
    report.clock = plan.clock;
    let mut intervals = std::mem::take(&mut frames.applied_intervals_us);
    intervals.sort_by(f64::total_cmp);
    report.applied_interval_p50_us = quantile(&intervals, 0.5);
    report.applied_interval_p99_us = quantile(&intervals, 0.99);
    report.applied_interval_max_us = intervals.last().copied().unwrap_or(0.0);
    report.applied_late = intervals.iter().filter(|&&i| i > 1.5 * TICK_S * 1e6).count() as u64;
    lateness.sort_by(f64::total_cmp);
    report.cadence_p50_us = quantile(&lateness, 0.5);
    report.cadence_p99_us = quantile(&lateness, 0.99);
    report.cadence_max_us = lateness.last().copied().unwrap_or(0.0);
    Ok(report)
}
