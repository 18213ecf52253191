//! The HOAP-2 controller: Programmable Central Pattern Generators that generate the gait, the
//! reinforcement learners of the balance task, and the client side of the robot-server.
//!
//! - [`remote`]: a controller session with a robot-server (connect, wait for calibration, arm,
//!   stream commands, watch frames);
//! - [`play`]: plays a vendor motion to a server, and reports steps, distance and falls;
//! - [`pcpg`]: Programmable Central Pattern Generators (thesis chapter 2) and the HOAP-2 gait;
//! - [`rl`]: SARSA(λ) and fitted Q-iteration (thesis chapter 3), proven on published
//!   benchmarks;
//! - [`plot`]: the SVG charts the learning commands write.

pub mod pcpg;
pub mod play;
pub mod plot;
pub mod remote;
pub mod rl;
