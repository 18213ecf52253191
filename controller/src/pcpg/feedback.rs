//! The three feedback pathways into a PCPG (thesis §2.3.1), set from outside at any time.

use serde::{Deserialize, Serialize};

/// Feedback applied to every oscillator of one PCPG (or to its output).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Feedback {
    /// No feedback.
    #[default]
    None,
    /// Righetti and Ijspeert's additive radius term `g·f` on ṙ. The radius integrates it, so a
    /// constant `f` keeps pushing the radius.
    AdditiveRadius {
        /// Gain g.
        gain: f64,
        /// Feedback value f.
        value: f64,
    },
    /// The thesis's radius term `g·[(1 + f)√μ − r]` on ṙ: `f = 0.3` settles the radius at 1.3 √μ.
    PercentRadius {
        /// Gain g (how fast the radius follows).
        gain: f64,
        /// Feedback value f (a fraction of √μ).
        value: f64,
    },
    /// A value added to the PCPG's output (rad), outside the oscillator equations.
    OutputOffset {
        /// The offset (rad).
        value: f64,
    },
}

impl Feedback {
    /// The term added to ṙ of an oscillator at radius `r`.
    #[inline]
    pub fn radius_term(&self, r: f64, sqrt_mu: f64) -> f64 {
        match *self {
            Feedback::AdditiveRadius { gain, value } => gain * value,
            Feedback::PercentRadius { gain, value } => gain * ((1.0 + value) * sqrt_mu - r),
            Feedback::None | Feedback::OutputOffset { .. } => 0.0,
        }
    }

    /// The value added to the PCPG's output.
    #[inline]
    pub fn output_offset(&self) -> f64 {
        match *self {
            Feedback::OutputOffset { value } => value,
            _ => 0.0,
        }
    }
}
