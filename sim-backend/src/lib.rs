//! The simulated HOAP-2: a rapier3d model of the robot, for training and behind the server.
//!
//! - [`model`] builds the robot from `config/hoap2/hoap2.xml` with rapier's MJCF loader;
//!   [`reduce`] makes the reduced training model; [`pose`] places it.
//! - [`sim::Sim`] is one simulation: servos, sensors, the episode API (reset to a snapshot, fall
//!   detection, pushes, perturbations from [`config::SimConfig`]).
//! - [`playback`] plays a vendor motion at a speed factor; [`backend::SimBackend`] runs a `Sim`
//!   on its own thread behind [`proto::backend::Backend`] for the robot-server.
//!
//! Not here: control. A program steps a `Sim` directly and as fast as it can (the `sim-walk`
//! and `sim-bench` tools here); the robot-server steps it in real time through `SimBackend`.

pub mod backend;
pub mod config;
pub mod engine;
pub mod playback;
pub mod sim;

pub use config::SimConfig;
pub use sim::{Fall, Sim, SimError};
