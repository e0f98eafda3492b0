//! Command-line parsing and dispatch. Each subcommand lives in its own file and only turns
//! arguments into library calls and results into files and tables.

mod config_cmd;
mod convert;
mod info;
mod replay;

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
    /// Decode a Velodyne capture into one PCD or KITTI file per scan.
    Convert(convert::ConvertArgs),
    /// Send a capture's Velodyne packets over UDP with their recorded timing.
    Replay(replay::ReplayArgs),
    /// List the topics, types and message counts of a ROS 2 bag.
    Info(info::InfoArgs),
}

/// Runs the parsed command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Config(args) => config_cmd::run(args),
        Command::Convert(args) => convert::run(args),
        Command::Replay(args) => replay::run(args),
        Command::Info(args) => info::run(args),
    }
}
