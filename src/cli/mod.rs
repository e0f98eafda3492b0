//! Command-line parsing and dispatch. Each subcommand lives in its own file and only turns
//! arguments into library calls and results into files and tables.

mod bench;
mod classify;
mod compare;
mod config_cmd;
mod convert;
mod demo;
mod detect;
mod eval;
mod features;
mod flags;
mod info;
mod kitti;
mod kitti_args;
mod progress;
mod replay;
#[cfg(feature = "ros2")]
mod ros2;
mod run;
mod simulate;

use clap::{Parser, Subcommand};

/// Multi-object tracking for a spinning 3D LiDAR on a moving ground vehicle.
#[derive(Debug, Parser)]
#[command(name = "lidartrack", version, about, long_about = None)]
pub struct Cli {
    /// No progress bars (they are drawn on stderr, and only when it is a terminal).
    #[arg(long, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The paper's experiment: simulate paper-crossing, track in both modes, score, draw.
    Demo(demo::DemoArgs),
    /// Track any supported input: detection and tracking to track files (and metrics).
    Run(run::RunArgs),
    /// A scenario suite: built-in (or given) scenarios over seeds, both modes, mean and spread.
    Compare(compare::CompareArgs),
    /// Print or check the configuration.
    Config(config_cmd::ConfigArgs),
    /// Score tracks against ground truth (CLEAR-MOT, IDF1, HOTA).
    Eval(eval::EvalArgs),
    /// Simulate an HDL-32E on a moving vehicle in a scenario; write scans, poses, ground truth.
    Simulate(simulate::SimulateArgs),
    /// Detect object segments in one scan file (ground removal, RBNN-2, features).
    Detect(detect::DetectArgs),
    /// Learn feature normalisers or report feature separation from labelled segments.
    Features(features::FeaturesArgs),
    /// Train the segment classifier (person, vehicle, other) or compare model families.
    Classify(classify::ClassifyArgs),
    /// Time pipeline stages on real files (per-stage medians).
    Bench(bench::BenchArgs),
    /// Decode a Velodyne capture into one PCD or KITTI file per scan.
    Convert(convert::ConvertArgs),
    /// Send a capture's Velodyne packets over UDP with their recorded timing.
    Replay(replay::ReplayArgs),
    /// Live ROS 2 node: PointCloud2/VelodyneScan and Odometry or /tf in, Autoware TrackedObjects, markers and diagnostics out.
    #[cfg(feature = "ros2")]
    Ros2(ros2::Ros2Args),
    /// List the topics, types and message counts of a ROS 2 bag.
    Info(info::InfoArgs),
    /// Track KITTI tracking detections and score them with kitti-score's rule.
    Kitti(kitti::KittiArgs),
}

/// Runs the parsed command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    progress::set_quiet(cli.quiet);
    match cli.command {
        Command::Demo(args) => demo::run(args),
        Command::Run(args) => run::run(args),
        Command::Compare(args) => compare::run(args),
        Command::Config(args) => config_cmd::run(args),
        Command::Eval(args) => eval::run(args),
        Command::Simulate(args) => simulate::run(args),
        Command::Detect(args) => detect::run(args),
        Command::Features(args) => features::run(args),
        Command::Classify(args) => classify::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Convert(args) => convert::run(args),
        Command::Replay(args) => replay::run(args),
        #[cfg(feature = "ros2")]
        Command::Ros2(args) => ros2::run(args),
        Command::Info(args) => info::run(args),
        Command::Kitti(args) => kitti::run(args),
    }
}

/// A number flag that must satisfy `ok` (`expected` says how, for the error). Every numeric
/// flag whose bad values used to be accepted silently (NaN compares false with everything; a
/// negative or zero value inverts or collapses what it scales) goes through here.
fn number(s: &str, ok: impl Fn(f64) -> bool, expected: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a number"))?;
    if ok(v) {
        Ok(v)
    } else {
        Err(format!("{v} is not {expected}"))
    }
}

/// Any finite number (e.g. a PointRCNN score: a logit, negative ones included).
fn finite(s: &str) -> Result<f64, String> {
    number(s, f64::is_finite, "a finite number")
}

/// A positive, finite number (a scale or a unit).
fn positive(s: &str) -> Result<f64, String> {
    number(s, |v| v.is_finite() && v > 0.0, "a positive, finite number")
}

/// A finite number ≥ 0 (a duration).
fn non_negative(s: &str) -> Result<f64, String> {
    number(s, |v| v.is_finite() && v >= 0.0, "a finite number ≥ 0")
}

#[cfg(test)]
mod number_tests {
    use super::*;

    #[test]
    fn numeric_flags_reject_nan_infinity_and_values_out_of_range() {
        assert_eq!(finite("-2.5"), Ok(-2.5));
        assert!(finite("NaN").is_err() && finite("inf").is_err() && finite("x").is_err());
        assert_eq!(positive(" 0.01 "), Ok(0.01));
        assert!(positive("0").is_err() && positive("-1").is_err());
        assert_eq!(non_negative("0"), Ok(0.0));
        assert!(non_negative("-0.1").is_err() && non_negative("inf").is_err());
        assert_eq!(positive("nope"), Err("'nope' is not a number".to_string()));
    }
}
