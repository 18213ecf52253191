//! `sim-bench`: how fast the HOAP-2 model steps while playing the vendor walk, in either engine.
//!
//! Each step is timed as the server and the trainings run it: new targets every 8 ms, one
//! physics step, and a full sensor read (`Sim::sense`: joints, IMU with its noise, foot
//! forces, truth) after every step.
//!
//! Prints, as its last line, one JSON object: `engine`, `steps_per_s` (full model, 1 ms, one
//! thread), `realtime_factor`, `reset_us` (one episode reset), `steps_per_s_all_cores` (one
//! episode per core, timed from when every core's model is built and settled), `variants`: the
//! same measurement for the speed levers (rapier's reduced model, larger steps), and, for the
//! MuJoCo engine, `bare_mj_step_per_s`: a loop of plain `mj_step` calls on the same model with
//! the same controls and nothing else, the floor our wrapper is measured against, timed in 3
//! rounds interleaved with ours (`interleaved_steps_per_s`), medians, and `ours_over_bare`.
//!
//!     cargo run --release -p sim-backend --bin sim-bench -- --seconds 10
//!     cargo run --release -p sim-backend --features mujoco --bin sim-bench -- --engine mujoco

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Result, bail};
use clap::Parser;
use proto::backend::SensorSample;
use proto::motion::Motion;
use serde::Serialize;
use sim_backend::config::ModelKind;
use sim_backend::engine::EngineKind;
use sim_backend::{Sim, SimConfig};

#[derive(Parser)]
#[command(about = "Stepping speed of the simulated HOAP-2")]
struct Args {
    /// Simulated seconds per measurement.
    #[arg(long, default_value_t = 10.0)]
    seconds: f64,
    /// Vendor motion file.
    #[arg(long, default_value = "config/hoap2/walk.csv")]
    motion: PathBuf,
    /// Physics engine (`mujoco` needs a build with `--features mujoco`).
    #[arg(long, value_enum, default_value = "rapier")]
    engine: EngineKind,
    /// An MJCF file to load instead of the shipped model.
    #[arg(long)]
    model_file: Option<PathBuf>,
    /// Skip the variants (levers) and measure only the full model at 1 ms.
    #[arg(long)]
    quick: bool,
}

#[derive(Serialize)]
struct Variant {
    model: ModelKind,
    step_ms: f64,
    steps_per_s: f64,
    realtime_factor: f64,
}

#[derive(Serialize)]
struct Report {
    engine: EngineKind,
    seconds: f64,
    steps_per_s: f64,
    realtime_factor: f64,
    reset_us: f64,
    steps_per_s_all_cores: f64,
    cores: usize,
    variants: Vec<Variant>,
    /// MuJoCo only: our engine, median of 3 rounds interleaved with the bare loop.
    #[serde(skip_serializing_if = "Option::is_none")]
    interleaved_steps_per_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    bare_mj_step_per_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    ours_over_bare: Option<f64>,
}

/// Plays the motion for `seconds` of simulated time, reading every sensor after every step;
/// returns (steps, wall seconds).
fn play(sim: &mut Sim, motion: &Motion, seconds: f64) -> (u64, f64) {
    let steps = (seconds / sim.step_s()).round() as u64;
    let per_command = ((0.008 / sim.step_s()).round() as u64).max(1);
    let mut sample = SensorSample::default();
    let t0 = Instant::now();
    for k in 0..steps {
        if k % per_command == 0 {
            let t = (k as f64 * sim.step_s()) % motion.duration_s();
            sim.set_targets(&motion.sample(t));
        }
        sim.step();
        sim.sense(&mut sample);
        if sim.fall().is_some() {
            sim.reset();
        }
    }
    std::hint::black_box(&sample);
    (steps, t0.elapsed().as_secs_f64())
}

/// Plain `mj_step` on the same model, from the same settled stance, with the vendor walk's
/// targets as controls every 8 ms and nothing else: steps per second.
#[cfg(feature = "mujoco")]
fn bare_mj_step(cfg: &SimConfig, motion: &Motion, seconds: f64) -> Result<f64> {
    use mujoco_rs::prelude::*;
    use proto::Joint;
    let text = match &cfg.model_file {
        Some(path) => std::fs::read_to_string(path)?,
        None => sim_backend::engine::HOAP2_MJCF.to_owned(),
    };
    let xml = sim_backend::engine::mujoco::configured_mjcf(&text, cfg)?;
    let model = MjModel::from_xml_string(&xml).map_err(|e| anyhow::anyhow!("{e}"))?;
    let actuators: Vec<usize> = Joint::ALL
        .iter()
        .map(|j| model.name_to_id(MjtObjBase::mjOBJ_ACTUATOR, j.name()).ok_or_else(|| anyhow::anyhow!("no {j}")))
        .collect::<Result<_>>()?;
    // Start from the same settled stance as the engine.
    let sim = Sim::new(cfg.clone())?;
    let mut data = MjData::new(&model);
    if let Some(engine) = sim.engine().as_any().downcast_ref::<sim_backend::engine::mujoco::MujocoEngine>() {
        data.qpos_mut().copy_from_slice(engine.data().qpos());
    }
    let steps = (seconds / cfg.step_s()).round() as u64;
    let per_command = ((0.008 / cfg.step_s()).round() as u64).max(1);
    let t0 = Instant::now();
    for k in 0..steps {
        if k % per_command == 0 {
            let target = motion.sample((k as f64 * cfg.step_s()) % motion.duration_s());
            let ctrl = data.ctrl_mut();
            for (j, a) in Joint::ALL.iter().zip(&actuators) {
                ctrl[*a] = target[*j];
            }
        }
        data.step();
    }
    Ok(steps as f64 / t0.elapsed().as_secs_f64())
}

