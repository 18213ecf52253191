//! The messages that cross the wire, and the range checks every one of them passes.
//!
//! Clients send [`ClientMsg`], the server sends [`ServerMsg`]. Both are serialised with postcard;
//! `docs/protocol.md` gives the byte layout. [`ClientMsg::Hello`] must be the first message of a
//! connection; its first two fields (variant 0, then the version) will never move, so that any
//! future server can tell an old client what version it speaks.
//!
//! [`Validate`] holds the rules a decoded (or to-be-encoded) message must obey: finite numbers,
//! joint targets inside the joint limits, bounded horizons, pushes and strings.

use serde::{Deserialize, Serialize};

use crate::joint::{Joint, JointAngles, JointMap};

/// The protocol version this crate speaks.
pub const PROTOCOL_VERSION: u16 = 3;
/// Longest accepted shared token, in bytes.
pub const MAX_TOKEN_LEN: usize = 64;
/// Longest free-text detail in an error report, in bytes.
pub const MAX_TEXT_LEN: usize = 200;
/// Longest interpolation horizon a command may ask for (10 s).
pub const MAX_HORIZON_US: u32 = 10_000_000;
/// Largest push a client may ask a simulated robot for. The HOAP-2 weighs about 70 N.
pub const MAX_PUSH_FORCE_N: f64 = 100.0;
/// Longest push a client may ask for (1 s).
pub const MAX_PUSH_DURATION_US: u32 = 1_000_000;

/// What a connection may do.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Role {
    /// May command the robot. At most one at a time.
    Controller,
    /// May only read telemetry. Any number.
    Observer,
}

/// First message of every connection.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Hello {
    /// Must be [`PROTOCOL_VERSION`].
    pub version: u16,
    /// The role asked for.
    pub role: Role,
    /// Shared secret; required when the server has one configured.
    pub token: Option<String>,
}

impl Hello {
    /// A hello for this crate's protocol version.
    pub fn new(role: Role, token: Option<String>) -> Self {
        Hello { version: PROTOCOL_VERSION, role, token }
    }
}

/// Which kind of robot the server drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum BackendKind {
    /// The servo-lag test double.
    Mock,
    /// The rapier simulation of the HOAP-2.
    Sim,
    /// The real robot.
    Hardware,
}

/// What a backend can do beyond reading sensors and moving joints.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Capabilities {
    /// Honours [`ClientMsg::Reset`].
    pub reset: bool,
    /// Honours [`ClientMsg::Push`].
    pub push: bool,
}

/// The server accepted the hello.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Welcome {
    /// The server's protocol version (equal to the client's).
    pub version: u16,
    /// Identifier of this connection, for logs.
    pub session: u32,
    /// The role granted.
    pub role: Role,
    /// The real-time loop period in µs (1000 on the HOAP-2).
    pub period_us: u32,
    /// The robot behind the server.
    pub backend: BackendKind,
    /// What the backend can do.
    pub capabilities: Capabilities,
}

/// Why the server refused a hello.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum RejectReason {
    /// The client's protocol version is not the server's (sent in [`Rejection::version`]).
    VersionMismatch,
    /// The server requires a token and none was given.
    TokenRequired,
    /// The token given is wrong.
    BadToken,
    /// Another controller holds command authority.
    ControllerPresent,
    /// The server's client limit is reached.
    TooManyClients,
    /// The first message was not a hello.
    HelloExpected,
}

impl std::fmt::Display for RejectReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            RejectReason::VersionMismatch => "protocol version mismatch",
            RejectReason::TokenRequired => "this server requires a token",
            RejectReason::BadToken => "wrong token",
            RejectReason::ControllerPresent => "another controller is connected; connect as an observer or wait",
            RejectReason::TooManyClients => "the server's client limit is reached",
            RejectReason::HelloExpected => "the first message must be a hello",
        })
    }
}

/// The server refused the hello; it closes the connection after sending this.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rejection {
    /// The protocol version the server speaks.
    pub version: u16,
    /// Why.
    pub reason: RejectReason,
}

/// The server's answer to [`Hello`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum HelloReply {
    /// Accepted; telemetry follows.
    Accepted(Welcome),
    /// Refused; the connection closes.
    Rejected(Rejection),
}

