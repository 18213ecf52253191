//! The backends the server can drive, chosen by the configuration.
//!
//! All implement [`proto::backend::Backend`]. The mock lives here because it is the server's own
//! test double; the simulation comes from the `sim-backend` crate (`[sim]` in the configuration). The real HOAP-2's USB link is
//! not written yet (see `docs/decisions.md`).

pub mod mock;

use proto::JointAngles;
use proto::backend::Backend;

use crate::config::{BackendChoice, Config};

/// A backend that could not be made.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    /// The simulation did not build.
    #[error("cannot build the simulated HOAP-2: {0}")]
    Sim(#[from] sim_backend::SimError),
}

/// The backend `config` selects.
pub fn build(config: &Config) -> Result<Box<dyn Backend>, BuildError> {
    match config.backend.kind {
        BackendChoice::Mock => Ok(Box::new(mock::MockBackend::new(&config.mock, JointAngles::splat(0.0)))),
        BackendChoice::Sim => Ok(Box::new(sim_backend::backend::SimBackend::new(config.sim.clone())?)),
    }
}
