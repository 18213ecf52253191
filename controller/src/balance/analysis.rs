//! The thesis's analysis of a learnt policy (§4.3, §4.3.1): an evaluation episode traced, the
//! charts of Figs 4.8–4.11, and the two linear regressions of the policy.
//!
//! - Regression 1: the feedback change chosen at each agent step on [tilt, previous feedback,
//!   phase, lateral velocity] (a relative policy, as the learnt one is);
//! - Regression 2: the feedback itself (the cumulative sum of the changes) on [tilt, phase,
//!   lateral velocity] (an absolute policy).
//!
//! Each comes with its coefficients divided by the regressors' standard deviations, as the thesis
//! reports them (its [−21.79, −0.95, −0.0021, −1.38] and [−173.82, −0.0035, −1.74]).

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::env::{StateKind, TraceRow};
use super::policy::LinearPolicy;
use crate::plot::{Chart, Series};

/// One fitted linear model.
#[derive(Clone, Debug, Serialize)]
pub struct Regression {
    /// Names of the regressors, in order.
    pub regressors: Vec<&'static str>,
    /// Intercept.
    pub intercept: f64,
    /// Coefficients.
    pub coefficients: Vec<f64>,
    /// Standard deviation of each regressor over the episode.
    pub regressor_sd: Vec<f64>,
    /// Coefficients divided by those standard deviations (the thesis's figures).
    pub coefficients_over_sd: Vec<f64>,
    /// Mean squared error on the episode.
    pub mse: f64,
}

/// Least squares of `y` on the columns of `x` with an intercept; `None` if singular.
fn least_squares(names: Vec<&'static str>, x: &[Vec<f64>], y: &[f64]) -> Option<Regression> {
    let n = y.len();
    let k = x.len();
    if n <= k + 1 {
        return None;
    }
    let a = DMatrix::from_fn(n, k + 1, |i, j| if j == 0 { 1.0 } else { x[j - 1][i] });
    let b = DVector::from_column_slice(y);
    let beta = a.clone().svd(true, true).solve(&b, 1e-12).ok()?;
    let residual = &a * &beta - &b;
    let sd: Vec<f64> = x
        .iter()
        .map(|col| {
            let m = col.iter().sum::<f64>() / n as f64;
            (col.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1) as f64).sqrt()
        })
        .collect();
    let coefficients: Vec<f64> = beta.iter().skip(1).copied().collect();
    Some(Regression {
        regressors: names,
        intercept: beta[0],
        coefficients_over_sd: coefficients.iter().zip(&sd).map(|(c, s)| if *s > 0.0 { c / s } else { 0.0 }).collect(),
        coefficients,
        regressor_sd: sd,
        mse: residual.norm_squared() / n as f64,
    })
}

/// Which lateral velocity the regressions read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum VelocitySource {
    /// The simulator's truth (world y): the fitted policies cannot run on the robot.
    Truth,
    /// The robot's own estimate ([`super::velocity`]): the fitted policies can.
    Estimated,
}

impl VelocitySource {
    /// The state a policy fitted on this velocity reads.
    pub fn state(self) -> StateKind {
        match self {
            VelocitySource::Truth => StateKind::Four,
            VelocitySource::Estimated => StateKind::FourEstimated,
        }
    }

    fn of(self, row: &TraceRow) -> f64 {
        match self {
            VelocitySource::Truth => row.lateral_velocity_m_s,
            VelocitySource::Estimated => row.estimated_lateral_velocity_m_s,
        }
    }
}

