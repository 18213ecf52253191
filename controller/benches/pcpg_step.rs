//! One 8 ms step of the whole HOAP-2 PCPG network (12 PCPGs × 5 oscillators, RK4), running
//! free with its couplings on, as the controller steps it. Target: under 20 µs.
//!
//!     cargo bench -p controller --bench pcpg_step

use criterion::{Criterion, criterion_group, criterion_main};

fn bench(c: &mut Criterion) {
    let motion =
        proto::motion::Motion::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/hoap2/walk.csv"))
            .expect("vendor walk");
    let variant = controller::pcpg::learn::Variant::Improved;
    let teach = controller::pcpg::gait::TeachingSignal::from_motion(&motion, &variant.teach_options(), 1.0);
    let mut gait = controller::pcpg::gait::Gait::new(variant.params(20.0), &teach, 5, 2.5).expect("builds");
    for _ in 0..20_000 {
        gait.step(0.001, Some(&teach));
    }
    gait.network.set_learning(false);
    gait.network.set_coupling(true);
    c.bench_function("pcpg_network_step_8ms", |b| {
        b.iter(|| {
            gait.step(0.008, None);
            std::hint::black_box(gait.targets())
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
