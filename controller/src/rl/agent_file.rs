//! Learnt agents on disk: an 8-byte magic, a format version, then the agent in postcard.
//!
//! A file of another format or version is refused with an error that says which, before its
//! payload is decoded.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::features::{FeatureVec, Features};
use super::fqi::FittedQ;
use super::rbf::RbfGrid;
use super::sarsa::SarsaParams;
use super::tiles::TileCoder;

const MAGIC: &[u8; 8] = b"HOAP2RL\0";
/// The agent file format version this build reads and writes.
pub const VERSION: u32 = 1;

/// Either kind of linear features, so that one agent type covers both.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum AnyFeatures {
    /// Gaussian RBFs on a grid.
    Rbf(RbfGrid),
    /// Tile coding.
    Tiles(TileCoder),
}

impl Features for AnyFeatures {
    fn len(&self) -> usize {
        match self {
            AnyFeatures::Rbf(f) => f.len(),
            AnyFeatures::Tiles(f) => f.len(),
        }
    }
    fn max_active(&self) -> usize {
        match self {
            AnyFeatures::Rbf(f) => f.max_active(),
            AnyFeatures::Tiles(f) => f.max_active(),
        }
    }
    fn compute(&self, obs: &[f64], out: &mut FeatureVec) {
        match self {
            AnyFeatures::Rbf(f) => f.compute(obs, out),
            AnyFeatures::Tiles(f) => f.compute(obs, out),
        }
    }
}

/// A learnt agent.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Agent {
    /// A linear SARSA(λ) agent.
    Sarsa {
        /// Its features.
        features: AnyFeatures,
        /// Its constants.
        params: SarsaParams,
        /// Number of actions.
        actions: usize,
        /// Its weights.
        weights: Vec<f64>,
    },
    /// A fitted-Q-iteration agent.
    Fqi(FittedQ),
}

#[derive(Serialize, Deserialize)]
struct Payload {
    env: String,
    agent: Agent,
}

/// An agent file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum AgentFileError {
    /// Reading or writing failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// Not an agent file.
    #[error("{0}: not an agent file (wrong magic bytes)")]
    NotAnAgent(String),
    /// Another version.
    #[error("{path}: agent file version {found}, this build reads version {VERSION}")]
    Version {
        /// The file.
        path: String,
        /// Its version.
        found: u32,
    },
    /// The payload does not decode.
    #[error("{path}: corrupt agent file: {source}")]
    Corrupt {
        /// The file.
        path: String,
        /// The encoder's or decoder's error.
        source: postcard::Error,
    },
}

/// Writes `agent`, learnt on `env`, to `path`.
pub fn save(path: &Path, env: &str, agent: &Agent) -> Result<(), AgentFileError> {
    let io = |source| AgentFileError::Io { path: path.display().to_string(), source };
    let payload = postcard::to_allocvec(&Payload { env: env.to_owned(), agent: agent.clone() })
        .map_err(|source| AgentFileError::Corrupt { path: path.display().to_string(), source })?;
    let mut bytes = Vec::with_capacity(12 + payload.len());
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&VERSION.to_le_bytes());
    bytes.extend_from_slice(&payload);
    std::fs::write(path, bytes).map_err(io)
}

/// Reads an agent and the name of the environment it was learnt on.
pub fn load(path: &Path) -> Result<(String, Agent), AgentFileError> {
    let p = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| AgentFileError::Io { path: p.clone(), source })?;
    if bytes.len() < 12 || &bytes[..8] != MAGIC {
        return Err(AgentFileError::NotAnAgent(p));
    }
    let found = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
    if found != VERSION {
        return Err(AgentFileError::Version { path: p, found });
    }
    let payload: Payload =
        postcard::from_bytes(&bytes[12..]).map_err(|source| AgentFileError::Corrupt { path: p, source })?;
    Ok((payload.env, payload.agent))
}
