//! The backends the server can drive, chosen by the configuration.
//!
//! All implement [`proto::backend::Backend`]. The mock lives here because it is the server's own
//! test double; the simulation comes from the `sim-backend` crate (`[sim]` in the
//! configuration) and steps its physics on its own thread at `rt.backend_priority`. The real
//! HOAP-2's USB link is not written (see `docs/decisions.md`).

pub mod mock;

use proto::JointAngles;
use proto::backend::Backend;

use crate::config::{BackendChoice, Config};

/// A backend that could not be made.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    /// The simulation did not build.
    #[error("cannot build the simulated HOAP-2")]
    Sim(#[from] sim_backend::SimError),
}

/// The backend `config` selects.
pub fn build(config: &Config) -> Result<Box<dyn Backend>, BuildError> {
    match config.backend.kind {
        BackendChoice::Mock => Ok(Box::new(mock::MockBackend::new(&config.mock, JointAngles::splat(0.0)))),
        BackendChoice::Sim => {
            let sim = sim_backend::Sim::new(config.sim.clone())?;
            let backend = sim_backend::backend::SimBackend::spawn(sim, config.rt.backend_priority)?;
            if let Some(r) = backend.refusal() {
                tracing::warn!("{r}");
            }
            Ok(Box::new(backend))
        }
    }
}
