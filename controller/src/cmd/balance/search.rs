//! `controller balance search`: the direct search of a linear feedback.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use controller::balance::env::{BalanceEnv, PushPlan, StateKind, TaskConfig};
use controller::balance::eval::{self, EvalPlan};
use controller::balance::policy::{BalancePolicy, LinearPolicy, PolicyFile};
use serde::Serialize;
use sim_backend::engine::EngineKind;

use super::{DEFAULT_GAIT, load_gait, progress_bar, sim_config};

/// `balance search`.
#[derive(Args)]
pub struct SearchArgs {
    /// Where the best linear policy goes.
    #[arg(long, default_value = "runs/balance/linear-search.policy")]
    out: PathBuf,
    /// The gait file.
    #[arg(long, default_value = DEFAULT_GAIT)]
    gait: PathBuf,
    /// Physics engine.
    #[arg(long, value_enum, default_value = "mujoco")]
    engine: EngineKind,
    /// Episodes per grid point.
    #[arg(long, default_value_t = 4)]
    episodes: usize,
    /// Step cap per episode (470 = 30 s).
    #[arg(long, default_value_t = 470)]
    max_steps: usize,
    /// Correct the tilt towards the accelerometer with this time constant (s); without it the
    /// gyro alone is integrated, as in the thesis.
    #[arg(long)]
    tilt_time_constant_s: Option<f64>,
    /// Largest lateral push per episode (N), at a random time between 5 and 20 s; 0 for none.
    #[arg(long, default_value_t = 0.0)]
    push_n: f64,
}

pub fn run(a: SearchArgs) -> Result<()> {
    use rayon::prelude::*;
    let gait = load_gait(&a.gait)?;
    let mut task = TaskConfig::project(StateKind::Three);
    task.max_steps = a.max_steps;
    task.tilt_time_constant_s = a.tilt_time_constant_s;
    if let Err(why) = task.tilt_filter().validate() {
        bail!("--tilt-time-constant-s: {why}");
    }
    let sim = sim_config(a.engine, 1.0);
    if !(0.0..=100.0).contains(&a.push_n) {
        bail!("--push-n must be in [0, 100] N, got {}", a.push_n);
    }
    let push = (a.push_n > 0.0).then_some(PushPlan { max_force_n: a.push_n, duration_s: 0.1, window_s: (5.0, 20.0) });
    let mut grid = Vec::new();
    for bias in [-0.6, -0.5, -0.4, -0.3, 0.0] {
        for tilt in [-2.0, 0.0, 1.0, 2.0, 3.0] {
            for tilt_rate in [-0.15, 0.0, 0.15, 0.3] {
                grid.push(LinearPolicy { bias, tilt, tilt_rate, ..LinearPolicy::default() });
            }
        }
    }
    let bar = progress_bar(grid.len(), "linear search".into());
    drop(BalanceEnv::new(gait.clone(), sim.clone(), task.clone())?);
    let mut scored: Vec<(f64, LinearPolicy)> = grid
        .par_iter()
        .map(|l| {
            let plan = EvalPlan { push, ..EvalPlan::standard(a.episodes, 1000) };
            let mean = eval::evaluate(&gait, &sim, &task, &BalancePolicy::Linear(l.clone()), &plan)
                .map(|(r, _)| r.mean_steps)
                .unwrap_or(0.0);
            bar.inc(1);
            (mean, l.clone())
        })
        .collect();
    bar.finish_and_clear();
    scored.sort_by(|x, y| y.0.total_cmp(&x.0));
    let (best_steps, best) = scored[0].clone();
    let fell_within_3s = scored.iter().filter(|(s, _)| *s * 0.064 < 3.0).count();
    if let Some(dir) = a.out.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    task.max_steps = 2500;
    let mut made_by = format!(
        "controller balance search --engine {:?} --episodes {} --max-steps {}",
        a.engine, a.episodes, a.max_steps
    )
    .to_lowercase();
    if let Some(t) = a.tilt_time_constant_s {
        made_by += &format!(" --tilt-time-constant-s {t}");
    }
    if a.push_n > 0.0 {
        made_by += &format!(" --push-n {}", a.push_n);
    }
    PolicyFile { task, policy: BalancePolicy::Linear(best.clone()), made_by }.save(&a.out)?;
    #[derive(Serialize)]
    struct SearchSummary {
        grid_points: usize,
        best: LinearPolicy,
        best_mean_steps: f64,
        points_falling_within_3_s: usize,
        top: Vec<(f64, LinearPolicy)>,
        policy: String,
    }
    println!(
        "{}",
        serde_json::to_string(&SearchSummary {
            grid_points: scored.len(),
            best,
            best_mean_steps: best_steps,
            points_falling_within_3_s: fell_within_3s,
            top: scored.into_iter().take(8).collect(),
            policy: a.out.display().to_string(),
        })?
    );
    Ok(())
}
