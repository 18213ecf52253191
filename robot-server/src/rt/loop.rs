//! The 1 ms loop: sense, estimate, take requests, supervise, interpolate, actuate, publish.
//!
//! [`RtLoop::run`] paces the cycles on absolute deadlines from a [`Clock`] and records each
//! wake-up's lateness; [`RtLoop::cycle`] is one cycle and can be driven directly by tests.
//! Nothing here allocates, locks or logs: requests arrive and events and frames leave through
//! [`LoopLink`]'s lock-free queues and triple buffer.

use std::sync::atomic::Ordering;

use proto::backend::{Backend, BackendError, SensorSample};
use proto::msg::{Fault, LoopHealth, SensorFrame, Tilt};
use proto::tilt::{BiasCalibrator, TiltEstimator, TiltFilter};

use crate::rt::clock::{Clock, Pacer};
use crate::rt::link::{LoopEvent, LoopLink, LoopRequest};
use crate::rt::supervisor::{Refusal, Supervisor};
use proto::interp::Interpolator;

/// What the loop needs from the configuration.
#[derive(Clone, Copy, Debug)]
pub struct LoopParams {
    /// Period (µs).
    pub period_us: u32,
    /// Gyro-bias measurement at start-up (ms).
    pub calibration_ms: u32,
    /// Watchdog timeout for an armed controller (ms).
    pub watchdog_timeout_ms: u32,
    /// Tilt estimation method.
    pub tilt: TiltFilter,
}

impl LoopParams {
    fn cycles(&self, ms: u32) -> u64 {
        (u64::from(ms) * 1000).div_ceil(u64::from(self.period_us))
    }
}

/// The real-time loop over a backend `B`, timed by clock `C`.
pub struct RtLoop<B: Backend, C: Clock> {
    backend: B,
    clock: C,
    link: LoopLink,
    period_us: u64,
    period_s: f64,
    interp: Interpolator,
    supervisor: Supervisor,
    calibrator: BiasCalibrator,
    tilt: TiltEstimator,
    sample: SensorSample,
    fresh: SensorSample,
    last_command_seq: u64,
    refused_command_reported: bool,
    frame_seq: u64,
    overruns: u64,
    /// Report the state this cycle even if it did not change (the first cycle, a new controller).
    report_state: bool,
}

impl<B: Backend, C: Clock> RtLoop<B, C> {
    /// A loop that starts by holding the pose the backend reports now.
    pub fn new(mut backend: B, clock: C, link: LoopLink, params: LoopParams) -> Result<Self, BackendError> {
        let mut sample = SensorSample::default();
        backend.read(&mut sample)?;
        let period_s = f64::from(params.period_us) * 1e-6;
        Ok(RtLoop {
            interp: Interpolator::new(&sample.joint_angle_rad, period_s),
            supervisor: Supervisor::new(
                params.cycles(params.calibration_ms),
                params.cycles(params.watchdog_timeout_ms),
            ),
            calibrator: BiasCalibrator::default(),
            tilt: TiltEstimator::new(params.tilt, [0.0; 3]),
            backend,
            clock,
            link,
            period_us: u64::from(params.period_us),
            period_s,
            sample,
            fresh: sample,
            last_command_seq: 0,
            refused_command_reported: false,
            frame_seq: 0,
            overruns: 0,
            report_state: true,
        })
    }

    /// The backend (for tests and benchmarks).
    pub fn backend(&self) -> &B {
        &self.backend
    }

    /// The counters shared with the relay.
    pub fn shared(&self) -> &std::sync::Arc<crate::rt::link::Shared> {
        &self.link.shared
    }

    /// The state machine (for tests).
    pub fn supervisor(&self) -> &Supervisor {
        &self.supervisor
    }

    /// Runs cycles on absolute deadlines until [`Shared::request_stop`](crate::rt::link::Shared),
    /// then returns the backend.
    pub fn run(mut self) -> B {
        let period_ns = self.period_us * 1000;
        let mut pacer = Pacer::new(self.clock.now_ns(), period_ns);
        let mut periods = 1;
        while !self.link.shared.stop_requested() {
            self.clock.sleep_until_ns(pacer.deadline_ns());
            let woke_ns = self.clock.now_ns();
            self.link.shared.lateness.record(woke_ns.saturating_sub(pacer.deadline_ns()));
            self.cycle(woke_ns, periods);
            let done_ns = self.clock.now_ns();
            self.link.shared.compute.record(done_ns.saturating_sub(woke_ns));
            periods = pacer.advance(done_ns);
            self.overruns = pacer.overruns();
            self.link.shared.overruns.store(self.overruns, Ordering::Relaxed);
        }
        self.backend
    }

