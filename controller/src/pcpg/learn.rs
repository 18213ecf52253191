//! Learning the vendor gait and measuring how well the network reproduces it (thesis §4.2,
//! Fig. 4.3): learn for a while with the teaching signal, then switch it off, turn the couplings
//! on, and let the network run free.
//!
//! Errors are `P_teach − G` per learnt joint. The report gives the maximum and RMS error in the
//! free-running window, the maximum over the last 50 s of learning (the thesis's 200–250 s
//! figure), and the error against the signal played 1.5 times as fast after the network's
//! frequencies are scaled by 1.5.

use serde::Serialize;

use super::gait::{Gait, LEARNT_JOINTS, TeachOptions, TeachingSignal};
use super::network::{NetworkError, Params};

/// A recipe: how the teaching signal is made and which constants learn it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Variant {
    /// As in the thesis: one raw cycle of the vendor walk, the thesis's constants, no cooling.
    Thesis,
    /// Four cycles averaged and cut to five harmonics (the smoothing the thesis did by hand),
    /// and the learning rates cooled to 1% over the last 40% of the learning time.
    Improved,
}

impl Variant {
    /// How the teaching signal is cut from the vendor walk.
    pub fn teach_options(self) -> TeachOptions {
        match self {
            Variant::Thesis => TeachOptions::RAW,
            Variant::Improved => TeachOptions { cycles: 4, harmonics: 5, ..TeachOptions::RAW },
        }
    }

    /// The network's constants for a learning time of `learn_s`.
    pub fn params(self, learn_s: f64) -> Params {
        match self {
            Variant::Thesis => Params::THESIS,
            Variant::Improved => {
                let cooled_s = (0.4 * learn_s).max(1.0);
                Params { cooling: 0.01f64.powf(1.0 / cooled_s), cooling_start_s: learn_s - cooled_s, ..Params::THESIS }
            }
        }
    }
}

/// What to learn, and for how long.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct LearnPlan {
    /// Constants of the network.
    pub params: Params,
    /// Oscillators per joint.
    pub oscillators: usize,
    /// First oscillator's initial frequency (rad/s); oscillator i starts at i times it.
    pub omega0: f64,
    /// Learning time (s).
    pub learn_s: f64,
    /// Free-running time after learning (s).
    pub free_s: f64,
    /// Integration step while learning (s).
    pub learn_dt_s: f64,
    /// Integration step while running free (s); 0.008 is the controller's.
    pub free_dt_s: f64,
    /// Free-running time at 1.5 times the speed, after the free run (s); 0 skips it.
    pub fast_s: f64,
    /// Interval of the recorded traces (s).
    pub trace_dt_s: f64,
}

/// Error of one joint.
#[derive(Clone, Debug, Serialize)]
pub struct JointError {
    /// Joint name.
    pub joint: &'static str,
    /// Max |P_teach − G| while running free (rad).
    pub max_abs_error_rad: f64,
    /// RMS while running free (rad).
    pub rms_error_rad: f64,
    /// Max |error| while running free against the raw vendor cycle, if given (rad).
    pub max_abs_error_vs_raw_rad: Option<f64>,
}

/// The outcome of a learning run.
#[derive(Clone, Debug, Serialize)]
pub struct LearnReport {
    /// Max |error| over all joints while running free (rad).
    pub max_abs_error_rad: f64,
    /// RMS over all joints while running free (rad).
    pub rms_error_rad: f64,
    /// Free-running time (s).
    pub free_run_s: f64,
    /// Max |error| over the last 50 s of learning (rad).
    pub max_abs_error_late_learning_rad: f64,
    /// Max |error| while running free against the raw vendor cycle, if given (rad).
    pub max_abs_error_vs_raw_rad: Option<f64>,
    /// The best any network of `oscillators` oscillators per joint can do against the raw
    /// cycle: its content beyond that many harmonics (max over the learnt joints, rad), if the
    /// raw cycle was given.
    pub raw_cycle_floor_rad: Option<f64>,
    /// Max |error| against the 1.5× signal after scaling the frequencies (rad), if measured.
    pub max_abs_error_fast_rad: Option<f64>,
    /// RMS against the 1.5× signal (rad), if measured.
    pub rms_error_fast_rad: Option<f64>,
    /// Per joint, while running free.
    pub joints: Vec<JointError>,
    /// Learning time simulated (s).
    pub learn_s: f64,
    /// Wall-clock time of the whole run (s).
    pub wall_s: f64,
    /// Oscillators per joint.
    pub oscillators: usize,
}

/// Time series recorded during the run, for the plots.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Traces {
    /// Sample times (s).
    pub t_s: Vec<f64>,
    /// Error per learnt joint at each sample (rad).
    pub error_rad: Vec<Vec<f64>>,
    /// Phase offsets φ_Δ of the oscillators of the left hip pitch PCPG, at each sample (rad).
    pub phase_offsets_rad: Vec<Vec<f64>>,
}

