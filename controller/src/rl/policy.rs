//! Exploration policies over action values: ε-greedy and softmax (Gibbs), with decay schedules.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// How actions are chosen while learning.
// Externally tagged: agent files are postcard, which cannot decode internally tagged enums.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Exploration {
    /// A random action with probability ε, else the greedy one. ε decays by `decay` per
    /// episode down to `min`.
    EpsilonGreedy {
        /// Initial ε.
        epsilon: f64,
        /// Factor per episode.
        decay: f64,
        /// Floor.
        min: f64,
    },
    /// Actions drawn with probability ∝ exp(Q/τ); τ decays by `decay` per episode to `min`.
    Softmax {
        /// Initial temperature.
        temperature: f64,
        /// Factor per episode.
        decay: f64,
        /// Floor.
        min: f64,
    },
}

impl Exploration {
    /// The exploration parameter (ε or τ) in episode `episode`.
    pub fn level(&self, episode: usize) -> f64 {
        let (start, decay, min) = match *self {
            Exploration::EpsilonGreedy { epsilon, decay, min } => (epsilon, decay, min),
            Exploration::Softmax { temperature, decay, min } => (temperature, decay, min),
        };
        (start * decay.powi(episode.min(i32::MAX as usize) as i32)).max(min)
    }

    /// Chooses an action from the action values `q` in episode `episode`.
    pub fn choose(&self, q: &[f64], episode: usize, rng: &mut ChaCha8Rng) -> usize {
        let level = self.level(episode);
        match self {
            Exploration::EpsilonGreedy { .. } => {
                if level > 0.0 && rng.random::<f64>() < level {
                    rng.random_range(0..q.len())
                } else {
                    greedy(q, rng)
                }
            }
            Exploration::Softmax { .. } => {
                if level <= 0.0 {
                    return greedy(q, rng);
                }
                let max = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let total: f64 = q.iter().map(|v| ((v - max) / level).exp()).sum();
                let mut u = rng.random::<f64>() * total;
                for (a, v) in q.iter().enumerate() {
                    u -= ((v - max) / level).exp();
                    if u <= 0.0 {
                        return a;
                    }
                }
                q.len() - 1
            }
        }
    }
}

/// The action of highest value; ties broken at random.
pub fn greedy(q: &[f64], rng: &mut ChaCha8Rng) -> usize {
    let max = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let ties = q.iter().filter(|v| **v == max).count();
    if ties <= 1 {
        return q.iter().position(|v| *v == max).unwrap_or(0);
    }
    let mut k = rng.random_range(0..ties);
    for (a, v) in q.iter().enumerate() {
        if *v == max {
            if k == 0 {
                return a;
            }
            k -= 1;
        }
    }
    0
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn schedules_decay_to_their_floor_and_choices_follow_them() {
        let e = Exploration::EpsilonGreedy { epsilon: 0.5, decay: 0.5, min: 0.1 };
        assert_eq!(e.level(0), 0.5);
        assert_eq!(e.level(10), 0.1);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let greedy_share = (0..10_000).filter(|_| e.choose(&[0.0, 1.0, 0.0], 100, &mut rng) == 1).count();
        // ε = 0.1: greedy 90% plus a third of the random 10%.
        assert!((9200..9500).contains(&greedy_share), "{greedy_share}");
        let s = Exploration::Softmax { temperature: 1.0, decay: 1.0, min: 0.0 };
        let ones = (0..20_000).filter(|_| s.choose(&[0.0, 1.0_f64.ln() + 1.0], 0, &mut rng) == 1).count();
        // P(1) = e / (1 + e) = 0.731.
        assert!((14_300..14_950).contains(&ones), "{ones}");
    }
}
