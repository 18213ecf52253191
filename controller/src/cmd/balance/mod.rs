//! `controller balance …`: train, evaluate, search and regress balance policies, a module per
//! subcommand.

mod analyse;
mod eval;
mod probe;
mod rounds;
mod search;
mod train;

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::{Subcommand, ValueEnum};
use controller::balance::env::{StateKind, TaskConfig};
use controller::pcpg::gait::Gait;
use serde::Serialize;
use sim_backend::SimConfig;
use sim_backend::engine::EngineKind;

/// The shipped gait and policy.
pub const DEFAULT_GAIT: &str = "config/hoap2/gait.json";
/// The shipped balance policy.
pub const DEFAULT_POLICY: &str = "config/hoap2/balance-policy.bin";

/// Which task definition a run uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TaskChoice {
    /// This project's task (`docs/decisions.md` §36–37).
    Project,
    /// The thesis's task read literally (radius feedback with the side factor, g = 1, full steps).
    Thesis,
}

impl TaskChoice {
    fn make(self) -> fn(StateKind) -> TaskConfig {
        match self {
            TaskChoice::Project => TaskConfig::project,
            TaskChoice::Thesis => TaskConfig::thesis,
        }
    }
}

/// The balance subcommands.
#[derive(Subcommand)]
pub enum BalanceCommand {
    /// Train one run of Table 4.1 and write its curve, plot and policy.
    Train(train::TrainArgs),
    /// Evaluate a policy greedily over seeded, pushed, noisy episodes.
    Eval(eval::EvalArgs),
    /// Search a linear feedback (bias, tilt and tilt-rate gains) on a grid; write the best.
    Search(search::SearchArgs),
    /// The measurements behind the task's design (docs/decisions.md §36): open-loop time to a
    /// fall from 16 start phases, for the literal thesis task, with start ramps, and this
    /// project's task.
    Probe(probe::ProbeArgs),
    /// A policy analysed as the thesis does: one evaluation episode traced into Figs 4.8–4.11,
    /// the two linear regressions of §4.3.1, and those linear policies evaluated.
    Analyse(analyse::AnalyseArgs),
    /// Learn from scratch in rounds: FQI (run 3), its linear fit, the fit as the next round's
    /// prior; the best of all rounds chosen on held-out episodes, then evaluated.
    Rounds(rounds::RoundsArgs),
}

/// The gait file, with the path in the error.
fn load_gait(path: &Path) -> Result<Gait> {
    Gait::load(path, None).with_context(|| format!("loading the gait {}", path.display()))
}

/// The default simulation on `engine` at a `physics_ms` step.
fn sim_config(engine: EngineKind, physics_ms: f64) -> SimConfig {
    SimConfig { engine, step_ms: physics_ms, ..SimConfig::default() }
}

/// Runs a balance subcommand.
pub fn run(command: BalanceCommand) -> Result<()> {
    match command {
        BalanceCommand::Train(a) => train::run(a),
        BalanceCommand::Eval(a) => eval::run(a),
        BalanceCommand::Search(a) => search::run(a),
        BalanceCommand::Probe(a) => probe::run(a),
        BalanceCommand::Analyse(a) => analyse::run(a),
        BalanceCommand::Rounds(a) => rounds::run(a),
    }
}

/// A bar over `total` episodes.
fn progress_bar(total: usize, message: String) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(total as u64).with_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} episodes ({elapsed}, eta {eta})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_message(message);
    bar
}

/// A training run's curve as `<stem>.curve.json` (the run's `meta`, every episode, the
/// 150-episode windows) and its plot as `<stem>.curve.svg`; returns both paths.
fn write_curve(
    stem: &Path,
    meta: impl Serialize,
    history: &[controller::rl::curve::Episode],
    title: &str,
) -> Result<(PathBuf, PathBuf)> {
    use controller::rl::curve;
    let windows = curve::windows(history, 150);
    let file = curve::CurveFile { run: meta, episodes: history, windows: &windows };
    let json = stem.with_extension("curve.json");
    std::fs::write(&json, serde_json::to_string(&file)?).with_context(|| format!("writing {}", json.display()))?;
    let svg = stem.with_extension("curve.svg");
    std::fs::write(&svg, curve::chart(title, &windows).to_svg(900.0, 450.0))
        .with_context(|| format!("writing {}", svg.display()))?;
    Ok((json, svg))
}

/// This command line as a policy file records how it was made: `controller` and the arguments,
/// whatever path the binary ran from.
fn command_line() -> String {
    std::iter::once("controller".to_string()).chain(std::env::args().skip(1)).collect::<Vec<_>>().join(" ")
}
