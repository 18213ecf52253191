//! `gait-figure`: the thesis's Fig. 4.13 from a recording: evenly spaced snapshots of the
//! robot's boxes (the `/robot` scenes of an MCAP file from `robot-server --record`,
//! `controller balance eval --record` or `sim-walk --record`), side and front views, as SVG.
//!
//!     target/release/gait-figure runs/open-loop-150.mcap --out docs/figures/gait-open-loop-150.svg \
//!         --title "…" --from-s 0 --every-s 0.2 --frames 10

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Parser;
use sim_backend::figure::{SnapshotPlan, gait_svg};
use sim_backend::recording::read_scenes;

/// Draw a recorded walk as evenly spaced snapshots (the thesis's Fig. 4.13).
#[derive(Parser)]
#[command(version)]
struct Args {
    /// The recording (`.mcap`).
    recording: PathBuf,
    /// The SVG file to write.
    #[arg(long)]
    out: PathBuf,
    /// The picture's title.
    #[arg(long, default_value = "")]
    title: String,
    /// The first snapshot's time, after the recording's first scene (s).
    #[arg(long, default_value_t = 0.0)]
    from_s: f64,
    /// Time between snapshots (s; scenes come every 0.04 s, each snapshot is the first scene
    /// at or after its time).
    #[arg(long, default_value_t = 0.2)]
    every_s: f64,
    /// Snapshots (a recording that ends before the last adds one at its end).
    #[arg(long, default_value_t = 10)]
    frames: usize,
}

fn main() -> Result<()> {
    let a = Args::parse();
    let mut plan = SnapshotPlan::checked(a.from_s, a.every_s, a.frames)
        .map_err(|why| anyhow::anyhow!("--from-s, --every-s, --frames: {why}"))?;
    let scenes = read_scenes(&a.recording)?;
    let t0 = scenes[0].0;
    for (t, boxes) in scenes {
        plan.see(t - t0, boxes);
    }
    let shots = plan.finish();
    if shots.is_empty() {
        bail!("the recording ends before --from-s {} s", a.from_s);
    }
    std::fs::write(&a.out, gait_svg(&shots, &a.title)).with_context(|| format!("writing {}", a.out.display()))?;
    eprintln!("wrote {} ({} snapshots)", a.out.display(), shots.len());
    Ok(())
}