#[cfg(not(feature = "mujoco"))]
fn bare_mj_step(_: &SimConfig, _: &Motion, _: f64) -> Result<f64> {
    bail!("--engine mujoco needs a build with --features mujoco")
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<()> {
    let a = Args::parse();
    if !(a.seconds > 0.0 && a.seconds <= 3600.0) {
        bail!("--seconds must be in (0, 3600], got {}", a.seconds);
    }
    let motion = Motion::load(&a.motion)?;
    let full = SimConfig { engine: a.engine, model_file: a.model_file.clone(), ..SimConfig::default() };

    let mut sim = Sim::new(full.clone())?;
    let (steps, wall) = play(&mut sim, &motion, a.seconds);
    let steps_per_s = steps as f64 / wall;

    let resets = 200;
    let t0 = Instant::now();
    for _ in 0..resets {
        sim.reset();
    }
    let reset_us = t0.elapsed().as_secs_f64() * 1e6 / f64::from(resets);

    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    // Every thread builds and settles its model, waits for the others, then plays: the clock
    // starts at the barrier, so the figure is stepping only.
    let barrier = std::sync::Barrier::new(cores + 1);
    let (total, wall) = std::thread::scope(|s| {
        let handles: Vec<_> = (0..cores)
            .map(|i| {
                let (cfg, motion, seconds, barrier) =
                    (SimConfig { seed: i as u64, ..full.clone() }, &motion, a.seconds, &barrier);
                s.spawn(move || {
                    let sim = Sim::new(cfg);
                    barrier.wait();
                    sim.map(|mut sim| play(&mut sim, motion, seconds).0).unwrap_or(0)
                })
            })
            .collect();
        barrier.wait();
        let t0 = Instant::now();
        let total: u64 = handles.into_iter().map(|h| h.join().unwrap_or(0)).sum();
        (total, t0.elapsed().as_secs_f64())
    });
    let steps_per_s_all_cores = total as f64 / wall;

    let mut variants = Vec::new();
    if !a.quick {
        let levers: &[(ModelKind, f64)] = match a.engine {
            EngineKind::Rapier => &[
                (ModelKind::Reduced, 1.0),
                (ModelKind::Full, 2.0),
                (ModelKind::Reduced, 2.0),
                (ModelKind::Reduced, 4.0),
            ],
            EngineKind::Mujoco => &[(ModelKind::Full, 2.0), (ModelKind::Full, 4.0)],
        };
        for &(model, step_ms) in levers {
            let mut sim = Sim::new(SimConfig { model, step_ms, ..full.clone() })?;
            let (steps, wall) = play(&mut sim, &motion, a.seconds);
            variants.push(Variant {
                model,
                step_ms,
                steps_per_s: steps as f64 / wall,
                realtime_factor: steps as f64 * step_ms * 1e-3 / wall,
            });
        }
    }
    // Ours against the bare loop in interleaved rounds, medians: this machine's speed drifts
    // from minute to minute.
    let (ours, bare) = match a.engine {
        EngineKind::Mujoco => {
            let (mut ours, mut bare) = (Vec::new(), Vec::new());
            for _ in 0..3 {
                let mut sim = Sim::new(full.clone())?;
                let (steps, wall) = play(&mut sim, &motion, a.seconds);
                ours.push(steps as f64 / wall);
                bare.push(bare_mj_step(&full, &motion, a.seconds)?);
            }
            (Some(median(&mut ours)), Some(median(&mut bare)))
        }
        EngineKind::Rapier => (None, None),
    };
    let report = Report {
        engine: a.engine,
        seconds: a.seconds,
        steps_per_s,
        realtime_factor: steps_per_s * full.step_s(),
        reset_us,
        steps_per_s_all_cores,
        cores,
        variants,
        interleaved_steps_per_s: ours,
        bare_mj_step_per_s: bare,
        ours_over_bare: ours.zip(bare).map(|(o, b)| o / b),
    };
    println!("{}", serde_json::to_string(&report)?);
    Ok(())
}
