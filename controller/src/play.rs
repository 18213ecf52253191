//! `controller play`: streams a vendor motion to a robot-server at 8 ms, which the server
//! interpolates at 1 ms, and reports what the robot did.
//!
//! Steps are touchdowns counted from the foot forces in the frames. Distance and falls come from
//! a simulated robot's ground truth when the server sends it; a real robot reports only steps,
//! and a fall is then a trunk tilt estimate beyond the limit.

use std::time::Duration;

use proto::client::Client;
use proto::motion::Motion;
use proto::msg::{ClientMsg, JointCommand, ServerMsg, ServerState};
use serde::Serialize;
use sim_backend::playback::StepCounter;

use crate::remote::{self, RemoteError};

/// Command period of the thesis's controller.
pub const COMMAND_PERIOD: Duration = Duration::from_millis(8);
/// Trunk tilt (rad) beyond which a robot without ground truth counts as fallen.
pub const FALL_TILT_RAD: f64 = 0.7;

/// What a remote playback did.
#[derive(Clone, Debug, Default, Serialize)]
pub struct PlayReport {
    /// Playback speed factor.
    pub speed: f64,
    /// Time played (s).
    pub duration_s: f64,
    /// Commands sent.
    pub commands: u64,
    /// Sensor frames received.
    pub frames: u64,
    /// Touchdowns counted from the foot forces.
    pub steps: u32,
    /// Forward travel (m), when the server sends ground truth.
    pub walked_m: Option<f64>,
    /// Sideways drift (m), when the server sends ground truth.
    pub drift_m: Option<f64>,
    /// Why playback stopped early, if it did.
    pub fell: Option<String>,
    /// Periods the server's loop skipped meanwhile.
    pub overruns: u64,
}

/// Plays `motion` at `speed` on the server at `server` for at most `limit_s` seconds.
pub async fn play_remote(
    server: &str,
    token: Option<String>,
    motion: &Motion,
    speed: f64,
    limit_s: Option<f64>,
) -> Result<PlayReport, RemoteError> {
    let mut client = remote::connect(server, token).await?;
    let start = remote::prepare(&mut client).await?;
    let result = stream(&mut client, motion, speed, limit_s, start.health.overruns).await;
    // Leave the robot holding still whatever happened.
    let _ = client.send(&ClientMsg::Disarm).await;
    result
}

async fn stream(
    client: &mut Client,
    motion: &Motion,
    speed: f64,
    limit_s: Option<f64>,
    overruns_at_start: u64,
) -> Result<PlayReport, RemoteError> {
    let duration_s = (motion.duration_s() / speed).min(limit_s.unwrap_or(f64::INFINITY));
    let mut report = PlayReport { speed, ..PlayReport::default() };
    let mut counter = StepCounter::default();
    let mut ticker = tokio::time::interval(COMMAND_PERIOD);
    ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let t0 = tokio::time::Instant::now();
    let mut seq = 0;
    loop {
        tokio::select! {
            _ = ticker.tick() => {
                let t = t0.elapsed().as_secs_f64();
                if t > duration_s {
                    break;
                }
                seq += 1;
                let target_rad = motion.sample(t * speed).clamped_to_limits();
                let horizon_us = u32::try_from(COMMAND_PERIOD.as_micros()).unwrap_or(8000);
                client.send(&ClientMsg::Command(JointCommand { seq, horizon_us, target_rad })).await?;
                report.commands += 1;
                report.duration_s = t;
            }
            msg = client.recv() => match msg? {
                ServerMsg::Frame(f) => {
                    report.frames += 1;
                    report.steps = counter.update(f.foot_force_n);
                    report.overruns = f.health.overruns.saturating_sub(overruns_at_start);
                    if let Some(truth) = f.truth {
                        report.walked_m = Some(truth.position_m[0]);
                        report.drift_m = Some(truth.position_m[1]);
                        if truth.fallen {
                            report.fell = Some("the simulation's fall detector fired".to_owned());
                            break;
                        }
                    } else if f.tilt.roll_rad.abs().max(f.tilt.pitch_rad.abs()) > FALL_TILT_RAD {
                        report.fell = Some(format!("trunk tilt estimate beyond {FALL_TILT_RAD} rad"));
                        break;
                    }
                    if f.state == ServerState::Faulted {
                        return Err(RemoteError::Fault(format!("{:?}", f.fault)));
                    }
                }
                ServerMsg::Error(e) => return Err(RemoteError::Refused(e.code, e.detail)),
                _ => {}
            }
        }
    }
    Ok(report)
}
