//! Command-line parsing and dispatch. Each subcommand lives in its own file and only turns
//! arguments into library calls and results into files and tables.

mod config_cmd;
mod eval;
mod kitti;

use clap::{Parser, Subcommand};

/// Multi-object tracking for a spinning 3D LiDAR on a moving ground vehicle.
#[derive(Debug, Parser)]
#[command(name = "lidartrack", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Print or check the configuration.
    Config(config_cmd::ConfigArgs),
    /// Score tracks against ground truth (CLEAR-MOT, IDF1, HOTA).
    Eval(eval::EvalArgs),
    /// Track KITTI tracking detections and score them with kitti-score's rule.
    Kitti(kitti::KittiArgs),
}

/// Runs the parsed command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Config(args) => config_cmd::run(args),
        Command::Eval(args) => eval::run(args),
        Command::Kitti(args) => kitti::run(args),
    }
}
