//! The server's state machine: calibrating, disarmed, armed, faulted; and the watchdog.
//!
//! ```text
//! Calibrating ──(bias measured)──▶ Disarmed ◀──Disarm── Armed
//!                                     │  ▲                │
//!                                     └──┼──Arm──────────▶│
//!                        Faulted ──Arm───┘(to Armed)      │
//!                           ▲───(watchdog, controller lost, backend failure)
//! ```
//! A fault latches: the loop holds the last applied targets until the controller arms again.

use proto::msg::{ErrorCode, Fault, ServerState};

/// A request the state machine refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Refusal {
    /// Kind, for the client.
    pub code: ErrorCode,
    /// Explanation.
    pub why: &'static str,
}

/// State, latched fault and watchdog counter.
#[derive(Clone, Debug)]
pub struct Supervisor {
    state: ServerState,
    controller: bool,
    fault: Option<Fault>,
    watchdog_cycles: u64,
    silent_cycles: u64,
    calibration_left: u64,
}

impl Supervisor {
    /// Starts calibrating for `calibration_cycles` (straight to disarmed if 0). An armed
    /// controller silent for more than `watchdog_cycles` latches a fault.
    pub fn new(calibration_cycles: u64, watchdog_cycles: u64) -> Self {
        let state = if calibration_cycles == 0 { ServerState::Disarmed } else { ServerState::Calibrating };
        Supervisor {
            state,
            controller: false,
            fault: None,
            watchdog_cycles,
            silent_cycles: 0,
            calibration_left: calibration_cycles,
        }
    }

    /// Current state.
    pub fn state(&self) -> ServerState {
        self.state
    }

    /// The latched fault.
    pub fn fault(&self) -> Option<Fault> {
        self.fault
    }

    /// Whether joint commands are applied now.
    pub fn armed(&self) -> bool {
        self.state == ServerState::Armed
    }

    /// Whether the gyro bias is still being measured.
    pub fn calibrating(&self) -> bool {
        self.state == ServerState::Calibrating
    }

    /// Any message from the controller: it is alive.
    pub fn controller_heard(&mut self) {
        self.silent_cycles = 0;
    }

    /// `periods` loop periods passed. Ends calibration when its time is up (returns true then),
    /// and latches [`Fault::WatchdogTimeout`] when an armed controller stayed silent too long.
    pub fn tick(&mut self, periods: u64) -> bool {
        match self.state {
            ServerState::Calibrating => {
                self.calibration_left = self.calibration_left.saturating_sub(periods);
                if self.calibration_left == 0 {
                    self.state = ServerState::Disarmed;
                    return true;
                }
            }
            ServerState::Armed => {
                self.silent_cycles += periods;
                if self.silent_cycles > self.watchdog_cycles {
                    self.latch(Fault::WatchdogTimeout);
                }
            }
            ServerState::Disarmed | ServerState::Faulted => {}
        }
        false
    }

    /// Arms, clearing a latched fault.
    pub fn arm(&mut self) -> Result<(), Refusal> {
        if self.calibrating() {
            return Err(Refusal {
                code: ErrorCode::WrongState,
                why: "cannot arm while the gyro bias is being measured",
            });
        }
        self.state = ServerState::Armed;
        self.fault = None;
        self.silent_cycles = 0;
        Ok(())
    }

    /// Disarms; a latched fault stays latched.
    pub fn disarm(&mut self) {
        if self.state == ServerState::Armed {
            self.state = ServerState::Disarmed;
        }
    }

    /// After a backend reset: the robot stands somewhere new, so nothing stays armed.
    pub fn after_reset(&mut self) {
        self.disarm();
    }

    /// Whether a controller is connected (as the loop knows it: joined and not lost since).
    pub fn controller(&self) -> bool {
        self.controller
    }

    /// A controller connected.
    pub fn controller_joined(&mut self) {
        self.controller = true;
        self.silent_cycles = 0;
    }

    /// The controller's connection closed: a fault if it was armed.
    pub fn controller_lost(&mut self) {
        self.controller = false;
        if self.armed() {
            self.latch(Fault::ControllerDisconnected);
        }
    }

    /// Latches `fault` (the first one stays if several come at once).
    pub fn latch(&mut self, fault: Fault) {
        if self.state != ServerState::Faulted {
            self.fault = Some(fault);
        }
        self.state = ServerState::Faulted;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn calibration_then_arming() {
        let mut s = Supervisor::new(3, 50);
        assert!(s.arm().is_err());
        assert!(!s.tick(2));
        assert!(s.tick(1));
        assert_eq!(s.state(), ServerState::Disarmed);
        s.arm().expect("calibrated");
        assert!(s.armed());
    }

    #[test]
    fn watchdog_latches_after_the_timeout_and_needs_a_rearm() {
        let mut s = Supervisor::new(0, 50);
        s.arm().expect("no calibration");
        for _ in 0..50 {
            s.tick(1);
        }
        assert!(s.armed(), "exactly the timeout is still fine");
        s.controller_heard();
        for _ in 0..50 {
            s.tick(1);
        }
        assert!(s.armed());
        s.tick(1);
        assert_eq!(s.state(), ServerState::Faulted);
        assert_eq!(s.fault(), Some(Fault::WatchdogTimeout));
        s.disarm();
        assert_eq!(s.state(), ServerState::Faulted, "disarming does not clear a fault");
        s.controller_lost();
        assert_eq!(s.fault(), Some(Fault::WatchdogTimeout), "the first fault stays");
        s.arm().expect("re-arm");
        assert_eq!((s.state(), s.fault()), (ServerState::Armed, None));
    }

    #[test]
    fn losing_the_controller_faults_only_when_armed() {
        let mut s = Supervisor::new(0, 50);
        s.controller_lost();
        assert_eq!(s.state(), ServerState::Disarmed);
        s.arm().expect("arm");
        s.controller_lost();
        assert_eq!(s.fault(), Some(Fault::ControllerDisconnected));
    }
}
