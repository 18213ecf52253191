//! The HOAP-2 controller: Programmable Central Pattern Generators generate the gait and a learnt
//! policy balances it, driving the robot-server over TCP or the simulation in-process.
//!
//! Not built yet: the PCPG and reinforcement-learning libraries and the `controller` command
//! arrive with their issues. This crate exports nothing until then.
