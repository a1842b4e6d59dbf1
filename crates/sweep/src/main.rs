//! `sweep`: run epimorph scenes and inspect their states.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand};
use epimorph_core::state::SimState;
use epimorph_core::{SimParams, Strain, honeycomb};
use epimorph_sweep::inspect::Inspection;
use epimorph_sweep::scene::{Scene, run_scene};

#[derive(Parser)]
#[command(version, about = "Simulate compressed active epithelial monolayers")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print a state's energies, volumes, heights, largest force and box as JSON.
    Inspect {
        /// A state file written by a run (e.g. final.state.json).
        state: PathBuf,
    },
    /// Run the built-in demonstration scene: a 16 × 16 patch buckling under
    /// uniaxial compression (about half a minute on one core).
    Demo {
        /// Output folder.
        #[arg(long, default_value = "results/demo")]
        out: PathBuf,
    },
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn run() -> anyhow::Result<()> {
    match Cli::parse().command {
        Command::Inspect { state } => {
            let loaded = SimState::load(&state)?;
            let inspection =
                Inspection::of(loaded).with_context(|| format!("{}", state.display()))?;
            println!("{}", serde_json::to_string_pretty(&inspection)?);
        }
        Command::Demo { out } => {
            let mut params = SimParams::new(2.0, 0.0);
            params.dt = 0.01;
            params.strain = Strain::UniaxialX {
                eps: 0.2775,
                duration: 200.0,
            };
            let scene = Scene {
                tissue: honeycomb(16, 16, 2.0)?,
                params,
                seed: 1,
                t_end: 260.0,
                cadence: 20.0,
            };
            let outcome = run_scene(&scene, &out, |s| {
                eprintln!(
                    "t = {:6.1}  δz_a = {:.3e}  energy = {:.4}  max|V−1| = {:.1e}  L = {:.3} × {:.3}",
                    s.time, s.delta_z_apical, s.energy, s.max_volume_error, s.lx, s.ly
                );
            })?;
            eprintln!("{} steps; outputs in {}", outcome.steps, out.display());
        }
    }
    Ok(())
}