/// Learns `teach` with `plan`; `progress(done_s, total_s)` is called now and then. If `raw` is
/// given, the free run is also measured against it (the unsmoothed vendor cycle; for the
/// thesis recipe it is the teaching signal itself).
pub fn learn(
    teach: &TeachingSignal,
    raw: Option<&TeachingSignal>,
    plan: &LearnPlan,
    mut progress: impl FnMut(f64, f64),
) -> Result<(Gait, LearnReport, Traces), NetworkError> {
    let wall = std::time::Instant::now();
    let mut gait = Gait::new(plan.params, teach, plan.oscillators, plan.omega0)?;
    let total = plan.learn_s + plan.free_s + plan.fast_s;
    let mut traces = Traces { error_rad: vec![Vec::new(); LEARNT_JOINTS.len()], ..Traces::default() };
    let mut next_trace = 0.0;
    let record = |gait: &Gait, t: f64, expected: &proto::JointAngles, traces: &mut Traces| {
        let out = gait.targets();
        traces.t_s.push(t);
        for (k, j) in LEARNT_JOINTS.iter().enumerate() {
            traces.error_rad[k].push(expected[*j] - out[*j]);
        }
        traces
            .phase_offsets_rad
            .push((1..gait.network.oscillators(0)).map(|i| gait.network.phase_offset(0, i)).collect());
    };

    // Learning.
    let steps = (plan.learn_s / plan.learn_dt_s).round() as u64;
    let late_from = plan.learn_s - 50.0_f64.min(plan.learn_s);
    let mut late_max = 0.0f64;
    for k in 0..steps {
        gait.step(plan.learn_dt_s, Some(teach));
        let t = gait.network.time_s();
        if t >= late_from || t >= next_trace {
            let expected = teach.sample(t);
            let out = gait.targets();
            if t >= late_from {
                for j in LEARNT_JOINTS {
                    late_max = late_max.max((expected[j] - out[j]).abs());
                }
            }
            if t >= next_trace {
                record(&gait, t, &expected, &mut traces);
                next_trace += plan.trace_dt_s;
            }
        }
        if k % 10_000 == 0 {
            progress(t, total);
        }
    }

    // Running free, couplings on.
    gait.network.set_learning(false);
    gait.network.set_coupling(true);
    let (mut sum_sq, mut max, mut n) = (vec![0.0; LEARNT_JOINTS.len()], vec![0.0f64; LEARNT_JOINTS.len()], 0u64);
    let steps = (plan.free_s / plan.free_dt_s).round() as u64;
    let mut raw_max = vec![0.0f64; LEARNT_JOINTS.len()];
    for k in 0..steps {
        gait.step(plan.free_dt_s, None);
        let t = gait.network.time_s();
        let expected = teach.sample(t);
        let out = gait.targets();
        for (i, j) in LEARNT_JOINTS.iter().enumerate() {
            let e = expected[*j] - out[*j];
            sum_sq[i] += e * e;
            max[i] = max[i].max(e.abs());
        }
        if let Some(r) = raw {
            let reference = r.sample(t);
            for (i, j) in LEARNT_JOINTS.iter().enumerate() {
                raw_max[i] = raw_max[i].max((reference[*j] - out[*j]).abs());
            }
        }
        n += 1;
        if t >= next_trace {
            record(&gait, t, &expected, &mut traces);
            next_trace += plan.trace_dt_s;
        }
        if k % 1000 == 0 {
            progress(t, total);
        }
    }
    let joints: Vec<JointError> = LEARNT_JOINTS
        .iter()
        .enumerate()
        .map(|(i, j)| JointError {
            joint: j.name(),
            max_abs_error_rad: max[i],
            rms_error_rad: (sum_sq[i] / n.max(1) as f64).sqrt(),
            max_abs_error_vs_raw_rad: raw.map(|_| raw_max[i]),
        })
        .collect();

    // The same network 1.5 times as fast, against the signal played 1.5 times as fast.
    let (mut fast_max, mut fast_rms) = (None, None);
    if plan.fast_s > 0.0 {
        let t_switch = gait.network.time_s();
        gait.network.set_speed(1.5);
        let (mut sq, mut mx, mut m) = (0.0, 0.0f64, 0u64);
        let steps = (plan.fast_s / plan.free_dt_s).round() as u64;
        for _ in 0..steps {
            gait.step(plan.free_dt_s, None);
            let t = gait.network.time_s();
            let expected = teach.sample(t_switch + 1.5 * (t - t_switch));
            let out = gait.targets();
            for j in LEARNT_JOINTS {
                let e = expected[j] - out[j];
                sq += e * e;
                mx = mx.max(e.abs());
                m += 1;
            }
        }
        gait.network.set_speed(1.0);
        fast_max = Some(mx);
        fast_rms = Some((sq / m.max(1) as f64).sqrt());
    }
    progress(total, total);
    let all_sq: f64 = sum_sq.iter().sum();
    let report = LearnReport {
        max_abs_error_rad: max.iter().copied().fold(0.0, f64::max),
        rms_error_rad: (all_sq / (n.max(1) * LEARNT_JOINTS.len() as u64) as f64).sqrt(),
        free_run_s: plan.free_s,
        max_abs_error_late_learning_rad: late_max,
        max_abs_error_vs_raw_rad: raw.map(|_| raw_max.iter().copied().fold(0.0, f64::max)),
        raw_cycle_floor_rad: raw.map(|r| r.truncation_error(plan.oscillators).1),
        max_abs_error_fast_rad: fast_max,
        rms_error_fast_rad: fast_rms,
        joints,
        learn_s: plan.learn_s,
        wall_s: wall.elapsed().as_secs_f64(),
        oscillators: plan.oscillators,
    };
    Ok((gait, report, traces))
}