    /// One cycle at `now_ns`, standing for `periods` loop periods (more than one after an overrun).
    pub fn cycle(&mut self, now_ns: u64, periods: u64) {
        let before = (self.supervisor.state(), self.supervisor.fault(), self.supervisor.controller());
        let dt_s = periods as f64 * self.period_s;

        self.sense();
        if self.supervisor.calibrating() {
            self.calibrator.add(self.sample.gyro_rad_s);
        } else {
            self.tilt.update(self.sample.gyro_rad_s, self.sample.accel_m_s2, dt_s);
        }
        while let Ok(request) = self.link.requests.pop() {
            self.handle(request);
        }
        if self.supervisor.tick(periods) {
            self.tilt.set_bias(self.calibrator.mean());
            self.tilt.set_tilt(Tilt::default());
        }
        if before.0 == proto::msg::ServerState::Armed && !self.supervisor.armed() {
            self.interp.hold();
        }
        let targets = *self.interp.step(periods);
        if let Err(e) = self.backend.write(&targets, dt_s) {
            self.fail(e);
        }
        // The change is reported before the frame that shows it, so that the relay's status
        // is never behind a frame a client has already read.
        let after = (self.supervisor.state(), self.supervisor.fault(), self.supervisor.controller());
        if after != before || self.report_state {
            self.report_state = false;
            // A new state (or a new controller) gets its own refusal of the first command.
            self.refused_command_reported = false;
            self.link.report(LoopEvent::State { state: after.0, fault: after.1, controller: after.2 });
        }
        self.publish(now_ns);
        self.link.shared.cycles.fetch_add(1, Ordering::Relaxed);
    }

    fn sense(&mut self) {
        match self.backend.read(&mut self.fresh) {
            Ok(()) if self.fresh.is_finite() => self.sample = self.fresh,
            Ok(()) => self.fail(BackendError::Fault("non-finite sensor values")),
            Err(e) => self.fail(e),
        }
    }

    fn fail(&mut self, error: BackendError) {
        self.supervisor.latch(Fault::BackendFailure);
        self.interp.hold();
        self.link.report(LoopEvent::Backend(error));
    }

    fn refuse(&mut self, refusal: Refusal) {
        self.link.report(LoopEvent::Refused(refusal));
    }

    fn handle(&mut self, request: LoopRequest) {
        if request != LoopRequest::ControllerLost {
            self.supervisor.controller_heard();
        }
        match request {
            LoopRequest::Command(c) if self.supervisor.armed() => {
                let horizon_cycles = u64::from(c.horizon_us).div_ceil(self.period_us);
                self.interp.set_goal(&c.target_rad, horizon_cycles);
                self.last_command_seq = c.seq;
                self.refused_command_reported = false;
            }
            LoopRequest::Command(_) => {
                // Report the first refused command after each change of state or controller, not
                // all of them.
                if !self.refused_command_reported {
                    self.refused_command_reported = true;
                    self.refuse(Refusal {
                        code: proto::msg::ErrorCode::WrongState,
                        why: "commands are applied only while armed; send Arm first",
                    });
                }
            }
            LoopRequest::Arm => match self.supervisor.arm() {
                Ok(()) => {
                    self.interp.hold();
                    self.refused_command_reported = false;
                }
                Err(r) => self.refuse(r),
            },
            LoopRequest::Disarm => {
                self.supervisor.disarm();
                self.interp.hold();
            }
            LoopRequest::Reset => match self.backend.reset() {
                Ok(()) => {
                    self.sense();
                    self.interp.reset_to(&self.sample.joint_angle_rad);
                    self.tilt.set_tilt(Tilt::default());
                    self.supervisor.after_reset();
                }
                Err(e) => self.refuse(Refusal { code: proto::msg::ErrorCode::Unsupported, why: unsupported(e) }),
            },
            LoopRequest::Push(p) => {
                if let Err(e) = self.backend.push(&p) {
                    self.refuse(Refusal { code: proto::msg::ErrorCode::Unsupported, why: unsupported(e) });
                }
            }
            LoopRequest::Heartbeat => {}
            LoopRequest::ControllerJoined => {
                self.supervisor.controller_joined();
                // `last_command_seq` speaks of the current controller's commands only.
                self.last_command_seq = 0;
                // A new controller always gets a status, even if nothing else changed.
                self.report_state = true;
            }
            LoopRequest::ControllerLost => self.supervisor.controller_lost(),
        }
    }

