//! The simulated HOAP-2 behind [`proto::backend::Backend`], for the robot-server.
//!
//! The physics runs on its own thread, as a real robot's electronics run beside the server's
//! loop, and meets the loop only through lock-free structures: the loop writes its targets into
//! a triple buffer and adds the cycle's physics steps to an atomic counter; the simulation
//! thread steps until it has done as many, then publishes a sensor sample through a second
//! triple buffer; resets and pushes travel through an SPSC ring, each tagged with the step at
//! which it applies. So whatever rapier allocates, frees or locks, it does so on the simulation
//! thread: the loop's `read` and `write` copy a few hundred bytes and touch a few atomics.
//!
//! The loop never waits for the physics. If the simulation thread lags, the loop reads the newest
//! sample there is, and the thread catches up with the newest targets; the robot's time stays
//! the loop's time. After a reset, until the thread has restored the start state, `read` returns
//! the start stance's sample, which the restored state reproduces.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use proto::JointAngles;
use proto::backend::{Backend, BackendError, SensorSample};
use proto::msg::{BackendKind, Capabilities, Push};

use crate::SimConfig;
use crate::sim::{Sim, SimError};

/// Resets and pushes in flight at once.
const REQUEST_QUEUE: usize = 16;
/// How long the simulation thread sleeps when the loop does not wake it.
const IDLE_WAKE: Duration = Duration::from_millis(5);

/// A request for the simulation thread, applied once it has done `at_step` steps.
#[derive(Clone, Copy, Debug)]
enum Request {
    Reset { at_step: u64, epoch: u64 },
    Push { at_step: u64, push: Push },
}

impl Request {
    fn at_step(&self) -> u64 {
        match *self {
            Request::Reset { at_step, .. } | Request::Push { at_step, .. } => at_step,
        }
    }
}

/// A sensor sample and the reset epoch it belongs to.
#[derive(Clone, Copy, Debug, Default)]
struct Tagged {
    epoch: u64,
    sample: SensorSample,
}

/// Counters both sides read.
#[derive(Debug, Default)]
struct Counters {
    requested: AtomicU64,
    done: AtomicU64,
    stop: AtomicBool,
}

/// A [`Sim`] on its own thread, as a robot-server backend.
pub struct SimBackend {
    counters: Arc<Counters>,
    targets: triple_buffer::Input<JointAngles>,
    samples: triple_buffer::Output<Tagged>,
    requests: rtrb::Producer<Request>,
    requested: u64,
    epoch: u64,
    step_s: f64,
    start_pose: JointAngles,
    start_sample: SensorSample,
    thread: Option<JoinHandle<()>>,
    waker: std::thread::Thread,
    refusal: Option<String>,
}

impl SimBackend {
    /// Builds and settles the simulation and starts its thread at normal scheduling.
    pub fn new(cfg: SimConfig) -> Result<SimBackend, SimError> {
        SimBackend::spawn(Sim::new(cfg)?, 0)
    }

    /// Moves `sim` onto a thread named `sim-physics`, under SCHED_FIFO `priority` unless it is 0
    /// (a refusal leaves it at normal scheduling and is reported by [`SimBackend::refusal`]).
    pub fn spawn(mut sim: Sim, priority: u8) -> Result<SimBackend, SimError> {
        let mut start_sample = SensorSample::default();
        sim.sense(&mut start_sample);
        let start_pose = *sim.start_pose();
        let step_s = sim.step_s();
        let counters = Arc::new(Counters::default());
        let (targets, targets_out) = triple_buffer::triple_buffer(&start_pose);
        let (samples_in, samples) = triple_buffer::triple_buffer(&Tagged { epoch: 0, sample: start_sample });
        let (requests, requests_rx) = rtrb::RingBuffer::new(REQUEST_QUEUE);
        let (refusal_tx, refusal_rx) = std::sync::mpsc::sync_channel(1);
        let mut physics = Physics { sim, counters: counters.clone(), targets: targets_out, samples: samples_in };
        let thread = std::thread::Builder::new()
            .name("sim-physics".into())
            .spawn(move || {
                // The receiver waits for this before returning.
                let _ = refusal_tx.send(set_fifo(priority).err());
                physics.run(requests_rx);
            })
            .map_err(SimError::Thread)?;
        let refusal = refusal_rx.recv().ok().flatten();
        Ok(SimBackend {
            counters,
            targets,
            samples,
            requests,
            requested: 0,
            epoch: 0,
            step_s,
            start_pose,
            start_sample,
            waker: thread.thread().clone(),
            thread: Some(thread),
            refusal,
        })
    }

