//! Balance policies: what sets the feedback at every agent step, and the file they are kept in.
//!
//! - [`BalancePolicy::None`]: no feedback (the open-loop baseline);
//! - [`BalancePolicy::Linear`]: an absolute feedback, linear in the sensed state (the thesis's
//!   §4.3.1 regressions, and the direct-search PD);
//! - [`BalancePolicy::Sarsa`] and [`BalancePolicy::Fqi`]: the greedy policies of learnt agents.
//!
//! A policy file holds the task it was learnt on (gait speed, feedback pathway, state, action
//! set) beside the policy, so that a walker built from the file runs the policy in the plant it
//! learnt: an 8-byte magic and a version, then postcard. Another format, version or shape is
//! refused before anything runs.

use std::path::Path;

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::env::{StateKind, TaskConfig};
use super::walker::{Sensed, TICK_S, Walker};
use crate::rl::agent_file::AnyFeatures;
use crate::rl::env::Obs;
use crate::rl::features::{FeatureVec, Features};
use crate::rl::fqi::FittedQ;
use crate::rl::policy::greedy;

const MAGIC: &[u8; 8] = b"HOAP2BAL";
/// The policy file format version this build reads and writes.
pub const VERSION: u32 = 2;

/// A feedback linear in the sensed state: `F = bias + Σ coefficient · value`, absolute (the
/// feedback is set to it at every agent step) or, if `relative`, the change of the feedback at
/// every agent step (as the thesis's first regression), within the task's limit.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LinearPolicy {
    /// The value is the feedback's change, not the feedback.
    pub relative: bool,
    /// Constant term.
    pub bias: f64,
    /// Per unit of lateral tilt (1/rad).
    pub tilt: f64,
    /// Per unit of tilt rate, the tilt's change over the last agent step (s/rad).
    pub tilt_rate: f64,
    /// Per radian of the first oscillator's phase.
    pub phase: f64,
    /// Per m/s of lateral velocity.
    pub lateral_velocity: f64,
    /// Per unit of the previous feedback.
    pub previous_feedback: f64,
}

impl LinearPolicy {
    /// A relative policy's fixed point with the robot upright and still at phase `phase_rad`:
    /// the feedback at which it stops changing, `None` for an absolute policy or one that does
    /// not pull the feedback back (a previous-feedback coefficient not in (−2, 0)).
    pub fn settles_at(&self, phase_rad: f64) -> Option<f64> {
        let pull = self.previous_feedback;
        (self.relative && pull < 0.0 && pull > -2.0).then(|| -(self.bias + self.phase * phase_rad) / pull)
    }
}

/// A learnt linear SARSA agent's greedy policy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SarsaPolicy {
    /// Its features.
    pub features: AnyFeatures,
    /// Its weights, action-major.
    pub weights: Vec<f64>,
}

/// What sets the feedback.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum BalancePolicy {
    /// No feedback.
    None,
    /// An absolute linear feedback.
    Linear(LinearPolicy),
    /// A SARSA(λ) agent, greedy.
    Sarsa(SarsaPolicy),
    /// A fitted-Q-iteration agent, greedy.
    Fqi(FittedQ),
}

/// A policy with the task it belongs to.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicyFile {
    /// The task, plant and action set the policy was made for.
    pub task: TaskConfig,
    /// The policy.
    pub policy: BalancePolicy,
    /// How it was made (a command line, for the record).
    pub made_by: String,
}

/// A policy file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum PolicyFileError {
    /// Reading or writing failed.
    #[error("{path}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// Not a balance policy file.
    #[error("{0}: not a balance policy file (wrong magic bytes)")]
    NotAPolicy(String),
    /// Another version.
    #[error("{path}: balance policy file version {found}, this build reads version {VERSION}")]
    Version {
        /// The file.
        path: String,
        /// Its version.
        found: u32,
    },
    /// The payload does not decode.
    #[error("{path}: corrupt balance policy file")]
    Corrupt {
        /// The file.
        path: String,
        /// The decoder's error.
        source: postcard::Error,
    },
    /// The policy does not fit its task.
    #[error("{path}: the policy does not fit its task: {why}")]
    Shape {
        /// The file.
        path: String,
        /// What does not fit.
        why: String,
    },
}

impl PolicyFile {
    /// Writes the file.
    pub fn save(&self, path: &Path) -> Result<(), PolicyFileError> {
        let p = path.display().to_string();
        let payload =
            postcard::to_allocvec(self).map_err(|source| PolicyFileError::Corrupt { path: p.clone(), source })?;
        let mut bytes = Vec::with_capacity(12 + payload.len());
        bytes.extend_from_slice(MAGIC);
        bytes.extend_from_slice(&VERSION.to_le_bytes());
        bytes.extend_from_slice(&payload);
        std::fs::write(path, bytes).map_err(|source| PolicyFileError::Io { path: p, source })
    }

