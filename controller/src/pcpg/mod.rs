//! Programmable Central Pattern Generators (thesis chapter 2): adaptive Hopf oscillators that
//! learn a periodic signal, combined into PCPGs and a network for the HOAP-2's legs.
//!
//! - [`oscillator`]: one oscillator's equations, polar (the thesis) and Cartesian (Righetti et al.);
//! - [`network`]: PCPGs of N oscillators, their couplings, RK4 integration, speed scaling;
//! - [`feedback`]: the three feedback pathways;
//! - [`gait`]: the HOAP-2 network, its teaching signals from the vendor walk, and its file.

pub mod feedback;
pub mod gait;
pub mod learn;
pub mod network;
pub mod oscillator;
pub mod plots;

pub use feedback::Feedback;
pub use network::{Network, NetworkError, Params, PcpgSpec};
pub use oscillator::Form;
