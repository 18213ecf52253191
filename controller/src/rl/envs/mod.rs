//! Benchmark environments with published definitions, implemented from those definitions in f64.

pub mod acrobot;
pub mod car_on_hill;
pub mod cartpole;
pub mod mountain_car;

pub use acrobot::Acrobot;
pub use car_on_hill::CarOnTheHill;
pub use cartpole::CartPole;
pub use mountain_car::MountainCar;

use crate::rl::env::Environment;

/// The benchmark environments by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum EnvName {
    /// Gymnasium MountainCar-v0.
    Mountaincar,
    /// Gymnasium CartPole-v1.
    Cartpole,
    /// Gymnasium Acrobot-v1.
    Acrobot,
    /// Ernst et al.'s car-on-the-hill.
    CarOnTheHill,
}

impl EnvName {
    /// A fresh environment.
    pub fn make(self) -> Box<dyn Environment + Send> {
        match self {
            EnvName::Mountaincar => Box::new(MountainCar::default()),
            EnvName::Cartpole => Box::new(CartPole::default()),
            EnvName::Acrobot => Box::new(Acrobot::default()),
            EnvName::CarOnTheHill => Box::new(CarOnTheHill::default()),
        }
    }
}
