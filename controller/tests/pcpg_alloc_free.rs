//! Stepping the PCPG network allocates nothing (counted by a wrapping global allocator).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn stepping_the_gait_network_does_not_allocate() {
    let motion =
        proto::motion::Motion::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/hoap2/walk.csv"))
            .expect("walk");
    let variant = controller::pcpg::learn::Variant::Improved;
    let teach = controller::pcpg::gait::TeachingSignal::from_motion(&motion, &variant.teach_options(), 1.0);
    let mut gait = controller::pcpg::gait::Gait::new(variant.params(10.0), &teach, 5, 2.5).expect("builds");
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for _ in 0..1000 {
        gait.step(0.001, Some(&teach));
    }
    gait.network.set_learning(false);
    gait.network.set_coupling(true);
    for _ in 0..1000 {
        gait.step(0.008, None);
        std::hint::black_box(gait.targets());
    }
    assert_eq!(ALLOCATIONS.load(Ordering::Relaxed), before, "learning and free steps allocate");
}
