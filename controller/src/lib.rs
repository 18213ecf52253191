//! The HOAP-2 controller: Programmable Central Pattern Generators generate the gait and a learnt
//! policy balances it, driving the robot-server over TCP or the simulation in-process.
//!
//! - [`remote`]: a controller session with a robot-server (connect, wait for calibration, arm,
//!   stream commands, watch frames);
//! - [`play`]: plays a vendor motion to a server, and reports steps, distance and falls.
//!
//! - [`pcpg`]: Programmable Central Pattern Generators (thesis chapter 2) and the HOAP-2 gait.

pub mod pcpg;
pub mod play;
pub mod plot;
pub mod remote;
pub mod rl;
