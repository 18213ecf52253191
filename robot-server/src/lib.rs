//! The HOAP-2 robot server: the thesis's kernel module and TCP server (§4.1.1) as one daemon.
//!
//! A 1 ms real-time loop ([`rt`]) reads the robot's sensors from a [`backend`], integrates the
//! gyro into a tilt estimate, interpolates the controller's latest command towards its targets
//! within the joint and speed limits, writes them, and publishes a sensor frame. A TCP relay
//! ([`relay`]) on tokio, outside the real-time thread, hands the controller's commands to the
//! loop and the loop's frames to every client, through the lock-free queues in [`rt::link`].
//!
//! With `[record]` (or `--record FILE`), [`record`] writes the frames, commands, statuses and
//! the robot in 3D to MCAP files from a thread of its own; with `[foxglove]` (or `--foxglove
//! ADDR`), [`live`] serves the same channels to Foxglove over WebSocket.
//!
//! Start one with [`Server::start`]; the `robot-server` binary adds the command line, logging,
//! systemd readiness and the benchmarks in [`bench`]. The wire protocol is in the `proto` crate.
//!
//! Not here: physics (the `sim-backend` crate) and control (the `controller` crate).

pub mod backend;
pub mod bench;
pub mod config;
pub mod live;
pub mod record;
pub mod relay;
pub mod rt;
pub mod server;
pub mod systemd;

pub use config::Config;
pub use server::{Server, StartError};
