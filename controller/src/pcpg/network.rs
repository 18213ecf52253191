//! A network of PCPGs: each PCPG is N adaptive oscillators learning one teaching signal
//! together; PCPGs are coupled through their first oscillators (thesis §2.2 and §2.3.2).
//!
//! Within a PCPG every oscillator but the first is phase-coupled to the first with strength τ,
//! through `R_i = (ω_i/ω_0) φ_0` and a learnt offset `φ_{i,Δ}`. The first oscillator of a PCPG
//! with a parent is coupled the same way to the parent's first oscillator with `τ_ext`. The whole
//! state is one vector, integrated with classical RK4 at a fixed step into buffers allocated
//! once: [`Network::step`] never allocates.

use serde::{Deserialize, Serialize};

use super::feedback::Feedback;
use super::oscillator::{self, Drive, Form, STATE_LEN, Shape, idx};

/// Learning and coupling constants (thesis §4.2 for the HOAP-2: τ = 1, ε = 4, η = 0.9, μ = 1,
/// γ = 1, λ = 0.4, τ_ext = 10).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// Polar (the thesis) or Cartesian (Righetti et al.) equations and coupling.
    pub form: Form,
    /// μ and γ.
    pub shape: Shape,
    /// ε: frequency and phase learning rate.
    pub epsilon: f64,
    /// η: amplitude learning rate.
    pub eta: f64,
    /// λ: phase-offset learning rate.
    pub lambda: f64,
    /// Cooling: every learning rate is multiplied by `cooling^(t − cooling_start_s)` once the
    /// learning time t passes `cooling_start_s` (thesis §2.3.3); 1 = none.
    pub cooling: f64,
    /// Learning time at which the cooling starts (s).
    pub cooling_start_s: f64,
    /// τ: coupling within a PCPG.
    pub tau: f64,
    /// τ_ext: coupling between PCPGs.
    pub tau_ext: f64,
}

impl Params {
    /// The thesis's HOAP-2 parameters, without cooling.
    pub const THESIS: Params = Params {
        form: Form::Polar,
        shape: Shape { mu: 1.0, gamma: 1.0 },
        epsilon: 4.0,
        eta: 0.9,
        lambda: 0.4,
        cooling: 1.0,
        cooling_start_s: 0.0,
        tau: 1.0,
        tau_ext: 10.0,
    };
}

/// How one PCPG is built.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PcpgSpec {
    /// Initial frequency of each oscillator (rad/s); their number is the PCPG's size.
    pub initial_omegas: Vec<f64>,
    /// The PCPG whose first oscillator this one's first oscillator follows.
    pub parent: Option<usize>,
    /// Constant added to the output: the teaching signal's mean (PCPGs learn zero-mean signals).
    pub offset: f64,
}

/// A network that cannot be built from its specification.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NetworkError {
    /// A PCPG has no oscillators.
    #[error("PCPG {0} has no oscillators")]
    Empty(usize),
    /// A parent index is out of range or the PCPG itself.
    #[error("PCPG {pcpg} names PCPG {parent} as its parent, which does not exist or is itself")]
    BadParent {
        /// The PCPG.
        pcpg: usize,
        /// Its parent.
        parent: usize,
    },
    /// A frequency is not a positive finite number.
    #[error("PCPG {pcpg}, oscillator {osc}: initial frequency {omega} rad/s must be positive")]
    BadOmega {
        /// The PCPG.
        pcpg: usize,
        /// The oscillator.
        osc: usize,
        /// The frequency.
        omega: f64,
    },
}

/// `phase` reduced to [0, 2π).
#[inline]
fn wrap_turn(phase: f64) -> f64 {
    phase.rem_euclid(std::f64::consts::TAU)
}

#[derive(Clone, Debug)]
struct Layout {
    first: usize,
    n: usize,
    parent: Option<usize>,
    offset: f64,
    feedback: Feedback,
}

/// A network of PCPGs and its integrator.
#[derive(Clone, Debug)]
pub struct Network {
    params: Params,
    pcpgs: Vec<Layout>,
    state: Vec<f64>,
    k: [Vec<f64>; 4],
    tmp: Vec<f64>,
    teach: [Vec<f64>; 3],
    learning: bool,
    couple_while_learning: bool,
    coupling_on: bool,
    learn_time_s: f64,
    time_s: f64,
    speed: f64,
}

