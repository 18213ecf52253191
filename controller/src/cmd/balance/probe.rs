//! `controller balance probe`: the open-loop measurements behind the task's design.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use controller::balance::env::{BalanceEnv, StateKind, TaskConfig};
use controller::balance::eval::{self, EvalPlan};
use controller::balance::policy::{BalancePolicy, LinearPolicy};
use serde::Serialize;
use sim_backend::engine::EngineKind;

use super::{DEFAULT_GAIT, load_gait, sim_config};

/// `balance probe`.
#[derive(Args)]
pub struct ProbeArgs {
    /// The gait file.
    #[arg(long, default_value = DEFAULT_GAIT)]
    gait: PathBuf,
    /// Physics engine.
    #[arg(long, value_enum, default_value = "mujoco")]
    engine: EngineKind,
}

pub fn run(a: ProbeArgs) -> Result<()> {
    use rayon::prelude::*;
    let gait = load_gait(&a.gait)?;
    let sim = sim_config(a.engine, 1.0);
    #[derive(Serialize)]
    struct Row {
        variant: &'static str,
        speed: f64,
        start_ramp_s: f64,
        feedback: f64,
        median_s: f64,
        max_s: f64,
        phases_to_30_s: usize,
    }
    let thesis = |ramp: f64| {
        let mut t = TaskConfig::thesis(StateKind::Three);
        t.feedback.start_ramp_s = ramp;
        t
    };
    let project = TaskConfig::project(StateKind::Three);
    let cases: Vec<(&'static str, TaskConfig, f64, f64)> = vec![
        ("thesis", thesis(0.0), 1.0, 0.0),
        ("thesis", thesis(0.0), 1.5, 0.0),
        ("thesis", thesis(4.0), 1.0, 0.0),
        ("thesis", thesis(4.0), 1.5, 0.0),
        ("thesis", thesis(8.0), 1.5, 0.0),
        ("project", project.clone(), 1.5, 0.0),
        ("project", project, 1.5, -0.5),
    ];
    for (variant, mut task, speed, f) in cases {
        task.speed = speed;
        task.max_steps = 470;
        let policy = if f == 0.0 {
            BalancePolicy::None
        } else {
            BalancePolicy::Linear(LinearPolicy { bias: f, ..LinearPolicy::default() })
        };
        drop(BalanceEnv::new(gait.clone(), sim.clone(), task.clone())?);
        let mut times: Vec<f64> = (0..16)
            .into_par_iter()
            .filter_map(|k| {
                let mut t = task.clone();
                t.start_phase_rad = f64::from(k) * std::f64::consts::TAU / 16.0;
                let plan = EvalPlan { push: None, gyro_noise_rad_s: 0.0, ..EvalPlan::standard(1, 0) };
                eval::evaluate(&gait, &sim, &t, &policy, &plan).ok().map(|(r, _)| r.mean_walked_s)
            })
            .collect();
        times.sort_by(f64::total_cmp);
        let row = Row {
            variant,
            speed,
            start_ramp_s: task.feedback.start_ramp_s,
            feedback: f,
            median_s: times.get(times.len() / 2).copied().unwrap_or(0.0),
            max_s: times.last().copied().unwrap_or(0.0),
            phases_to_30_s: times.iter().filter(|t| **t >= 30.0).count(),
        };
        println!("{}", serde_json::to_string(&row)?);
    }
    Ok(())
}
