//! The simulated HOAP-2 behind [`proto::backend::Backend`], for the robot-server.
//!
//! The server calls [`Backend::write`] once per 1 ms loop cycle; each call steps the physics
//! over that time. A reset must not allocate or free in the loop, so it swaps in a spare copy of
//! the start snapshot and hands the old state to a helper thread, which frees it and prepares the
//! next spare. A second reset before that spare is ready (a few ms) is refused.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use proto::JointAngles;
use proto::backend::{Backend, BackendError, SensorSample};
use proto::msg::{BackendKind, Capabilities, Push};

use crate::SimConfig;
use crate::model::PhysicsState;
use crate::sim::{Sim, SimError};

/// A [`Sim`] as a robot-server backend.
pub struct SimBackend {
    sim: Sim,
    spare: Option<PhysicsState>,
    used: rtrb::Producer<PhysicsState>,
    fresh: rtrb::Consumer<PhysicsState>,
    stop: Arc<AtomicBool>,
    helper: Option<JoinHandle<()>>,
}

impl SimBackend {
    /// Builds and settles the simulation, and starts the snapshot helper thread.
    pub fn new(cfg: SimConfig) -> Result<SimBackend, SimError> {
        SimBackend::from_sim(Sim::new(cfg)?)
    }

    /// Wraps an existing simulation.
    pub fn from_sim(sim: Sim) -> Result<SimBackend, SimError> {
        let (used, mut used_rx) = rtrb::RingBuffer::<PhysicsState>::new(4);
        let (mut fresh_tx, fresh) = rtrb::RingBuffer::<PhysicsState>::new(1);
        let snapshot = sim.snapshot();
        let stop = Arc::new(AtomicBool::new(false));
        let stop_helper = stop.clone();
        let helper = std::thread::Builder::new()
            .name("sim-snapshots".into())
            .spawn(move || {
                while !stop_helper.load(Ordering::Acquire) {
                    match used_rx.pop() {
                        Ok(old) => {
                            drop(old);
                            // A slot is free: the loop just consumed the previous spare.
                            let _ = fresh_tx.push(snapshot.clone());
                        }
                        Err(_) => std::thread::sleep(Duration::from_millis(2)),
                    }
                }
            })
            .ok();
        Ok(SimBackend { spare: Some(sim.snapshot()), sim, used, fresh, stop, helper })
    }

    /// The simulation.
    pub fn sim(&self) -> &Sim {
        &self.sim
    }
}

impl Drop for SimBackend {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
        if let Some(h) = self.helper.take() {
            let _ = h.join();
        }
    }
}

impl Backend for SimBackend {
    fn kind(&self) -> BackendKind {
        BackendKind::Sim
    }

    fn capabilities(&self) -> Capabilities {
        Capabilities { reset: true, push: true }
    }

    fn read(&mut self, out: &mut SensorSample) -> Result<(), BackendError> {
        self.sim.sense(out);
        Ok(())
    }

    fn write(&mut self, target_rad: &JointAngles, dt_s: f64) -> Result<(), BackendError> {
        self.sim.set_targets(target_rad);
        let steps = ((dt_s / self.sim.step_s()).round() as u64).max(1);
        for _ in 0..steps {
            self.sim.step();
        }
        if self.spare.is_none()
            && let Ok(s) = self.fresh.pop()
        {
            self.spare = Some(s);
        }
        Ok(())
    }

    fn reset(&mut self) -> Result<(), BackendError> {
        let spare = self
            .spare
            .take()
            .ok_or(BackendError::Fault("reset refused: the next start snapshot is still being copied"))?;
        let old = self.sim.reset_from(spare);
        // The ring holds 4 and the helper empties it within milliseconds; if it is full anyway,
        // the old state is freed here, which is slow but correct.
        if let Err(rtrb::PushError::Full(old)) = self.used.push(old) {
            drop(old);
        }
        Ok(())
    }

    fn push(&mut self, push: &Push) -> Result<(), BackendError> {
        self.sim.push(push.force_n, f64::from(push.duration_us) * 1e-6);
        Ok(())
    }
}