/// Move the joints to `target_rad`, linearly over `horizon_us`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointCommand {
    /// Increases with every command of a connection; stale ones are refused.
    pub seq: u64,
    /// Time to reach the targets from the current ones, in µs; 0 means at once. The server's
    /// 5 rad/s speed limit applies either way.
    pub horizon_us: u32,
    /// Target angle of each joint; must lie within the joint's limits.
    pub target_rad: JointAngles,
}

/// A force on the simulated robot's torso, at its centre of mass, in the world frame
/// (+x forward, +y left, +z up).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Push {
    /// Force (N).
    pub force_n: [f64; 3],
    /// How long it acts (µs), at least 1.
    pub duration_us: u32,
}

/// Messages from a client to the server.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ClientMsg {
    /// Opens the connection (must come first, and only once).
    Hello(Hello),
    /// New joint targets (controller, armed).
    Command(JointCommand),
    /// Start applying commands; also clears a latched fault (controller).
    Arm,
    /// Stop applying commands and hold the current position (controller).
    Disarm,
    /// Put a simulated robot back to its start stance; leaves the server disarmed (controller).
    Reset,
    /// Push a simulated robot (controller).
    Push(Push),
    /// Ask for a [`ServerMsg::Pong`]; from a controller it also feeds the watchdog.
    Ping(u64),
    /// Ask for a [`ServerMsg::Status`] now (either role); from a controller it also feeds the
    /// watchdog.
    StatusRequest,
}

/// The server's operating state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum ServerState {
    /// Measuring the gyro bias at start-up; the robot holds still and cannot be armed.
    #[default]
    Calibrating,
    /// Holding position; commands are refused.
    Disarmed,
    /// Applying the controller's commands.
    Armed,
    /// A fault is latched; holding the last applied position until re-armed.
    Faulted,
}

/// Why the server latched a fault.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Fault {
    /// The armed controller sent nothing for longer than the watchdog timeout.
    WatchdogTimeout,
    /// The armed controller's connection closed.
    ControllerDisconnected,
    /// The backend failed to read or write, or returned non-finite sensor values.
    BackendFailure,
}

impl std::fmt::Display for Fault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Fault::WatchdogTimeout => "watchdog: the armed controller fell silent",
            Fault::ControllerDisconnected => "the armed controller disconnected",
            Fault::BackendFailure => "the robot backend failed",
        })
    }
}

/// Estimated trunk tilt (rad).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Tilt {
    /// Rotation about the forward axis; positive leans right side down (right-hand rule about +x).
    pub roll_rad: f64,
    /// Rotation about the left axis; positive leans forward.
    pub pitch_rad: f64,
}

/// Timing health of the real-time loop.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LoopHealth {
    /// Cycles run since start.
    pub cycles: u64,
    /// Periods skipped because a cycle ran past its deadline.
    pub overruns: u64,
    /// Worst wake-up lateness seen since start (µs).
    pub worst_lateness_us: u32,
    /// Worst compute time of one cycle seen since start, from wake-up to the end of its work
    /// (µs).
    pub worst_compute_us: u32,
}

/// The loop's timing since start, as percentiles of 1 µs histograms (µs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LoopTiming {
    /// Median wake-up lateness.
    pub lateness_p50_us: u32,
    /// 99th percentile of the wake-up lateness.
    pub lateness_p99_us: u32,
    /// Worst wake-up lateness.
    pub lateness_max_us: u32,
    /// Median compute time of a cycle.
    pub compute_p50_us: u32,
    /// 99th percentile of the compute time.
    pub compute_p99_us: u32,
    /// Worst compute time.
    pub compute_max_us: u32,
}

/// What the robot did in one loop cycle. Sent to every client after every cycle, newest first:
/// a client that reads slowly misses frames rather than falling behind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SensorFrame {
    /// Frame number, one per loop cycle.
    pub seq: u64,
    /// Server time at the cycle's start, ns since the server started.
    pub time_ns: u64,
    /// The server's state.
    pub state: ServerState,
    /// The latched fault, if any.
    pub fault: Option<Fault>,
    /// Measured joint angles (rad).
    pub joint_angle_rad: JointAngles,
    /// Measured joint velocities (rad/s).
    pub joint_velocity_rad_s: JointMap<f64>,
    /// Targets written to the motors this cycle, after interpolation and limiting (rad).
    pub joint_target_rad: JointAngles,
    /// Trunk gyro, body frame (rad/s), bias not removed.
    pub gyro_rad_s: [f64; 3],
    /// Trunk accelerometer, body frame (m/s²); reads +9.81 on z when upright and still.
    pub accel_m_s2: [f64; 3],
    /// The tilt estimate.
    pub tilt: Tilt,
    /// Normal force under each foot, `[left, right]` (N).
    pub foot_force_n: [f64; 2],
    /// Sequence number of the newest command the loop has taken from the current controller
    /// (0: none yet; it returns to 0 when a controller connects).
    pub last_command_seq: u64,
    /// Loop timing.
    pub health: LoopHealth,
    /// The true state of a simulated robot, for evaluation only (none from real robots).
    pub truth: Option<GroundTruth>,
}

