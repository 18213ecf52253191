//! One adaptive Hopf oscillator: the right-hand side of its equations, in both forms.
//!
//! Polar form (thesis eq. 2.5 and 2.7), state `[r, φ, ω, α, φ_Δ]`:
//! ```text
//! ṙ   = γ(μ − r²) r + ε F cos φ + (radius feedback)
//! φ̇   = ω − (ε / r) F sin φ + τ sin(R − φ_Δ − φ)
//! ω̇   = −ε F sin φ
//! α̇   = η F r cos φ
//! φ̇_Δ = λ sin(R − φ_Δ − φ)
//! ```
//! with output `G = α r cos φ`. Cartesian form (Righetti et al. 2005, thesis eq. 2.8), state
//! `[x, y, ω, α, φ_Δ, θ]`, where θ is the unwrapped phase (integrated, θ̇ = (x ẏ − y ẋ)/r²):
//! ```text
//! ẋ   = γ(μ − r²) x − ω y + ε F + τ sin(R − φ_Δ)
//! ẏ   = γ(μ − r²) y + ω x
//! ω̇   = −ε F y / r
//! α̇   = η F x
//! φ̇_Δ = λ sin(R − θ − φ_Δ)
//! ```
//! with output `G = α x`. The two are the same system when τ = 0 (thesis appendix; tested).

/// Values per oscillator in the state vector.
pub const STATE_LEN: usize = 6;

/// Index of each state value (polar names; the Cartesian form stores x, y in the first two).
pub mod idx {
    /// Radius r (polar) or x (Cartesian).
    pub const R_OR_X: usize = 0;
    /// Phase φ, unwrapped (polar) or y (Cartesian).
    pub const PHI_OR_Y: usize = 1;
    /// Frequency ω (rad/s).
    pub const OMEGA: usize = 2;
    /// Amplitude α.
    pub const ALPHA: usize = 3;
    /// Learnt phase offset φ_Δ.
    pub const PHI_DELTA: usize = 4;
    /// Unwrapped phase θ (Cartesian only).
    pub const THETA: usize = 5;
}

/// Which equations, and so which coupling.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Form {
    /// The thesis's polar form with its phase coupling `τ sin(R − φ_Δ − φ)` on φ̇.
    Polar,
    /// Righetti et al.'s Cartesian form with their coupling `τ sin(R − φ_Δ)` on ẋ.
    Cartesian,
}

/// Constants of an oscillator.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Shape {
    /// μ: the limit cycle's radius is √μ.
    pub mu: f64,
    /// γ: strength of the limit cycle's attraction.
    pub gamma: f64,
}

/// What drives one oscillator at an instant.
#[derive(Clone, Copy, Debug, Default)]
pub struct Drive {
    /// The error signal F shared by the oscillators of a PCPG.
    pub f: f64,
    /// Learning rates ε, η, λ (already cooled).
    pub epsilon: f64,
    /// η.
    pub eta: f64,
    /// λ.
    pub lambda: f64,
    /// Coupling strength τ (0 for an uncoupled oscillator).
    pub tau: f64,
    /// R: the phase the oscillator is coupled to, scaled to its frequency.
    pub r_ref: f64,
    /// Extra term on ṙ (polar) or on the radius direction (Cartesian): the radius feedback.
    pub radius_feedback: f64,
}

/// The oscillator's phase (unwrapped), in either form.
#[inline]
pub fn phase(form: Form, s: &[f64]) -> f64 {
    match form {
        Form::Polar => s[idx::PHI_OR_Y],
        Form::Cartesian => s[idx::THETA],
    }
}

/// The oscillator's radius, in either form.
#[inline]
pub fn radius(form: Form, s: &[f64]) -> f64 {
    match form {
        Form::Polar => s[idx::R_OR_X],
        Form::Cartesian => s[idx::R_OR_X].hypot(s[idx::PHI_OR_Y]),
    }
}

/// The oscillator's contribution `α r cos φ` (polar) or `α x` (Cartesian) to its PCPG's output.
#[inline]
pub fn output(form: Form, s: &[f64]) -> f64 {
    match form {
        Form::Polar => s[idx::ALPHA] * s[idx::R_OR_X] * s[idx::PHI_OR_Y].cos(),
        Form::Cartesian => s[idx::ALPHA] * s[idx::R_OR_X],
    }
}

/// Writes the time derivative of state `s` into `ds`.
#[inline]
pub fn derivative(form: Form, shape: Shape, s: &[f64], d: &Drive, ds: &mut [f64]) {
    let f = d.f;
    match form {
        Form::Polar => {
            let (r, phi) = (s[idx::R_OR_X], s[idx::PHI_OR_Y]);
            // Running free (F = 0) the phase's own sine and cosine are not needed.
            let (sin, cos) = if f == 0.0 { (0.0, 0.0) } else { phi.sin_cos() };
            let couple = (d.r_ref - s[idx::PHI_DELTA] - phi).sin();
            ds[idx::R_OR_X] = shape.gamma * (shape.mu - r * r) * r + d.epsilon * f * cos + d.radius_feedback;
            ds[idx::PHI_OR_Y] = s[idx::OMEGA] - d.epsilon / r.max(1e-9) * f * sin + d.tau * couple;
            ds[idx::OMEGA] = -d.epsilon * f * sin;
            ds[idx::ALPHA] = d.eta * f * cos * r;
            ds[idx::PHI_DELTA] = d.lambda * couple;
            ds[idx::THETA] = 0.0;
        }
        Form::Cartesian => {
            let (x, y) = (s[idx::R_OR_X], s[idx::PHI_OR_Y]);
            let r2 = (x * x + y * y).max(1e-18);
            let r = r2.sqrt();
            let omega = s[idx::OMEGA];
            let k = shape.gamma * (shape.mu - r2) + d.radius_feedback / r;
            let dx = k * x - omega * y + d.epsilon * f + d.tau * (d.r_ref - s[idx::PHI_DELTA]).sin();
            let dy = k * y + omega * x;
            ds[idx::R_OR_X] = dx;
            ds[idx::PHI_OR_Y] = dy;
            ds[idx::OMEGA] = -d.epsilon * f * y / r;
            ds[idx::ALPHA] = d.eta * f * x;
            ds[idx::PHI_DELTA] = d.lambda * (d.r_ref - s[idx::THETA] - s[idx::PHI_DELTA]).sin();
            ds[idx::THETA] = (x * dy - y * dx) / r2;
        }
    }
}

/// A state in `form` for radius `r`, phase `phi`, frequency `omega`, amplitude `alpha`.
pub fn initial(form: Form, r: f64, phi: f64, omega: f64, alpha: f64) -> [f64; STATE_LEN] {
    match form {
        Form::Polar => [r, phi, omega, alpha, 0.0, 0.0],
        Form::Cartesian => [r * phi.cos(), r * phi.sin(), omega, alpha, 0.0, phi],
    }
}
