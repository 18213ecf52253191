//! The HOAP-2 controller: Programmable Central Pattern Generators generate the gait and a learnt
//! policy balances it, driving the robot-server over TCP or the simulation in-process.
//!
//! - [`remote`]: a controller session with a robot-server (connect, wait for calibration, arm,
//!   stream commands, watch frames);
//! - [`play`]: plays a vendor motion to a server, and reports steps, distance and falls.
//!
//! The PCPG and reinforcement-learning libraries arrive with their issues.

pub mod play;
pub mod remote;
