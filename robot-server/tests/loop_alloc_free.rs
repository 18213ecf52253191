//! The real-time loop never allocates, with either backend: a counting allocator counts every
//! allocation and free made on the loop thread while it runs the vendor walk for 15 s of real
//! time, with a push, a reset, arming, disarming and refused commands on the way.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use proto::JointAngles;
use proto::backend::Backend;
use proto::motion::Motion;
use proto::msg::{JointCommand, Push, ServerState};
use proto::tilt::TiltFilter;
use robot_server::backend::mock::MockBackend;
use robot_server::config::MockConfig;
use robot_server::rt::clock::MonotonicClock;
use robot_server::rt::link::{LoopRequest, link};
use robot_server::rt::{LoopParams, RtLoop};
use sim_backend::backend::SimBackend;
use sim_backend::{Sim, SimConfig};

struct Counting;

thread_local! {
    static WATCHED: Cell<bool> = const { Cell::new(false) };
}
static LOOP_ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

fn count() {
    // `try_with`: a thread being torn down has no thread-locals left, and is not the loop.
    if WATCHED.try_with(Cell::get).unwrap_or(false) {
        LOOP_ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
    }
}

// SAFETY: every call is forwarded to the system allocator unchanged; counting has no effect on
// the memory returned.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: forwarded with the caller's layout.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        count();
        // SAFETY: `ptr` came from `System.alloc` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: forwarded unchanged.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

fn vendor_walk() -> Motion {
    Motion::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/hoap2/walk.csv")).expect("walk")
}

/// Runs the loop over `backend` on a watched thread while this thread plays the vendor walk to
/// it for `seconds`; returns (loop allocations, cycles, last frame's forward travel if any).
fn walk_with<B: Backend + 'static>(backend: B, seconds: f64) -> (u64, u64, Option<f64>) {
    let (loop_link, mut relay) = link(256);
    let params = LoopParams { period_us: 1000, calibration_ms: 200, watchdog_timeout_ms: 50, tilt: TiltFilter::Gyro };
    let rt_loop = RtLoop::new(backend, MonotonicClock::new(), loop_link, params).expect("first read");
    let before = LOOP_ALLOCATIONS.load(Ordering::Relaxed);
    let handle = std::thread::Builder::new()
        .name("rt-loop".into())
        .spawn(move || {
            WATCHED.with(|w| w.set(true));
            let backend = rt_loop.run();
            WATCHED.with(|w| w.set(false));
            backend
        })
        .expect("thread");
    let motion = vendor_walk();
    let start = Instant::now();
    let mut seq = 0;
    let mut armed_at = None;
    let mut pushed = false;
    let mut reset = false;
    let mut send = |r: LoopRequest| relay.requests.push(r).expect("queue has room");
    // A command while calibrating is refused (an event the loop reports).
    send(LoopRequest::Command(JointCommand { seq: 1, horizon_us: 8000, target_rad: *motion.first_pose() }));
    while start.elapsed().as_secs_f64() < seconds {
        std::thread::sleep(Duration::from_millis(8));
        let frame = *relay.frames.read();
        while relay.events.pop().is_ok() {}
        match (frame.state, armed_at) {
            (ServerState::Disarmed, None) => {
                send(LoopRequest::Arm);
                armed_at = Some(Instant::now());
            }
            (ServerState::Armed, Some(t0)) => {
                let t = t0.elapsed().as_secs_f64();
                seq += 1;
                send(LoopRequest::Command(JointCommand { seq, horizon_us: 8000, target_rad: motion.sample(t) }));
                if t > 3.0 && !pushed {
                    send(LoopRequest::Push(Push { force_n: [0.0, 3.0, 0.0], duration_us: 100_000 }));
                    pushed = true;
                }
                if t > 6.0 && !reset {
                    // Reset mid-walk, then carry on from the start stance: disarm, reset, arm.
                    send(LoopRequest::Disarm);
                    send(LoopRequest::Reset);
                    send(LoopRequest::Arm);
                    armed_at = Some(Instant::now());
                    reset = true;
                }
            }
            _ => send(LoopRequest::Heartbeat),
        }
    }
    send(LoopRequest::Disarm);
    std::thread::sleep(Duration::from_millis(20));
    let walked = relay.frames.read().truth.map(|t| t.position_m[0]);
    relay.shared.request_stop();
    let backend = handle.join().expect("the loop thread ends");
    let cycles = relay.shared.cycles();
    let allocations = LOOP_ALLOCATIONS.load(Ordering::Relaxed) - before;
    drop(backend);
    (allocations, cycles, walked)
}

#[test]
fn the_loop_never_allocates_with_either_backend() {
    // The simulated HOAP-2: 15 s, the last 9 s of it walking again after the reset.
    let sim = Sim::new(SimConfig::default()).expect("sim builds");
    let backend = SimBackend::spawn(sim, 0).expect("physics thread");
    let (allocations, cycles, walked) = walk_with(backend, 15.0);
    assert_eq!(allocations, 0, "the loop thread allocated or freed {allocations} times");
    assert!(cycles > 13_000, "the loop ran {cycles} cycles in 15 s");
    let walked = walked.expect("the simulation reports its truth");
    assert!(walked > 0.2, "the robot walked {walked} m after the reset");

    // The mock.
    let mock = MockBackend::new(&MockConfig::default(), JointAngles::splat(0.0));
    let (allocations, cycles, _) = walk_with(mock, 3.0);
    assert_eq!(allocations, 0, "the loop thread allocated or freed {allocations} times");
    assert!(cycles > 2_500, "{cycles}");
}
