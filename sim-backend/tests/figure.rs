//! The picture's geometry comes from the simulation: the robot's boxes stand on the ground and
//! reach the model's height, and a drawing has a cell per snapshot.

use sim_backend::figure::{Snapshot, gait_svg};
use sim_backend::{Sim, SimConfig};

#[test]
fn the_standing_robots_boxes_rest_on_the_ground_and_reach_its_height() {
    let sim = Sim::new(SimConfig::default()).expect("the shipped model builds");
    let boxes = sim.link_boxes().expect("rapier exposes its boxes");
    assert!(boxes.len() >= 20, "{} boxes", boxes.len());
    let zs: Vec<f64> = boxes
        .iter()
        .flat_map(|b| {
            let h = b.half_extents_m;
            (0..8).map(move |i| {
                let s = |bit: usize| if i & bit == 0 { -1.0 } else { 1.0 };
                (b.rotation * nalgebra::Vector3::new(s(1) * h.x, s(2) * h.y, s(4) * h.z) + b.position_m).z
            })
        })
        .collect();
    let lowest = zs.iter().copied().fold(f64::INFINITY, f64::min);
    let highest = zs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    // The soles rest on the ground (within the contact margin).
    assert!(lowest.abs() < 0.005, "lowest corner at {lowest} m");
    // Below the 0.4975 m of the standing model (the head is a sphere, not drawn; the start
    // stance is crouched), and above its shoulders.
    assert!((0.30..0.4975).contains(&highest), "highest corner at {highest} m");
    let svg = gait_svg(&[Snapshot::new(0.0, boxes.clone()), Snapshot::new(0.25, boxes.clone())], "standing");
    assert_eq!(svg.matches("<polygon").count(), 2 * 2 * boxes.len());
}