/// The true state of a simulated robot's torso: what no real sensor gives, for evaluating and
/// scoring runs only. Never feed it to a controller that must also run on the real robot.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GroundTruth {
    /// Torso origin relative to where the episode started, x and y; z above the ground (m).
    pub position_m: [f64; 3],
    /// Torso orientation as roll, pitch, yaw (rad, Z-Y-X order).
    pub roll_pitch_yaw_rad: [f64; 3],
    /// Torso velocity (m/s, world frame).
    pub velocity_m_s: [f64; 3],
    /// Whether the simulation's fall detector has fired.
    pub fallen: bool,
}

/// What the real-time thread obtained from the operating system.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct RtStatus {
    /// The SCHED_FIFO priority, if real-time scheduling was granted.
    pub fifo_priority: Option<u8>,
    /// Whether `mlockall` succeeded.
    pub memory_locked: bool,
    /// The CPU the loop is pinned to, if any.
    pub cpu: Option<u16>,
    /// The CPU wake-up latency the server holds through `/dev/cpu_dma_latency` (µs), if that
    /// was granted: it keeps the processors out of idle states slower to leave.
    pub cpu_dma_latency_us: Option<u32>,
}

/// The server's state, sent after the welcome and whenever the state or fault changes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StatusReport {
    /// Operating state.
    pub state: ServerState,
    /// The latched fault, if any.
    pub fault: Option<Fault>,
    /// Real-time grants.
    pub rt: RtStatus,
    /// Loop timing.
    pub health: LoopHealth,
    /// Loop timing percentiles.
    pub timing: LoopTiming,
    /// Whether a controller is connected.
    pub controller_connected: bool,
}

/// What went wrong with a client's request.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ErrorCode {
    /// The frame could not be decoded or failed a range check; the server closes the connection.
    Malformed,
    /// Observers may not send commands or control messages.
    NotController,
    /// The request does not fit the server's state (e.g. a command while disarmed).
    WrongState,
    /// The backend does not support the request (e.g. a push on the real robot).
    Unsupported,
    /// A command's sequence number did not increase.
    StaleCommand,
    /// The loop's request queue is full; the request was dropped.
    Busy,
    /// Reserved: a client that does not read its telemetry in time is disconnected, but this
    /// code cannot reach it through its full socket, so the server never sends it.
    TooSlow,
    /// The server is stopping (SIGTERM, or the service is stopped); it closes the connection
    /// after this.
    ShuttingDown,
}

/// A request failed; `detail` says why in words.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ErrorReport {
    /// Machine-readable kind.
    pub code: ErrorCode,
    /// Human-readable explanation, at most [`MAX_TEXT_LEN`] bytes.
    pub detail: String,
}

impl ErrorReport {
    /// An error report, with `detail` cut to [`MAX_TEXT_LEN`] bytes at a character boundary.
    pub fn new(code: ErrorCode, detail: impl Into<String>) -> Self {
        let mut detail = detail.into();
        if detail.len() > MAX_TEXT_LEN {
            let mut cut = MAX_TEXT_LEN;
            while !detail.is_char_boundary(cut) {
                cut -= 1;
            }
            detail.truncate(cut);
        }
        ErrorReport { code, detail }
    }
}

/// Messages from the server to a client.
// Frames are by far the most common message; boxing them would cost an allocation per frame.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ServerMsg {
    /// Answer to the hello.
    HelloReply(HelloReply),
    /// Telemetry of one loop cycle.
    Frame(SensorFrame),
    /// State report.
    Status(StatusReport),
    /// A request failed.
    Error(ErrorReport),
    /// Answer to [`ClientMsg::Ping`]: the nonce, and the server time in ns.
    Pong {
        /// The ping's nonce.
        nonce: u64,
        /// Server time, ns since the server started.
        time_ns: u64,
    },
}