impl Network {
    /// Builds a network; every oscillator starts on its limit cycle (r = √μ) at phase 0 with
    /// amplitude 0, learning, with the coupling off.
    pub fn new(params: Params, specs: &[PcpgSpec]) -> Result<Network, NetworkError> {
        let mut pcpgs = Vec::with_capacity(specs.len());
        let mut state = Vec::new();
        for (p, spec) in specs.iter().enumerate() {
            if spec.initial_omegas.is_empty() {
                return Err(NetworkError::Empty(p));
            }
            if let Some(parent) = spec.parent
                && (parent >= specs.len() || parent == p)
            {
                return Err(NetworkError::BadParent { pcpg: p, parent });
            }
            pcpgs.push(Layout {
                first: state.len() / STATE_LEN,
                n: spec.initial_omegas.len(),
                parent: spec.parent,
                offset: spec.offset,
                feedback: Feedback::None,
            });
            for (i, &omega) in spec.initial_omegas.iter().enumerate() {
                if !(omega.is_finite() && omega > 0.0) {
                    return Err(NetworkError::BadOmega { pcpg: p, osc: i, omega });
                }
                state.extend_from_slice(&oscillator::initial(params.form, params.shape.mu.sqrt(), 0.0, omega, 0.0));
            }
        }
        let len = state.len();
        Ok(Network {
            params,
            pcpgs,
            k: [vec![0.0; len], vec![0.0; len], vec![0.0; len], vec![0.0; len]],
            tmp: vec![0.0; len],
            teach: [vec![0.0; specs.len()], vec![0.0; specs.len()], vec![0.0; specs.len()]],
            state,
            learning: true,
            couple_while_learning: false,
            coupling_on: false,
            learn_time_s: 0.0,
            time_s: 0.0,
            speed: 1.0,
        })
    }

    /// The constants.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Number of PCPGs.
    pub fn len(&self) -> usize {
        self.pcpgs.len()
    }

    /// Whether the network has no PCPG.
    pub fn is_empty(&self) -> bool {
        self.pcpgs.is_empty()
    }

    /// Number of oscillators of PCPG `p`.
    pub fn oscillators(&self, p: usize) -> usize {
        self.pcpgs[p].n
    }

    /// The specification the network was built with (its current frequencies as initial ones).
    pub fn specs(&self) -> Vec<PcpgSpec> {
        self.pcpgs
            .iter()
            .map(|l| PcpgSpec {
                initial_omegas: (0..l.n).map(|i| self.osc(l.first + i)[idx::OMEGA] / self.speed).collect(),
                parent: l.parent,
                offset: l.offset,
            })
            .collect()
    }

    /// The raw state (for saving).
    pub fn state(&self) -> &[f64] {
        &self.state
    }

    /// Replaces the raw state (for loading); false if its length is wrong.
    pub fn set_state(&mut self, state: &[f64]) -> bool {
        if state.len() != self.state.len() {
            return false;
        }
        self.state.copy_from_slice(state);
        true
    }

    /// Time integrated so far (s).
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// Learning time so far (s), which drives the cooling.
    pub fn learn_time_s(&self) -> f64 {
        self.learn_time_s
    }

    /// Switches learning on or off. Off, the teaching signal is ignored and every learning rate
    /// is zero: the network runs free on what it learnt.
    pub fn set_learning(&mut self, on: bool) {
        self.learning = on;
    }

    /// Whether it learns.
    pub fn learning(&self) -> bool {
        self.learning
    }

    /// Couplings on (τ, τ_ext) or off. The thesis's scheme learns with them off.
    pub fn set_coupling(&mut self, on: bool) {
        self.coupling_on = on;
    }

    /// Keeps the coupling on during learning too, as Righetti et al.'s scheme must.
    pub fn set_couple_while_learning(&mut self, on: bool) {
        self.couple_while_learning = on;
    }

    /// Changes τ and τ_ext while running.
    pub fn set_coupling_strength(&mut self, tau: f64, tau_ext: f64) {
        self.params.tau = tau;
        self.params.tau_ext = tau_ext;
    }

    /// Sets PCPG `p`'s feedback (from the balance policy, at any time).
    pub fn set_feedback(&mut self, p: usize, feedback: Feedback) {
        self.pcpgs[p].feedback = feedback;
    }

    /// The current speed factor.
    pub fn speed(&self) -> f64 {
        self.speed
    }

