//! The shared vocabulary of the HOAP-2 system: everything the robot-server, the simulation and
//! the controller must agree on, and nothing else.
//!
//! - [`joint`]: the 25 joints, their canonical order and limits; [`pulse`]: the vendor's servo
//!   pulse convention.
//! - [`msg`]: the wire messages and their range rules; [`codec`]: length-prefixed postcard
//!   framing (byte layout in `docs/protocol.md`); [`client`]: an async TCP client.
//! - [`backend`]: the trait every robot backend implements, and the sensor sample it returns.
//! - [`motion`]: the vendor motion file format (walking trajectories in servo pulses).
//! - [`tilt`]: the trunk tilt estimator, and [`interp`]: the joint targets' interpolation between
//!   commands, both shared by the server's loop and the controller's in-process simulation.
//!
//! It is not for: the real-time loop, networking policy (authority, watchdog) or physics; those
//! live in `robot-server` and `sim-backend`.

pub mod backend;
pub mod client;
pub mod codec;
pub mod interp;
pub mod joint;
pub mod motion;
pub mod msg;
pub mod pulse;
pub mod tilt;

pub use joint::{JOINT_COUNT, Joint, JointAngles, JointLimits, JointMap, MAX_TORQUE_NM, MAX_VELOCITY_RAD_S};
pub use msg::{ClientMsg, PROTOCOL_VERSION, ServerMsg};