/// A value that fails the protocol's range rules.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ValueError {
    /// The message speaks another protocol version.
    #[error("protocol version {got} is not supported (this side speaks {PROTOCOL_VERSION})")]
    UnknownVersion {
        /// The version received.
        got: u16,
    },
    /// A number is NaN or infinite.
    #[error("{field} is not a finite number ({value})")]
    NotFinite {
        /// Which field.
        field: &'static str,
        /// The value.
        value: f64,
    },
    /// A joint target is outside the joint's limits.
    #[error("target for {joint} is {value_rad} rad, outside its limits [{min_rad}, {max_rad}]")]
    JointOutOfLimits {
        /// The joint.
        joint: Joint,
        /// The target.
        value_rad: f64,
        /// Lower limit.
        min_rad: f64,
        /// Upper limit.
        max_rad: f64,
    },
    /// An integer or float is outside its allowed range.
    #[error("{field} is {value}, outside the allowed range {allowed}")]
    OutOfRange {
        /// Which field.
        field: &'static str,
        /// The value.
        value: f64,
        /// The range, in words.
        allowed: &'static str,
    },
    /// A string is too long.
    #[error("{field} is {len} bytes long; at most {max} are allowed")]
    TextTooLong {
        /// Which field.
        field: &'static str,
        /// Its length.
        len: usize,
        /// The limit.
        max: usize,
    },
}

/// Range rules for a message.
pub trait Validate {
    /// `Ok` when every field is within the protocol's rules.
    fn validate(&self) -> Result<(), ValueError>;
}

fn finite(field: &'static str, value: f64) -> Result<(), ValueError> {
    if value.is_finite() { Ok(()) } else { Err(ValueError::NotFinite { field, value }) }
}

fn all_finite(field: &'static str, values: &[f64]) -> Result<(), ValueError> {
    values.iter().try_for_each(|v| finite(field, *v))
}

fn text(field: &'static str, s: &str, max: usize) -> Result<(), ValueError> {
    if s.len() <= max { Ok(()) } else { Err(ValueError::TextTooLong { field, len: s.len(), max }) }
}

fn version(v: u16) -> Result<(), ValueError> {
    if v == PROTOCOL_VERSION { Ok(()) } else { Err(ValueError::UnknownVersion { got: v }) }
}

impl Validate for JointCommand {
    fn validate(&self) -> Result<(), ValueError> {
        if self.seq == 0 {
            // 0 is the frames' "no command yet".
            return Err(ValueError::OutOfRange { field: "command.seq", value: 0.0, allowed: "1..=2^64-1" });
        }
        if self.horizon_us > MAX_HORIZON_US {
            return Err(ValueError::OutOfRange {
                field: "command.horizon_us",
                value: f64::from(self.horizon_us),
                allowed: "0..=10000000",
            });
        }
        match self.target_rad.first_out_of_limits() {
            None => Ok(()),
            Some((joint, value_rad)) => {
                finite("command.target_rad", value_rad)?;
                let l = joint.limits();
                Err(ValueError::JointOutOfLimits { joint, value_rad, min_rad: l.min_rad, max_rad: l.max_rad })
            }
        }
    }
}

impl Validate for Push {
    fn validate(&self) -> Result<(), ValueError> {
        all_finite("push.force_n", &self.force_n)?;
        let norm = self.force_n.iter().map(|f| f * f).sum::<f64>().sqrt();
        if norm > MAX_PUSH_FORCE_N {
            return Err(ValueError::OutOfRange {
                field: "push.force_n (magnitude)",
                value: norm,
                allowed: "0..=100 N",
            });
        }
        if self.duration_us == 0 || self.duration_us > MAX_PUSH_DURATION_US {
            return Err(ValueError::OutOfRange {
                field: "push.duration_us",
                value: f64::from(self.duration_us),
                allowed: "1..=1000000",
            });
        }
        Ok(())
    }
}

