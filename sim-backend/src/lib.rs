//! The simulated HOAP-2, for training and behind the server, in either of two physics engines
//! on the one model file `config/hoap2/hoap2.xml`.
//!
//! - [`engine`]: what an engine does ([`engine::Engine`]); [`engine::rapier`] (the default: the
//!   robot built with rapier's MJCF loader, optionally reduced, posed directly, moved back to
//!   rapier's origin as it walks to keep `f32`'s resolution) and, with the
//!   `mujoco` cargo feature, `engine::mujoco` (MuJoCo 3.17 through `mujoco-rs`).
//! - [`sim::Sim`] is one simulation over an engine: servos, sensors, the episode API (reset to a
//!   snapshot, fall detection, pushes, perturbations from [`config::SimConfig`]).
//! - [`playback`] plays a vendor motion at a speed factor; [`backend::SimBackend`] runs a `Sim`
//!   on its own thread behind [`proto::backend::Backend`] for the robot-server.
//! - [`figure`] draws the robot's collision boxes as evenly spaced snapshots (the thesis's
//!   Fig. 4.13), from the side and the front, as SVG.
//! - [`kinematics`] places the model's bodies and boxes from joint angles and the torso's pose,
//!   for a robot whose body poses nobody measures; [`scene`] makes Foxglove scenes of them, and
//!   [`recording`] writes MCAP files of frames, commands, statuses and scenes (the robot-server's
//!   format; [`recording::SimRecorder`] records a `Sim` as it runs).
//!
//! Not here: control. A program steps a `Sim` directly and as fast as it can (the `sim-walk`
//! and `sim-bench` tools here); the robot-server steps it in real time through `SimBackend`.

pub mod backend;
pub mod config;
pub mod engine;
pub mod figure;
pub mod kinematics;
pub mod playback;
pub mod recording;
pub mod scene;
pub mod sim;

pub use config::SimConfig;
pub use sim::{Fall, Sim, SimError};
