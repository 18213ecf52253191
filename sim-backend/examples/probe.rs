use rapier3d::prelude::*;
use rapier3d_mjcf::*;
fn main() {
    let (robot, _model) = MjcfRobot::from_file("config/hoap2/hoap2.xml", MjcfLoaderOptions::default()).unwrap();
    println!("bodies {}", robot.bodies.len());
    for (i, b) in robot.bodies.iter().enumerate() {
        println!("{i} {:?} inter={} mass={} colliders={} pos={:?}", b.name, b.is_intermediate, b.mass, b.colliders.len(), b.body.translation());
    }
    for j in &robot.joints {
        println!("joint {:?} {}->{} locked={:?} limits={:?}", j.name, j.link1, j.link2, j.joint.locked_axes, j.joint.limits(JointAxis::AngX));
    }
}