    /// The pose every episode starts in.
    pub fn start_pose(&self) -> &JointAngles {
        &self.start_pose
    }

    /// Why the simulation thread runs at normal scheduling, if SCHED_FIFO was asked for and
    /// refused.
    pub fn refusal(&self) -> Option<&str> {
        self.refusal.as_deref()
    }

    /// Physics steps the loop has asked for so far, and those done.
    pub fn steps(&self) -> (u64, u64) {
        (self.requested, self.counters.done.load(Ordering::Acquire))
    }

    /// Blocks until the simulation thread has done every step asked for, or `timeout` passed;
    /// true if it caught up. For tests and benchmarks, never for the loop.
    pub fn wait_idle(&self, timeout: Duration) -> bool {
        let until = Instant::now() + timeout;
        while self.counters.done.load(Ordering::Acquire) < self.requested {
            if Instant::now() > until {
                return false;
            }
            std::thread::sleep(Duration::from_micros(200));
        }
        true
    }
}

impl Drop for SimBackend {
    fn drop(&mut self) {
        self.counters.stop.store(true, Ordering::Release);
        self.waker.unpark();
        if let Some(h) = self.thread.take() {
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
        let newest = self.samples.read();
        *out = if newest.epoch == self.epoch { newest.sample } else { self.start_sample };
        Ok(())
    }

    fn write(&mut self, target_rad: &JointAngles, dt_s: f64) -> Result<(), BackendError> {
        self.targets.write(*target_rad);
        self.requested += ((dt_s / self.step_s).round() as u64).max(1);
        self.counters.requested.store(self.requested, Ordering::Release);
        self.waker.unpark();
        Ok(())
    }

    fn reset(&mut self) -> Result<(), BackendError> {
        let request = Request::Reset { at_step: self.requested, epoch: self.epoch + 1 };
        self.requests.push(request).map_err(|_| BackendError::Fault("reset refused: the simulation is still busy"))?;
        self.epoch += 1;
        self.waker.unpark();
        Ok(())
    }

    fn push(&mut self, push: &Push) -> Result<(), BackendError> {
        self.requests
            .push(Request::Push { at_step: self.requested, push: *push })
            .map_err(|_| BackendError::Fault("push refused: the simulation is still busy"))?;
        self.waker.unpark();
        Ok(())
    }
}

/// The simulation thread's side.
struct Physics {
    sim: Sim,
    counters: Arc<Counters>,
    targets: triple_buffer::Output<JointAngles>,
    samples: triple_buffer::Input<Tagged>,
}

impl Physics {
    fn run(&mut self, mut requests: rtrb::Consumer<Request>) {
        let mut done = 0;
        let mut epoch = 0;
        let mut sample = SensorSample::default();
        while !self.counters.stop.load(Ordering::Acquire) {
            let requested = self.counters.requested.load(Ordering::Acquire);
            let before = (done, epoch);
            while let Ok(r) = requests.peek().copied() {
                if r.at_step() > requested {
                    // Asked for before the write that covers its step arrived: next round.
                    break;
                }
                done = self.step_to(done, r.at_step());
                match r {
                    Request::Reset { epoch: e, .. } => {
                        self.sim.reset();
                        epoch = e;
                    }
                    Request::Push { push, .. } => self.sim.push(push.force_n, f64::from(push.duration_us) * 1e-6),
                }
                let _ = requests.pop();
            }
            done = self.step_to(done, requested);
            if (done, epoch) == before {
                std::thread::park_timeout(IDLE_WAKE);
                continue;
            }
            self.sim.sense(&mut sample);
            self.samples.write(Tagged { epoch, sample });
        }
    }

    /// Steps with the newest targets until `n` steps are done; returns the count.
    fn step_to(&mut self, mut done: u64, n: u64) -> u64 {
        while done < n {
            self.sim.set_targets(self.targets.read());
            self.sim.step();
            done += 1;
        }
        self.counters.done.store(done, Ordering::Release);
        done
    }
}

/// Puts the calling thread under SCHED_FIFO at `priority`; 0 leaves it alone.
fn set_fifo(priority: u8) -> Result<(), String> {
    if priority == 0 {
        return Ok(());
    }
    let param = libc::sched_param { sched_priority: i32::from(priority) };
    // SAFETY: pthread_self() names the calling thread, and `param` is a valid sched_param that
    // outlives the call.
    let rc = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
    if rc == 0 {
        Ok(())
    } else {
        Err(format!(
            "cannot run the simulation thread under SCHED_FIFO priority {priority} ({}); it runs at normal scheduling",
            std::io::Error::from_raw_os_error(rc)
        ))
    }
}
