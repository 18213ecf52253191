//! `sim-bench`: how fast the HOAP-2 model steps while playing the vendor walk.
//!
//! Each step is timed as the server and the trainings run it: new targets every 8 ms, one
//! physics step, and a full sensor read (`Sim::sense`: joints, IMU with its noise, foot
//! forces, truth) after every step.
//!
//! Prints, as its last line, one JSON object: `steps_per_s` (full model, 1 ms, one thread),
//! `realtime_factor`, `reset_us` (one episode reset), `steps_per_s_all_cores` (one episode per
//! core, timed from when every core's model is built and settled), and `variants`: the same
//! measurement for the speed levers (reduced model, larger steps).
//!
//!     cargo run --release -p sim-backend --bin sim-bench -- --seconds 10

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Result, bail};
use clap::Parser;
use proto::backend::SensorSample;
use proto::motion::Motion;
use serde::Serialize;
use sim_backend::config::ModelKind;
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
    /// Skip the variants (levers) and measure only the full model.
    #[arg(long)]
    quick: bool,
}

#[derive(Serialize)]
struct Variant {
    model: &'static str,
    step_ms: f64,
    steps_per_s: f64,
    realtime_factor: f64,
}

#[derive(Serialize)]
struct Report {
    seconds: f64,
    steps_per_s: f64,
    realtime_factor: f64,
    reset_us: f64,
    steps_per_s_all_cores: f64,
    cores: usize,
    variants: Vec<Variant>,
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

fn main() -> Result<()> {
    let a = Args::parse();
    if !(a.seconds > 0.0 && a.seconds <= 3600.0) {
        bail!("--seconds must be in (0, 3600], got {}", a.seconds);
    }
    let motion = Motion::load(&a.motion)?;
    let full = SimConfig::default();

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
        for (model, kind, step_ms) in [
            ("reduced", ModelKind::Reduced, 1.0),
            ("full", ModelKind::Full, 2.0),
            ("reduced", ModelKind::Reduced, 2.0),
            ("reduced", ModelKind::Reduced, 4.0),
        ] {
            let mut sim = Sim::new(SimConfig { model: kind, step_ms, ..full.clone() })?;
            let (steps, wall) = play(&mut sim, &motion, a.seconds);
            variants.push(Variant {
                model,
                step_ms,
                steps_per_s: steps as f64 / wall,
                realtime_factor: steps as f64 * step_ms * 1e-3 / wall,
            });
        }
    }
    let report = Report {
        seconds: a.seconds,
        steps_per_s,
        realtime_factor: steps_per_s * full.step_s(),
        reset_us,
        steps_per_s_all_cores,
        cores,
        variants,
    };
    println!("{}", serde_json::to_string(&report)?);
    Ok(())
}