    /// Reads and checks a file.
    pub fn load(path: &Path) -> Result<PolicyFile, PolicyFileError> {
        let p = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| PolicyFileError::Io { path: p.clone(), source })?;
        if bytes.len() < 12 || &bytes[..8] != MAGIC {
            return Err(PolicyFileError::NotAPolicy(p));
        }
        let found = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
        if found != VERSION {
            return Err(PolicyFileError::Version { path: p, found });
        }
        let file: PolicyFile = postcard::from_bytes(&bytes[12..])
            .map_err(|source| PolicyFileError::Corrupt { path: p.clone(), source })?;
        file.check().map_err(|why| PolicyFileError::Shape { path: p, why })?;
        Ok(file)
    }

    /// Checks that the policy fits its task.
    pub fn check(&self) -> Result<(), String> {
        let actions = self.task.actions.len();
        let dims = self.task.state.dims();
        if actions == 0 {
            return Err("the task has no actions".into());
        }
        self.task.tilt_filter().validate().map_err(|why| format!("the task's tilt filter: {why}"))?;
        match &self.policy {
            BalancePolicy::Sarsa(s) if s.weights.len() != s.features.len() * actions => {
                Err(format!("{} weights for {} features and {actions} actions", s.weights.len(), s.features.len()))
            }
            BalancePolicy::Fqi(q) if q.actions() != actions => {
                Err(format!("the Q-function has {} actions, the task {actions}", q.actions()))
            }
            BalancePolicy::Fqi(q) if q.obs_dim() != dims => {
                Err(format!("the Q-function reads {} state values, the task gives {dims}", q.obs_dim()))
            }
            _ => Ok(()),
        }
    }
}

/// A policy running: the policy and what it must remember between agent steps.
#[derive(Clone, Debug)]
pub struct Actor {
    policy: BalancePolicy,
    actions: Vec<f64>,
    limit: f64,
    state: StateKind,
    previous_tilt: Option<f64>,
    phi: FeatureVec,
    q: Vec<f64>,
}

impl Actor {
    /// Runs `policy` with the actions and limits of `task`.
    pub fn new(policy: BalancePolicy, task: &TaskConfig) -> Actor {
        Actor {
            policy,
            actions: task.actions.clone(),
            limit: task.feedback.limit,
            state: task.state,
            previous_tilt: None,
            phi: FeatureVec::default(),
            q: vec![0.0; task.actions.len()],
        }
    }

    /// The policy.
    pub fn policy(&self) -> &BalancePolicy {
        &self.policy
    }

    /// Forgets the last episode.
    pub fn reset(&mut self) {
        self.previous_tilt = None;
    }

    /// The feedback change to apply at this agent step, given what the walker senses.
    pub fn act(&mut self, walker: &Walker, sensed: &Sensed, rng: &mut ChaCha8Rng) -> f64 {
        let obs = super::env::observation(walker, sensed, self.state);
        let step_s = TICK_S * f64::from(walker.config().ticks_per_step);
        let rate = self.previous_tilt.map_or(0.0, |p| (sensed.roll_rad - p) / step_s);
        self.previous_tilt = Some(sensed.roll_rad);
        match &self.policy {
            BalancePolicy::None => 0.0,
            BalancePolicy::Linear(l) => {
                let f = l.bias
                    + l.tilt * sensed.roll_rad
                    + l.tilt_rate * rate
                    + l.phase * walker.phase()
                    + l.lateral_velocity * sensed.lateral_velocity_m_s
                    + l.previous_feedback * walker.feedback();
                if l.relative { f } else { f.clamp(-self.limit, self.limit) - walker.feedback() }
            }
            BalancePolicy::Sarsa(_) | BalancePolicy::Fqi(_) => {
                let a = self.greedy_action(&obs, rng).unwrap_or(0);
                self.actions.get(a).copied().unwrap_or(0.0)
            }
        }
    }

    /// The greedy action index for `obs` (agents only; `None` for the others).
    pub fn greedy_action(&mut self, obs: &Obs, rng: &mut ChaCha8Rng) -> Option<usize> {
        match &self.policy {
            BalancePolicy::Sarsa(s) => {
                s.features.compute(obs.as_slice(), &mut self.phi);
                let n = s.features.len();
                for (a, q) in self.q.iter_mut().enumerate() {
                    *q = self.phi.dot(&s.weights, a * n);
                }
                Some(greedy(&self.q, rng))
            }
            BalancePolicy::Fqi(q) => Some(q.greedy(obs.as_slice(), rng)),
            BalancePolicy::None | BalancePolicy::Linear(_) => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::LinearPolicy;

    #[test]
    fn a_relative_policy_settles_where_its_change_vanishes() {
        let l =
            LinearPolicy { relative: true, bias: -0.03, phase: -0.002, previous_feedback: -0.06, ..Default::default() };
        // Iterated from 0 at phase π, F ← F + b + c·π + p·F converges to −(b + c·π)/p.
        let mut f = 0.0;
        for _ in 0..2000 {
            f += l.bias + l.phase * std::f64::consts::PI + l.previous_feedback * f;
        }
        let settles = l.settles_at(std::f64::consts::PI).expect("a stable relative policy");
        assert!((settles - f).abs() < 1e-9 && (settles + 0.6047).abs() < 1e-3, "{settles} vs {f}");
        assert_eq!(LinearPolicy { relative: false, ..l.clone() }.settles_at(0.0), None);
        assert_eq!(LinearPolicy { previous_feedback: 0.01, ..l }.settles_at(0.0), None);
    }
}
