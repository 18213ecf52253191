//! PCPG checks against known answers: frequency learning, Fourier recovery, the polar and
//! Cartesian forms' equivalence, the couplings' recovery from a phase perturbation, feedback,
//! speed change, and the network file.

use controller::pcpg::oscillator::Shape;
use controller::pcpg::{Feedback, Form, Network, Params, PcpgSpec};

const DT: f64 = 0.001;

fn params(form: Form, epsilon: f64, eta: f64) -> Params {
    Params {
        form,
        shape: Shape { mu: 1.0, gamma: 1.0 },
        epsilon,
        eta,
        lambda: 0.4,
        cooling: 1.0,
        cooling_start_s: 0.0,
        tau: 1.0,
        tau_ext: 0.0,
    }
}

fn single(omegas: &[f64], p: Params) -> Network {
    Network::new(p, &[PcpgSpec { initial_omegas: omegas.to_vec(), parent: None, offset: 0.0 }]).expect("valid")
}

/// Time for one oscillator (η = 0, so F is the input itself: thesis eq. 2.4) driven by
/// cos(30 t) to bring ω from 40 to within 1% of 30, and ω at the end of `max_s`.
fn learn_30(epsilon: f64, max_s: f64) -> (Option<f64>, Network) {
    let mut net = single(&[40.0], params(Form::Polar, epsilon, 0.0));
    let mut reached = None;
    while net.time_s() < max_s {
        net.step(DT, |t, out| out[0] = (30.0 * t).cos());
        if reached.is_none() && (net.omega(0, 0) - 30.0).abs() < 0.3 {
            reached = Some(net.time_s());
        }
    }
    (reached, net)
}

#[test]
fn one_oscillator_learns_the_frequency_faster_with_larger_epsilon_and_keeps_it() {
    let (fast, mut net) = learn_30(2.0, 150.0);
    let (slow, _) = learn_30(1.0, 150.0);
    let fast = fast.expect("ε = 2 reaches 1% of 30 rad/s within 150 s");
    eprintln!("ω from 40 to within 1% of 30 rad/s: ε = 2 in {fast:.1} s, ε = 1 in {slow:?} s");
    assert!(slow.is_none_or(|s| s > fast), "ε = 1 is slower: {slow:?} vs {fast}");
    assert!((net.omega(0, 0) - 30.0).abs() < 0.3, "ω = {}", net.omega(0, 0));
    // Input removed: ω stays.
    let learnt = net.omega(0, 0);
    net.set_learning(false);
    for _ in 0..100_000 {
        net.step_free(DT);
    }
    assert_eq!(net.omega(0, 0), learnt);
}

fn four_components(t: f64) -> f64 {
    0.8 * (15.0 * t).sin() + (30.0 * t).cos() - 1.4 * (45.0 * t).sin() - 0.5 * (60.0 * t).cos()
}

#[test]
fn a_four_oscillator_pcpg_recovers_the_fourier_components_and_runs_free() {
    // Initial frequencies 20%, 10%, 7% and 5% below the components.
    let mut net = single(&[12.0, 27.0, 42.0, 57.0], params(Form::Polar, 0.9, 0.5));
    while net.time_s() < 600.0 {
        net.step(DT, |t, out| out[0] = four_components(t));
    }
    for (i, (w, a)) in [(15.0, 0.8), (30.0, 1.0), (45.0, 1.4), (60.0, 0.5)].iter().enumerate() {
        assert!((net.omega(0, i) - w).abs() < 0.02 * w, "ω_{i} = {}", net.omega(0, i));
        assert!((net.amplitude(0, i) - a).abs() < 0.1 * a, "amplitude_{i} = {}", net.amplitude(0, i));
    }
    // Input off, coupling on: within 0.01 of the signal (peak 3.4) for 100 s.
    net.set_learning(false);
    net.set_coupling(true);
    let mut worst = 0.0f64;
    while net.time_s() < 700.0 {
        net.step_free(DT);
        worst = worst.max((net.output(0) - four_components(net.time_s())).abs());
    }
    assert!(worst < 0.01, "free-running error {worst}");
}

/// Largest output difference between the two forms over `seconds` of learning at step `dt`.
fn form_difference(dt: f64, seconds: f64) -> f64 {
    let mut polar = single(&[12.0, 27.0, 42.0, 57.0], params(Form::Polar, 0.9, 0.5));
    let mut cart = single(&[12.0, 27.0, 42.0, 57.0], params(Form::Cartesian, 0.9, 0.5));
    let mut worst = 0.0f64;
    while polar.time_s() < seconds {
        polar.step(dt, |t, out| out[0] = four_components(t));
        cart.step(dt, |t, out| out[0] = four_components(t));
        worst = worst.max((polar.output(0) - cart.output(0)).abs());
    }
    worst
}