    /// Scales every frequency so that the pattern runs `factor` times as fast as learnt. The
    /// phases are continuous, so the output changes speed smoothly.
    pub fn set_speed(&mut self, factor: f64) {
        if !(factor.is_finite() && factor > 0.0) {
            return;
        }
        let scale = factor / self.speed;
        for o in 0..self.state.len() / STATE_LEN {
            self.state[o * STATE_LEN + idx::OMEGA] *= scale;
        }
        self.speed = factor;
    }

    /// Records that the stored frequencies already run at `factor` (after loading a state).
    pub fn set_speed_factor_unscaled(&mut self, factor: f64) {
        if factor.is_finite() && factor > 0.0 {
            self.speed = factor;
        }
    }

    fn osc(&self, o: usize) -> &[f64] {
        &self.state[o * STATE_LEN..(o + 1) * STATE_LEN]
    }

    /// State of oscillator `i` of PCPG `p`.
    pub fn oscillator(&self, p: usize, i: usize) -> &[f64] {
        self.osc(self.pcpgs[p].first + i)
    }

    /// Frequency of oscillator `i` of PCPG `p` (rad/s).
    pub fn omega(&self, p: usize, i: usize) -> f64 {
        self.oscillator(p, i)[idx::OMEGA]
    }

    /// Amplitude α·r of oscillator `i` of PCPG `p`.
    pub fn amplitude(&self, p: usize, i: usize) -> f64 {
        let s = self.oscillator(p, i);
        s[idx::ALPHA] * oscillator::radius(self.params.form, s)
    }

    /// Unwrapped phase of oscillator `i` of PCPG `p`.
    pub fn phase(&self, p: usize, i: usize) -> f64 {
        oscillator::phase(self.params.form, self.oscillator(p, i))
    }

    /// Learnt phase offset φ_Δ of oscillator `i` of PCPG `p`.
    pub fn phase_offset(&self, p: usize, i: usize) -> f64 {
        self.oscillator(p, i)[idx::PHI_DELTA]
    }

    /// Shifts the phase of oscillator `i` of PCPG `p` by `delta` (a perturbation).
    pub fn perturb_phase(&mut self, p: usize, i: usize, delta: f64) {
        let o = self.pcpgs[p].first + i;
        let s = &mut self.state[o * STATE_LEN..(o + 1) * STATE_LEN];
        match self.params.form {
            Form::Polar => s[idx::PHI_OR_Y] += delta,
            Form::Cartesian => {
                let (sin, cos) = delta.sin_cos();
                let (x, y) = (s[idx::R_OR_X], s[idx::PHI_OR_Y]);
                s[idx::R_OR_X] = x * cos - y * sin;
                s[idx::PHI_OR_Y] = x * sin + y * cos;
                s[idx::THETA] += delta;
            }
        }
    }

    /// The constant offset of PCPG `p`'s output (its teaching signal's mean).
    pub fn pcpg_offset(&self, p: usize) -> f64 {
        self.pcpgs[p].offset
    }

    /// Output of PCPG `p` without its offset feedback: offset + Σ oscillator outputs.
    pub fn output_without_feedback(&self, p: usize) -> f64 {
        Self::output_of(&self.params, &self.pcpgs[p], &self.state) - self.pcpgs[p].feedback.output_offset()
    }

    /// Output of PCPG `p`: offset + Σ oscillator outputs + offset feedback.
    pub fn output(&self, p: usize) -> f64 {
        Self::output_of(&self.params, &self.pcpgs[p], &self.state)
    }

    fn output_of(params: &Params, l: &Layout, state: &[f64]) -> f64 {
        let sum: f64 =
            (0..l.n).map(|i| oscillator::output(params.form, &state[(l.first + i) * STATE_LEN..][..STATE_LEN])).sum();
        l.offset + sum + l.feedback.output_offset()
    }

    /// Writes every PCPG's output into `out`.
    pub fn outputs(&self, out: &mut [f64]) {
        for (o, l) in out.iter_mut().zip(&self.pcpgs) {
            *o = Self::output_of(&self.params, l, &self.state);
        }
    }