    fn publish(&mut self, now_ns: u64) {
        self.frame_seq += 1;
        let health = LoopHealth {
            cycles: self.link.shared.cycles() + 1,
            overruns: self.overruns,
            worst_lateness_us: self.link.shared.worst_lateness_us(),
            worst_compute_us: self.link.shared.worst_compute_us(),
        };
        let s = &self.sample;
        *self.link.frames.input_buffer_mut() = SensorFrame {
            seq: self.frame_seq,
            time_ns: now_ns,
            state: self.supervisor.state(),
            fault: self.supervisor.fault(),
            joint_angle_rad: s.joint_angle_rad,
            joint_velocity_rad_s: s.joint_velocity_rad_s,
            joint_target_rad: *self.interp.output(),
            gyro_rad_s: s.gyro_rad_s,
            accel_m_s2: s.accel_m_s2,
            tilt: self.tilt.tilt(),
            foot_force_n: s.foot_force_n,
            last_command_seq: self.last_command_seq,
            health,
            truth: s.truth,
        };
        self.link.frames.publish();
        if let Some(waker) = &self.link.waker {
            waker.unpark();
        }
    }
}

fn unsupported(e: BackendError) -> &'static str {
    match e {
        BackendError::Unsupported("reset") => "this backend cannot reset",
        BackendError::Unsupported("push") => "this backend cannot be pushed",
        _ => "the backend refused the request",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::mock::MockBackend;
    use crate::config::MockConfig;
    use crate::rt::link::{RelayLink, link};
    use proto::msg::{JointCommand, ServerState};
    use proto::{Joint, JointAngles};

    /// Time stands still; tests call `cycle` themselves.
    struct NoClock;
    impl Clock for NoClock {
        fn now_ns(&self) -> u64 {
            0
        }
        fn sleep_until_ns(&mut self, _: u64) {}
    }

    fn exact_mock() -> MockConfig {
        MockConfig {
            servo_time_constant_ms: 0.0,
            gyro_noise_rad_s: 0.0,
            accel_noise_m_s2: 0.0,
            ..MockConfig::default()
        }
    }

    fn setup(calibration_ms: u32) -> (RtLoop<MockBackend, NoClock>, RelayLink) {
        let (l, r) = link(16);
        let params = LoopParams { period_us: 1000, calibration_ms, watchdog_timeout_ms: 50, tilt: TiltFilter::Gyro };
        let backend = MockBackend::new(&exact_mock(), JointAngles::splat(0.0));
        (RtLoop::new(backend, NoClock, l, params).expect("mock reads"), r)
    }

    fn knee_command(seq: u64, knee_rad: f64, horizon_us: u32) -> LoopRequest {
        let mut target_rad = JointAngles::splat(0.0);
        target_rad[Joint::LlegJoint4] = knee_rad;
        LoopRequest::Command(JointCommand { seq, horizon_us, target_rad })
    }

    fn knee(l: &RtLoop<MockBackend, NoClock>) -> f64 {
        l.backend().target()[Joint::LlegJoint4]
    }

    #[test]
    fn commands_apply_only_when_armed_and_are_interpolated() {
        let (mut l, mut r) = setup(0);
        r.requests.push(knee_command(1, 0.02, 8000)).expect("queue");
        l.cycle(0, 1);
        assert_eq!(knee(&l), 0.0, "disarmed: the command is refused");
        assert!(matches!(r.events.pop(), Ok(LoopEvent::Refused(_))));
        r.requests.push(LoopRequest::Arm).expect("queue");
        r.requests.push(knee_command(2, 0.02, 8000)).expect("queue");
        l.cycle(0, 1);
        assert!((knee(&l) - 0.0025).abs() < 1e-12, "one eighth of the way after one cycle");
        for _ in 0..7 {
            l.cycle(0, 1);
        }
        assert!((knee(&l) - 0.02).abs() < 1e-12);
        let frame = *r.frames.read();
        assert_eq!((frame.state, frame.last_command_seq), (ServerState::Armed, 2));
        assert!((frame.joint_target_rad[Joint::LlegJoint4] - 0.02).abs() < 1e-12);
    }

    #[test]
    fn silence_latches_a_fault_and_holds_the_last_applied_position() {
        let (mut l, mut r) = setup(0);
        r.requests.push(LoopRequest::Arm).expect("queue");
        r.requests.push(knee_command(1, 0.5, 100_000)).expect("queue");
        for _ in 0..51 {
            l.cycle(0, 1);
        }
        let held = knee(&l);
        assert!(held > 0.0 && held < 0.5, "mid-move: {held}");
        l.cycle(0, 1);
        assert_eq!(l.supervisor().fault(), Some(Fault::WatchdogTimeout));
        let at_fault = knee(&l);
        for _ in 0..100 {
            l.cycle(0, 1);
            assert_eq!(knee(&l), at_fault, "holds, never extrapolates");
        }
        // Commands after the fault are refused until re-armed.
        r.requests.push(knee_command(2, 0.1, 0)).expect("queue");
        l.cycle(0, 1);
        assert_eq!(knee(&l), at_fault);
        r.requests.push(LoopRequest::Arm).expect("queue");
        r.requests.push(knee_command(3, 0.1, 0)).expect("queue");
        l.cycle(0, 1);
        assert!(knee(&l) < at_fault, "armed again, moving towards 0.1");
    }

    #[test]
    fn bias_is_measured_during_calibration() {
        let (mut l, mut r) = setup(100);
        r.requests.push(LoopRequest::Arm).expect("queue");
        l.cycle(0, 1);
        assert!(matches!(r.events.pop(), Ok(LoopEvent::Refused(_))), "no arming while calibrating");
        for _ in 0..99 {
            l.cycle(0, 1);
        }
        assert_eq!(l.supervisor().state(), ServerState::Disarmed);
        // The still mock's gyro reads exactly its bias, so the tilt stays at zero afterwards.
        for _ in 0..1000 {
            l.cycle(0, 1);
        }
        let frame = *r.frames.read();
        assert!(frame.tilt.roll_rad.abs() < 1e-12 && frame.tilt.pitch_rad.abs() < 1e-12, "{:?}", frame.tilt);
    }

    struct Broken(MockBackend);
    impl Backend for Broken {
        fn kind(&self) -> proto::msg::BackendKind {
            self.0.kind()
        }
        fn capabilities(&self) -> proto::msg::Capabilities {
            self.0.capabilities()
        }
        fn read(&mut self, out: &mut SensorSample) -> Result<(), BackendError> {
            self.0.read(out)?;
            if self.0.time_s() > 0.0105 {
                out.gyro_rad_s[0] = f64::NAN;
            }
            Ok(())
        }
        fn write(&mut self, t: &proto::JointAngles, dt: f64) -> Result<(), BackendError> {
            self.0.write(t, dt)
        }
    }

    #[test]
    fn non_finite_sensors_latch_a_backend_fault() {
        let (lk, mut r) = link(16);
        let params = LoopParams { period_us: 1000, calibration_ms: 0, watchdog_timeout_ms: 50, tilt: TiltFilter::Gyro };
        let backend = Broken(MockBackend::new(&exact_mock(), JointAngles::splat(0.0)));
        let mut l = RtLoop::new(backend, NoClock, lk, params).expect("reads");
        r.requests.push(LoopRequest::Arm).expect("queue");
        for _ in 0..20 {
            l.cycle(0, 1);
        }
        assert_eq!(l.supervisor().fault(), Some(Fault::BackendFailure));
        let frame = *r.frames.read();
        assert!(frame.gyro_rad_s[0].is_finite(), "frames carry the last good sample");
    }
}