#[test]
fn polar_and_cartesian_forms_agree() {
    // The same system in two coordinates (thesis appendix): they differ only by the
    // integrator's truncation error, which RK4 shrinks 16-fold when the step halves.
    let coarse = form_difference(0.001, 10.0);
    let fine = form_difference(0.0005, 10.0);
    assert!(coarse < 1e-4, "{coarse}");
    assert!(fine < coarse / 8.0, "{fine} vs {coarse}: not a truncation error");
}

/// Learns the four-component signal with `form`, perturbs every oscillator's phase but the
/// first, and returns the time until the output stays within 0.1 of the signal for 2 s.
fn recovery_time(form: Form) -> f64 {
    let mut p = params(form, 0.9, 0.5);
    p.tau = 1.0;
    let mut net = single(&[12.0, 27.0, 42.0, 57.0], p);
    // Righetti et al.'s coupling must be on while learning; the thesis's learns without it.
    net.set_coupling(true);
    net.set_couple_while_learning(form == Form::Cartesian);
    while net.time_s() < 600.0 {
        net.step(DT, |t, out| out[0] = four_components(t));
    }
    net.set_learning(false);
    for (i, d) in [(1, 2.0), (2, -1.5), (3, 2.5)] {
        net.perturb_phase(0, i, d);
    }
    let start = net.time_s();
    let mut calm_since = None;
    while net.time_s() < start + 200.0 {
        net.step_free(DT);
        let ok = (net.output(0) - four_components(net.time_s())).abs() < 0.1;
        match (ok, calm_since) {
            (true, None) => calm_since = Some(net.time_s()),
            (false, _) => calm_since = None,
            (true, Some(s)) if net.time_s() - s > 2.0 => return s - start,
            _ => {}
        }
    }
    f64::INFINITY
}

#[test]
fn the_new_coupling_recovers_from_a_phase_perturbation_faster_than_the_original() {
    let new = recovery_time(Form::Polar);
    let original = recovery_time(Form::Cartesian);
    eprintln!(
        "recovery after a phase perturbation: new coupling {new:.2} s, original {original:.2} s, ratio {:.1}",
        original / new
    );
    assert!(new.is_finite(), "the new coupling recovers");
    assert!(original > 2.0 * new, "new {new} s vs original {original} s");
}

#[test]
fn feedback_pathways_change_radius_or_output_as_specified() {
    let mut net = single(&[10.0], params(Form::Polar, 0.0, 0.0));
    net.set_learning(false);
    net.set_feedback(0, Feedback::PercentRadius { gain: 1.0, value: 0.3 });
    for _ in 0..20_000 {
        net.step_free(DT);
    }
    // γ(μ − r²)r + g((1 + f)√μ − r) = 0 at r = 1.3 is perturbed by the limit cycle term; the
    // equilibrium solves (1 − r²) r + (1.3 − r) = 0.
    let r = net.oscillator(0, 0)[0];
    assert!(((1.0 - r * r) * r + (1.3 - r)).abs() < 1e-9, "r = {r}");
    assert!(r > 1.0);
    net.set_feedback(0, Feedback::OutputOffset { value: 0.2 });
    let before = net.output(0);
    net.set_feedback(0, Feedback::None);
    assert!((before - net.output(0) - 0.2).abs() < 1e-12);
}

#[test]
fn speed_changes_scale_the_frequency_without_a_jump() {
    let mut net = single(&[12.0, 27.0, 42.0, 57.0], params(Form::Polar, 0.9, 0.5));
    while net.time_s() < 600.0 {
        net.step(DT, |t, out| out[0] = four_components(t));
    }
    net.set_learning(false);
    net.set_coupling(true);
    let before = net.output(0);
    net.set_speed(1.5);
    assert_eq!(net.output(0), before, "the output does not jump");
    for i in 0..4 {
        assert!((net.omega(0, i) - [15.0, 30.0, 45.0, 60.0][i] * 1.5).abs() < 0.03 * 1.5 * 15.0);
    }
    // Running 1.5 times as fast, the output follows the signal compressed in time.
    let t0 = net.time_s();
    let mut worst = 0.0f64;
    while net.time_s() < t0 + 20.0 {
        net.step_free(DT);
        worst = worst.max((net.output(0) - four_components(t0 + 1.5 * (net.time_s() - t0))).abs());
    }
    assert!(worst < 0.02, "{worst}");
}