impl Validate for ClientMsg {
    fn validate(&self) -> Result<(), ValueError> {
        match self {
            ClientMsg::Hello(h) => {
                version(h.version)?;
                h.token.as_deref().map_or(Ok(()), |t| text("hello.token", t, MAX_TOKEN_LEN))
            }
            ClientMsg::Command(c) => c.validate(),
            ClientMsg::Push(p) => p.validate(),
            ClientMsg::Arm | ClientMsg::Disarm | ClientMsg::Reset | ClientMsg::Ping(_) | ClientMsg::StatusRequest => {
                Ok(())
            }
        }
    }
}

impl Validate for SensorFrame {
    fn validate(&self) -> Result<(), ValueError> {
        all_finite("frame.joint_angle_rad", &self.joint_angle_rad.0)?;
        all_finite("frame.joint_velocity_rad_s", &self.joint_velocity_rad_s.0)?;
        all_finite("frame.joint_target_rad", &self.joint_target_rad.0)?;
        all_finite("frame.gyro_rad_s", &self.gyro_rad_s)?;
        all_finite("frame.accel_m_s2", &self.accel_m_s2)?;
        all_finite("frame.tilt", &[self.tilt.roll_rad, self.tilt.pitch_rad])?;
        all_finite("frame.foot_force_n", &self.foot_force_n)?;
        if let Some(t) = &self.truth {
            all_finite("frame.truth.position_m", &t.position_m)?;
            all_finite("frame.truth.roll_pitch_yaw_rad", &t.roll_pitch_yaw_rad)?;
            all_finite("frame.truth.velocity_m_s", &t.velocity_m_s)?;
        }
        Ok(())
    }
}

impl Validate for ServerMsg {
    fn validate(&self) -> Result<(), ValueError> {
        match self {
            ServerMsg::HelloReply(HelloReply::Accepted(w)) => version(w.version),
            // A rejection may carry any version: that is how a client learns the server's.
            ServerMsg::HelloReply(HelloReply::Rejected(_)) => Ok(()),
            ServerMsg::Frame(f) => f.validate(),
            ServerMsg::Error(e) => text("error.detail", &e.detail, MAX_TEXT_LEN),
            ServerMsg::Status(_) | ServerMsg::Pong { .. } => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn command() -> JointCommand {
        JointCommand { seq: 1, horizon_us: 8000, target_rad: JointAngles::splat(0.0) }
    }

    #[test]
    fn commands_outside_limits_or_not_finite_are_refused() {
        assert_eq!(command().validate(), Ok(()));
        let mut c = command();
        c.target_rad[Joint::RlegJoint4] = 2.5;
        assert!(matches!(c.validate(), Err(ValueError::JointOutOfLimits { joint: Joint::RlegJoint4, .. })));
        c.target_rad[Joint::RlegJoint4] = f64::NAN;
        assert!(matches!(c.validate(), Err(ValueError::NotFinite { .. })));
        let mut c = command();
        c.horizon_us = MAX_HORIZON_US + 1;
        assert!(matches!(c.validate(), Err(ValueError::OutOfRange { field: "command.horizon_us", .. })));
    }

    #[test]
    fn pushes_are_bounded() {
        let ok = Push { force_n: [0.0, 20.0, 0.0], duration_us: 100_000 };
        assert_eq!(ok.validate(), Ok(()));
        assert!(Push { force_n: [0.0, 200.0, 0.0], ..ok }.validate().is_err());
        assert!(Push { duration_us: 0, ..ok }.validate().is_err());
        assert!(Push { force_n: [f64::INFINITY, 0.0, 0.0], ..ok }.validate().is_err());
    }

    #[test]
    fn hello_checks_version_and_token_length() {
        assert_eq!(ClientMsg::Hello(Hello::new(Role::Observer, None)).validate(), Ok(()));
        let old = Hello { version: 0, role: Role::Controller, token: None };
        assert_eq!(ClientMsg::Hello(old).validate(), Err(ValueError::UnknownVersion { got: 0 }));
        let long = Hello::new(Role::Controller, Some("x".repeat(MAX_TOKEN_LEN + 1)));
        assert!(matches!(ClientMsg::Hello(long).validate(), Err(ValueError::TextTooLong { .. })));
    }

    #[test]
    fn error_detail_is_cut_at_a_char_boundary() {
        let e = ErrorReport::new(ErrorCode::Malformed, "é".repeat(MAX_TEXT_LEN));
        assert!(e.detail.len() <= MAX_TEXT_LEN);
        assert_eq!(ServerMsg::Error(e).validate(), Ok(()));
    }
}
