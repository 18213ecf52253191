//! The HOAP-2 gait network on the vendor walk: a short run here, the full 250 s + 100 s runs as
//! ignored tests (`cargo test --release -p controller --test pcpg_gait -- --ignored`), and the
//! network file.

use std::path::PathBuf;

use controller::pcpg::gait::{Gait, TeachOptions, TeachingSignal};
use controller::pcpg::learn::{LearnPlan, LearnReport, Variant, learn};

fn vendor_walk() -> proto::motion::Motion {
    proto::motion::Motion::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/hoap2/walk.csv"))
        .expect("walk")
}

fn run(variant: Variant, learn_s: f64, free_s: f64) -> (Gait, LearnReport) {
    let motion = vendor_walk();
    let teach = TeachingSignal::from_motion(&motion, &variant.teach_options(), 1.0);
    let raw = TeachingSignal::from_motion(&motion, &TeachOptions::RAW, 1.0);
    let plan = LearnPlan {
        params: variant.params(learn_s),
        oscillators: 5,
        omega0: 2.5,
        learn_s,
        free_s,
        learn_dt_s: 0.001,
        free_dt_s: 0.008,
        fast_s: 20.0,
        trace_dt_s: 1.0,
    };
    let (gait, report, _) = learn(&teach, Some(&raw), &plan, |_, _| {}).expect("network builds");
    (gait, report)
}

#[test]
fn the_vendor_cycle_is_2_5_s_and_five_harmonics_fit_it_within_7_centiradians() {
    let t = TeachingSignal::from_motion(&vendor_walk(), &TeachOptions::RAW, 1.0);
    assert!((t.period_s - 2.514).abs() < 1e-9);
    // The floor a 5-oscillator PCPG can reach on the raw recording: its jitter and steps lie
    // beyond the fifth harmonic.
    let (rms, max) = t.truncation_error(5);
    assert!(rms < 0.01 && max > 0.05 && max < 0.07, "rms {rms} max {max}");
}

#[test]
fn a_short_learning_run_reproduces_the_gait_running_free() {
    let (_, r) = run(Variant::Improved, 100.0, 20.0);
    // After 100 s of learning (the full runs learn for 250 s) the network runs free within a
    // tenth of a radian, better than the thesis's 0.143 (measured here: 0.087), and within 0.13
    // at 1.5 times the speed (measured: 0.117).
    assert!(r.max_abs_error_rad < 0.1, "{r:?}");
    assert!(r.rms_error_rad < 0.02, "{r:?}");
    assert!(r.max_abs_error_fast_rad.is_some_and(|e| e < 0.13), "{r:?}");
}

#[test]
#[ignore = "250 s of learning; run with --release --ignored"]
fn the_thesis_recipe_reproduces_the_thesis_error() {
    let (_, r) = run(Variant::Thesis, 250.0, 100.0);
    // Thesis §4.2: 0.1430 rad 100 s after the teaching signal is switched off.
    assert!(r.max_abs_error_rad < 0.143, "{r:?}");
}

#[test]
#[ignore = "250 s of learning; run with --release --ignored"]
fn the_improved_recipe_beats_five_centiradians() {
    let (_, r) = run(Variant::Improved, 250.0, 100.0);
    assert!(r.max_abs_error_rad < 0.05, "{r:?}");
    assert!(r.max_abs_error_fast_rad.is_some_and(|e| e < 0.05), "{r:?}");
}

#[test]
fn the_network_file_round_trips_and_refuses_other_versions_and_shapes() {
    let (mut gait, _) = run(Variant::Improved, 5.0, 1.0);
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("gait.json");
    gait.save(&path).expect("save");
    let mut loaded = Gait::load(&path, Some(5)).expect("load");
    for _ in 0..100 {
        gait.step(0.008, None);
        loaded.step(0.008, None);
    }
    assert_eq!(gait.targets(), loaded.targets());
    let e = Gait::load(&path, Some(4)).expect_err("shape").to_string();
    assert!(e.contains("expected 4"), "{e}");
    let text = std::fs::read_to_string(&path).expect("read").replace("\"version\":1", "\"version\":2");
    std::fs::write(&path, text).expect("write");
    let e = Gait::load(&path, None).expect_err("version").to_string();
    assert!(e.contains("version 2"), "{e}");
    std::fs::write(&path, "{}").expect("write");
    assert!(Gait::load(&path, None).is_err());
}