    /// Derivative of `state` into `ds`, with teaching values `teach` (one per PCPG) if learning.
    fn eval(&self, state: &[f64], teach: &[f64], ds: &mut [f64]) {
        let p = &self.params;
        let learning = self.learning;
        let cooled_s = (self.learn_time_s - p.cooling_start_s).max(0.0);
        let cool = if learning && p.cooling < 1.0 { p.cooling.powf(cooled_s) } else { 1.0 };
        let coupled = self.coupling_on && (!learning || self.couple_while_learning);
        let sqrt_mu = p.shape.mu.sqrt();
        for (pi, l) in self.pcpgs.iter().enumerate() {
            let f = if learning {
                let mut sum = 0.0;
                for i in 0..l.n {
                    sum += oscillator::output(p.form, &state[(l.first + i) * STATE_LEN..][..STATE_LEN]);
                }
                teach[pi] - l.offset - sum
            } else {
                0.0
            };
            let first = &state[l.first * STATE_LEN..][..STATE_LEN];
            // R_i uses the first oscillator's phase wrapped to one turn, as the Cartesian
            // form's arccos does: with the unwrapped phase, the frequency ratio's jitter during
            // learning would be multiplied by hundreds of radians.
            let (phi0, omega0) = (wrap_turn(oscillator::phase(p.form, first)), first[idx::OMEGA]);
            for i in 0..l.n {
                let o = l.first + i;
                let s = &state[o * STATE_LEN..][..STATE_LEN];
                let (tau, r_ref, has_ref) = if i > 0 {
                    (p.tau, s[idx::OMEGA] / omega0 * phi0, true)
                } else if let Some(parent) = l.parent {
                    let pf = &state[self.pcpgs[parent].first * STATE_LEN..][..STATE_LEN];
                    (p.tau_ext, omega0 / pf[idx::OMEGA] * wrap_turn(oscillator::phase(p.form, pf)), true)
                } else {
                    (0.0, 0.0, false)
                };
                let drive = Drive {
                    f,
                    epsilon: if learning { p.epsilon * cool } else { 0.0 },
                    eta: if learning { p.eta * cool } else { 0.0 },
                    lambda: if learning && has_ref { p.lambda * cool } else { 0.0 },
                    tau: if coupled && has_ref { tau } else { 0.0 },
                    r_ref,
                    radius_feedback: l.feedback.radius_term(oscillator::radius(p.form, s), sqrt_mu),
                };
                oscillator::derivative(p.form, p.shape, s, &drive, &mut ds[o * STATE_LEN..][..STATE_LEN]);
            }
        }
    }

    /// Advances by `dt` seconds with classical RK4. While learning, `teach(t, out)` must write
    /// each PCPG's teaching value at time `t` into `out`; it is called at t, t + dt/2 and t + dt.
    pub fn step(&mut self, dt: f64, mut teach: impl FnMut(f64, &mut [f64])) {
        let t = self.time_s;
        if self.learning {
            let [t0, t1, t2] = &mut self.teach;
            teach(t, t0);
            teach(t + 0.5 * dt, t1);
            teach(t + dt, t2);
        }
        let mut k = std::mem::take(&mut self.k);
        let mut tmp = std::mem::take(&mut self.tmp);
        let teach_vals = std::mem::take(&mut self.teach);
        self.eval(&self.state, &teach_vals[0], &mut k[0]);
        for (x, (s, d)) in tmp.iter_mut().zip(self.state.iter().zip(&k[0])) {
            *x = s + 0.5 * dt * d;
        }
        self.eval(&tmp, &teach_vals[1], &mut k[1]);
        for (x, (s, d)) in tmp.iter_mut().zip(self.state.iter().zip(&k[1])) {
            *x = s + 0.5 * dt * d;
        }
        self.eval(&tmp, &teach_vals[1], &mut k[2]);
        for (x, (s, d)) in tmp.iter_mut().zip(self.state.iter().zip(&k[2])) {
            *x = s + dt * d;
        }
        self.eval(&tmp, &teach_vals[2], &mut k[3]);
        for (i, s) in self.state.iter_mut().enumerate() {
            *s += dt / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
        }
        self.k = k;
        self.tmp = tmp;
        self.teach = teach_vals;
        self.time_s += dt;
        if self.learning {
            self.learn_time_s += dt;
        }
    }

    /// Advances by `dt` running free (no teaching signal needed).
    pub fn step_free(&mut self, dt: f64) {
        let was = self.learning;
        self.learning = false;
        self.step(dt, |_, _| {});
        self.learning = was;
    }
}