/// Both regressions over traced episodes, on the lateral velocity of `velocity`: (relative,
/// absolute). Each episode's first step has no previous feedback but zero.
pub fn regressions(traces: &[Vec<TraceRow>], velocity: VelocitySource) -> (Option<Regression>, Option<Regression>) {
    let rows = || traces.iter().flatten();
    let tilt: Vec<f64> = rows().map(|r| r.tilt_rad).collect();
    let phase: Vec<f64> = rows().map(|r| r.phase_rad).collect();
    let vel: Vec<f64> = rows().map(|r| velocity.of(r)).collect();
    let feedback: Vec<f64> = rows().map(|r| r.feedback).collect();
    let previous: Vec<f64> =
        traces.iter().flat_map(|t| std::iter::once(0.0).chain(t.iter().map(|r| r.feedback)).take(t.len())).collect();
    let change: Vec<f64> = feedback.iter().zip(&previous).map(|(f, p)| f - p).collect();
    let relative = least_squares(
        vec!["lateral tilt", "previous feedback", "phase", "lateral velocity"],
        &[tilt.clone(), previous, phase.clone(), vel.clone()],
        &change,
    );
    let absolute = least_squares(vec!["lateral tilt", "phase", "lateral velocity"], &[tilt, phase, vel], &feedback);
    (relative, absolute)
}

/// The relative regression as a policy the walker can run.
pub fn relative_policy(r: &Regression) -> LinearPolicy {
    LinearPolicy {
        relative: true,
        bias: r.intercept,
        tilt: r.coefficients[0],
        previous_feedback: r.coefficients[1],
        phase: r.coefficients[2],
        lateral_velocity: r.coefficients[3],
        tilt_rate: 0.0,
    }
}

/// The absolute regression as a policy the walker can run.
pub fn absolute_policy(r: &Regression) -> LinearPolicy {
    LinearPolicy {
        bias: r.intercept,
        tilt: r.coefficients[0],
        phase: r.coefficients[1],
        lateral_velocity: r.coefficients[2],
        ..LinearPolicy::default()
    }
}

fn series(label: &str, points: Vec<(f64, f64)>, scatter: bool) -> Series {
    Series { label: label.into(), points, error_bars: None, scatter }
}

/// Fig. 4.8: the first roll PCPG's output with and without the feedback.
pub fn fig_4_8(trace: &[TraceRow], open_loop: &[(f64, f64)]) -> Chart {
    Chart {
        title: "Left hip roll PCPG output, with the feedback and without (Fig. 4.8)".into(),
        x_label: "time (s)".into(),
        y_label: "rad".into(),
        series: vec![
            series("with feedback", trace.iter().map(|r| (r.t_s, r.hip_roll_rad)).collect(), false),
            series("without", open_loop.to_vec(), false),
        ],
        markers: Vec::new(),
    }
}

/// Fig. 4.9: the feedback against the phase, with the absolute linear model (fitted on
/// `velocity`) beside it.
pub fn fig_4_9(trace: &[TraceRow], model: Option<&Regression>, velocity: VelocitySource) -> Chart {
    let mut s = vec![series("learnt feedback", trace.iter().map(|r| (r.phase_rad, r.feedback)).collect(), true)];
    if let Some(m) = model {
        let fit = trace.iter().map(|r| (r.phase_rad, predict(m, &[r.tilt_rad, r.phase_rad, velocity.of(r)])));
        s.push(series("linear model", fit.collect(), true));
    }
    Chart {
        title: "Feedback against phase (Fig. 4.9)".into(),
        x_label: "phase of the first oscillator (rad)".into(),
        y_label: "feedback F".into(),
        series: s,
        markers: Vec::new(),
    }
}

/// Fig. 4.10: the feedback against the tilt and against the lateral velocity of `velocity`,
/// with the linear model fitted on it.
pub fn fig_4_10(trace: &[TraceRow], model: Option<&Regression>, velocity: VelocitySource) -> [Chart; 2] {
    let fit = |x: &dyn Fn(&TraceRow) -> f64| -> Option<Series> {
        model.map(|m| {
            let pts = trace.iter().map(|r| (x(r), predict(m, &[r.tilt_rad, r.phase_rad, velocity.of(r)])));
            series("linear model", pts.collect(), true)
        })
    };
    let against = |title: &str, x_label: &str, x: &dyn Fn(&TraceRow) -> f64| Chart {
        title: title.into(),
        x_label: x_label.into(),
        y_label: "feedback F".into(),
        series: std::iter::once(series("learnt feedback", trace.iter().map(|r| (x(r), r.feedback)).collect(), true))
            .chain(fit(x))
            .collect(),
        markers: Vec::new(),
    };
    [
        against("Feedback against lateral tilt (Fig. 4.10, left)", "estimated lateral tilt (rad)", &|r| r.tilt_rad),
        against(
            "Feedback against lateral velocity (Fig. 4.10, right)",
            match velocity {
                VelocitySource::Truth => "lateral velocity of the upper body, true (m/s)",
                VelocitySource::Estimated => "lateral velocity of the upper body, estimated (m/s)",
            },
            &|r| velocity.of(r),
        ),
    ]
}

