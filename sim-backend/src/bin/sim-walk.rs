//! `sim-walk`: how long the open-loop model walks the vendor trajectory before it falls.
//!
//! Runs `--runs` seeded episodes (one per core at a time). Each gets a small random lateral
//! push: up to `--push-n` newtons for 0.1 s at a random time between 0.5 and 5 s. Prints one
//! JSON line per run and, last, a summary. `--figure FILE.svg` also draws run 0 as the
//! thesis's Fig. 4.13 draws a gait: evenly spaced snapshots, from the side and the front.
//! `--record FILE.mcap` records run 0 (frames every 8 ms and the robot in 3D) for Foxglove.
//!
//!     cargo run --release -p sim-backend --bin sim-walk -- --speed 1.5 --runs 20

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Parser;
use proto::motion::Motion;
use rand::{RngExt, SeedableRng};
use serde::Serialize;
use sim_backend::config::{JointModel, ModelKind};
use sim_backend::engine::EngineKind;
use sim_backend::figure::{SnapshotPlan, gait_svg};
use sim_backend::playback::{PlannedPush, WalkResult, play, play_watched};
use sim_backend::recording::SimRecorder;
use sim_backend::{Sim, SimConfig};

#[derive(Parser)]
#[command(about = "Open-loop vendor walk on the simulated HOAP-2, over seeded runs")]
struct Args {
    /// Vendor motion file.
    #[arg(long, default_value = "config/hoap2/walk.csv")]
    motion: PathBuf,
    /// Playback speed factor (1.0 recorded, 1.5 as in the thesis).
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// Number of seeded runs.
    #[arg(long, default_value_t = 20)]
    runs: u64,
    /// Largest random push (N); 0 for none.
    #[arg(long, default_value_t = 5.0)]
    push_n: f64,
    /// Physics engine (`mujoco` needs a build with `--features mujoco`).
    #[arg(long, value_enum, default_value = "rapier")]
    engine: EngineKind,
    /// Model variant.
    #[arg(long, value_enum, default_value = "full")]
    model: ModelKind,
    /// An MJCF file to load instead of the shipped model.
    #[arg(long)]
    model_file: Option<PathBuf>,
    /// Joint representation.
    #[arg(long, value_enum, default_value = "multibody")]
    joints: JointModel,
    /// Physics step (ms).
    #[arg(long, default_value_t = 1.0)]
    step_ms: f64,
    /// Solver iterations.
    #[arg(long, default_value_t = 1)]
    iterations: usize,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Record run 0 into this MCAP file: frames every 8 ms, the robot in 3D (open it in Foxglove).
    #[arg(long, value_name = "FILE.mcap")]
    record: Option<PathBuf>,
    /// Draw run 0 as evenly spaced snapshots into this SVG file (rapier only).
    #[arg(long)]
    figure: Option<PathBuf>,
    /// The first snapshot's time (s).
    #[arg(long, default_value_t = 0.0)]
    figure_from_s: f64,
    /// Time between snapshots (s).
    #[arg(long, default_value_t = 0.25)]
    figure_every_s: f64,
    /// Snapshots (a fall before the last adds one at the fall).
    #[arg(long, default_value_t = 8)]
    figure_frames: usize,
}

/// Run `seed`'s push: up to `push_n` N sideways for 0.1 s, 0.5 to 5 s in.
fn planned_push(seed: u64, push_n: f64) -> Option<PlannedPush> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (push_n > 0.0).then(|| {
        let side = if rng.random::<bool>() { 1.0 } else { -1.0 };
        PlannedPush {
            at_s: rng.random_range(0.5..5.0),
            force_n: [0.0, side * rng.random_range(0.0..push_n), 0.0],
            duration_s: 0.1,
        }
    })
}

#[derive(Serialize)]
struct Run {
    seed: u64,
    push: Option<PlannedPush>,
    #[serde(flatten)]
    result: WalkResult,
}

#[derive(Serialize)]
struct Summary {
    engine: EngineKind,
    speed: f64,
    model: ModelKind,
    joints: JointModel,
    step_ms: f64,
    iterations: usize,
    runs: usize,
    completed: usize,
    mean_duration_s: f64,
    median_duration_s: f64,
    min_duration_s: f64,
    mean_walked_m: f64,
    /// Over the runs that completed the motion; none if none did.
    mean_walked_m_completed: Option<f64>,
    motion_s: f64,
}

