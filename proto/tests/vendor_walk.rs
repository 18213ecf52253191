//! The vendor walk shipped in `config/hoap2/walk.csv` loads whole, and matches its NOTICE.

use proto::Joint;
use proto::motion::Motion;

#[test]
fn the_vendor_walk_loads_and_matches_its_notice() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/hoap2/walk.csv");
    let m = Motion::load(&path).expect("the vendor walk is valid");
    // NOTICE.md: 26,053 lines at 1 ms.
    assert_eq!(m.len(), 26_053);
    assert!((m.duration_s() - 26.053).abs() < 1e-9);
    // Ranges over the file (NOTICE.md, in degrees): knee 40…70, hip pitch −47…10.
    let range = |j: Joint| {
        m.poses().iter().map(|p| p[j].to_degrees()).fold((f64::MAX, f64::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)))
    };
    let (lo, hi) = range(Joint::LlegJoint4);
    assert!((lo - 40.0).abs() < 0.5 && (hi - 70.0).abs() < 1.0, "knee {lo}..{hi}");
    let (lo, hi) = range(Joint::RlegJoint3);
    assert!((lo + 47.0).abs() < 1.0 && (hi - 10.0).abs() < 1.0, "hip pitch {lo}..{hi}");
    let (lo, hi) = range(Joint::LlegJoint2);
    assert!((lo + 11.6).abs() < 0.2 && (hi - 15.4).abs() < 0.2, "left hip roll {lo}..{hi}");
}