/// Fig. 4.11: the feedback, the tilt and the lateral velocity over time.
pub fn fig_4_11(trace: &[TraceRow]) -> Chart {
    Chart {
        title: "Feedback, lateral tilt and lateral velocity during an episode (Fig. 4.11)".into(),
        x_label: "time (s)".into(),
        y_label: "F; rad; m/s".into(),
        series: vec![
            series("feedback F", trace.iter().map(|r| (r.t_s, r.feedback)).collect(), false),
            series("lateral tilt (rad)", trace.iter().map(|r| (r.t_s, r.tilt_rad)).collect(), false),
            series(
                "lateral velocity, true (m/s)",
                trace.iter().map(|r| (r.t_s, r.lateral_velocity_m_s)).collect(),
                false,
            ),
            series(
                "lateral velocity, estimated (m/s)",
                trace.iter().map(|r| (r.t_s, r.estimated_lateral_velocity_m_s)).collect(),
                false,
            ),
        ],
        markers: Vec::new(),
    }
}

fn predict(m: &Regression, x: &[f64]) -> f64 {
    m.intercept + m.coefficients.iter().zip(x).map(|(c, v)| c * v).sum::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn least_squares_recovers_a_known_plane() {
        let x1: Vec<f64> = (0..50).map(|i| (f64::from(i) * 0.37).sin()).collect();
        let x2: Vec<f64> = (0..50).map(|i| (f64::from(i) * 0.11).cos()).collect();
        let y: Vec<f64> = x1.iter().zip(&x2).map(|(a, b)| 0.5 - 2.0 * a + 3.0 * b).collect();
        let r = least_squares(vec!["a", "b"], &[x1.clone(), x2], &y).expect("regular");
        assert!((r.intercept - 0.5).abs() < 1e-9 && (r.coefficients[0] + 2.0).abs() < 1e-9);
        assert!((r.coefficients[1] - 3.0).abs() < 1e-9 && r.mse < 1e-18);
        assert!((r.coefficients_over_sd[0] - (-2.0 / r.regressor_sd[0])).abs() < 1e-9);
    }

    #[test]
    fn pooled_episodes_each_start_from_no_feedback() {
        // Two episodes of a known relative law, ΔF = 0.05 − 0.2·F_prev + 0.3·tilt − 0.1·v, each
        // from F = 0: the pooled fit recovers it exactly only if each episode's first step has
        // no previous feedback but zero.
        let episode = |k: f64| -> Vec<TraceRow> {
            let mut f = 0.0;
            (0..40)
                .map(|i| {
                    let t = f64::from(i);
                    let (tilt, v) = ((t * 0.7 + k).sin() * 0.05, (t * 0.3 + k).cos() * 0.1);
                    f += 0.05 - 0.2 * f + 0.3 * tilt - 0.1 * v;
                    TraceRow {
                        t_s: t * 0.064,
                        phase_rad: (t * 0.37 + k).rem_euclid(std::f64::consts::TAU),
                        tilt_rad: tilt,
                        true_roll_rad: tilt,
                        lateral_velocity_m_s: 0.0,
                        estimated_lateral_velocity_m_s: v,
                        feedback: f,
                        hip_roll_rad: 0.0,
                    }
                })
                .collect()
        };
        let (relative, _) = regressions(&[episode(0.0), episode(1.0)], VelocitySource::Estimated);
        let r = relative.expect("regular");
        let want = [0.3, -0.2, 0.0, -0.1];
        assert!((r.intercept - 0.05).abs() < 1e-9, "{r:?}");
        for (c, w) in r.coefficients.iter().zip(want) {
            assert!((c - w).abs() < 1e-9, "{r:?}");
        }
    }
}