fn main() -> Result<()> {
    let a = Args::parse();
    if !(a.speed > 0.1 && a.speed <= 4.0) {
        bail!("--speed must be in (0.1, 4], got {}", a.speed);
    }
    if !(a.push_n >= 0.0 && a.push_n <= 50.0) {
        bail!("--push-n must be in [0, 50] N, got {}", a.push_n);
    }
    let motion = Motion::load(&a.motion)?;
    let cfg = SimConfig {
        engine: a.engine,
        model_file: a.model_file.clone(),
        model: a.model,
        joints: a.joints,
        step_ms: a.step_ms,
        solver_iterations: a.iterations,
        ..SimConfig::default()
    };
    cfg.validate()?;
    if let Some(path) = &a.figure {
        if a.engine != EngineKind::Rapier {
            bail!("--figure draws rapier's collision boxes; use --engine rapier");
        }
        let mut shots = SnapshotPlan::checked(a.figure_from_s, a.figure_every_s, a.figure_frames)
            .map_err(|why| anyhow::anyhow!("--figure-from-s, --figure-every-s, --figure-frames: {why}"))?;
        let mut sim = Sim::new(SimConfig { seed: 0, ..cfg.clone() })?;
        let r =
            play_watched(&mut sim, &motion, a.speed, 0.008, planned_push(0, a.push_n), |sim, t| shots.watch(sim, t));
        let title = format!(
            "Vendor walk played open loop at {:.0}%, rapier: {}",
            a.speed * 100.0,
            r.fell.as_deref().map_or(format!("walked {:.2} m in {:.1} s", r.walked_m, r.duration_s), |f| format!(
                "fell after {:.2} s ({f})",
                r.duration_s
            ))
        );
        std::fs::write(path, gait_svg(&shots.finish(), &title))
            .with_context(|| format!("writing {}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    if let Some(path) = &a.record {
        let mut sim = Sim::new(SimConfig { seed: 0, ..cfg.clone() })?;
        let mut recorder = SimRecorder::create(path, 8)?;
        let mut error = None;
        let r = play_watched(&mut sim, &motion, a.speed, 0.008, planned_push(0, a.push_n), |sim, _| {
            if error.is_none() {
                error = recorder.watch(sim, None).err();
            }
        });
        if let Some(e) = error {
            return Err(e.into());
        }
        let frames = recorder.frames;
        recorder.finish()?;
        eprintln!("recorded run 0 ({:.1} s) into {}: {frames} frames", r.duration_s, path.display());
    }
    let threads = a.threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())).max(1);
    let seeds: Vec<u64> = (0..a.runs).collect();
    let mut runs: Vec<Run> = Vec::new();
    for chunk in seeds.chunks(threads) {
        let results: Vec<Result<Run>> = std::thread::scope(|s| {
            let handles: Vec<_> = chunk
                .iter()
                .map(|&seed| {
                    let (cfg, motion, push_n, speed) = (cfg.clone(), &motion, a.push_n, a.speed);
                    s.spawn(move || -> Result<Run> {
                        let mut sim = Sim::new(SimConfig { seed, ..cfg })?;
                        let push = planned_push(seed, push_n);
                        let result = play(&mut sim, motion, speed, 0.008, push);
                        Ok(Run { seed, push, result })
                    })
                })
                .collect();
            handles.into_iter().map(|h| h.join().map_err(|_| anyhow::anyhow!("a run panicked"))?).collect()
        });
        for r in results {
            let r = r.context("a run failed")?;
            println!("{}", serde_json::to_string(&r)?);
            runs.push(r);
        }
    }
    let mut d: Vec<f64> = runs.iter().map(|r| r.result.duration_s).collect();
    d.sort_by(f64::total_cmp);
    let n = runs.len().max(1) as f64;
    let completed: Vec<f64> = runs.iter().filter(|r| r.result.fell.is_none()).map(|r| r.result.walked_m).collect();
    let summary = Summary {
        engine: a.engine,
        speed: a.speed,
        model: a.model,
        joints: a.joints,
        step_ms: a.step_ms,
        iterations: a.iterations,
        runs: runs.len(),
        completed: completed.len(),
        mean_duration_s: d.iter().sum::<f64>() / n,
        median_duration_s: d.get(d.len() / 2).copied().unwrap_or(0.0),
        min_duration_s: d.first().copied().unwrap_or(0.0),
        mean_walked_m: runs.iter().map(|r| r.result.walked_m).sum::<f64>() / n,
        mean_walked_m_completed: (!completed.is_empty())
            .then(|| completed.iter().sum::<f64>() / completed.len() as f64),
        motion_s: motion.duration_s() / a.speed,
    };
    println!("{}", serde_json::to_string(&summary)?);
    Ok(())
}
