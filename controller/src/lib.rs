//! The HOAP-2 controller: Programmable Central Pattern Generators generate the gait and a learnt
//! policy balances it, driving a robot-server over TCP or the simulation in-process.
//!
//! - [`remote`]: a controller session with a robot-server (connect, wait for calibration, arm,
//!   stream commands, watch frames);
//! - [`play`]: plays a vendor motion to a server, and reports steps, distance and falls;
//! - [`walk`]: the balanced walk over TCP: the walker and its policy against a server, in real
//!   time;
//! - [`balance`]: the walker, the balance task in-process, its training and evaluation;
//! - [`pcpg`]: Programmable Central Pattern Generators (thesis chapter 2) and the HOAP-2 gait;
//! - [`rl`]: SARSA(λ) and fitted Q-iteration (thesis chapter 3), proven on published
//!   benchmarks;
//! - [`plot`]: the SVG charts the learning commands write.

pub mod balance;
pub mod pcpg;
pub mod play;
pub mod plot;
pub mod remote;
pub mod rl;
pub mod walk;
