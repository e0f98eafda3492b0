//! `lidartrack compare`: a scenario suite. Runs scenarios over several seeds in both
//! association modes and prints the mean and spread of each metric per scenario and mode.

use std::path::PathBuf;

use clap::Args;
use lidartrack::config::Config;
use lidartrack::eval::Metrics;
use lidartrack::experiment::{run_experiment, ExperimentOptions};
use lidartrack::sim::Scenario;
use lidartrack::track::AssociationMode;

const BUILTINS: [&str; 4] = ["paper-crossing", "side-by-side", "behind-pole", "crowd"];

#[derive(Debug, Args)]
#[command(after_help = "Examples:\n  lidartrack compare\n  \
    lidartrack compare --seeds 5 --scenario paper-crossing --scenario side-by-side\n  \
    lidartrack compare --scenario my_scene.toml --config tuned.toml --json out/compare.json\n\n\
Without --scenario, the four built-ins run: paper-crossing, side-by-side, behind-pole, crowd.\n\
Each cell is mean ± sample standard deviation over the seeds 1..=N.")]
pub struct CompareArgs {
    /// Scenario names or files (repeatable; default: all built-ins).
    #[arg(long = "scenario", value_name = "NAME|FILE")]
    scenarios: Vec<String>,
    /// Number of seeds per scenario (seeds 1..=N).
    #[arg(long, default_value_t = 3)]
    seeds: u64,
    /// Configuration file.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Stop each run after this many frames.
    #[arg(long)]
    frames: Option<usize>,
    /// Also write every run's metrics as JSON to this file.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
}

type Getter = fn(&Metrics) -> f64;

const COLUMNS: [(&str, Getter); 8] = [
    ("MOTA%", |m| 100.0 * m.mota),
    ("IDF1%", |m| 100.0 * m.idf1),
    ("HOTA%", |m| 100.0 * m.hota),
    ("IDSW", |m| m.idsw as f64),
    ("Frag", |m| m.frag as f64),
    ("FP", |m| m.fp as f64),
    ("FN", |m| m.fn_ as f64),
    ("MOTP m", |m| m.motp),
];

pub fn run(args: CompareArgs) -> anyhow::Result<()> {
    anyhow::ensure!(args.seeds >= 1, "--seeds must be at least 1");
    let cfg = match &args.config {
        Some(p) => Config::from_file(p)?,
        None => Config::default(),
    };
    let names: Vec<String> = if args.scenarios.is_empty() {
        BUILTINS.iter().map(|s| s.to_string()).collect()
    } else {
        args.scenarios.clone()
    };
    let modes = [AssociationMode::Conventional, AssociationMode::Enhanced];
    let mut all = Vec::new();
    print!("{:<16}{:<14}", "scenario", "mode");
    for (name, _) in COLUMNS {
        print!("{name:>18}");
    }
    println!();
    for name in &names {
        let scenario = Scenario::load(name)?;
        let mut per_mode: Vec<Vec<Metrics>> = vec![Vec::new(); modes.len()];
        for seed in 1..=args.seeds {
            let exp = run_experiment(
                &scenario,
                seed,
                &cfg,
                &modes,
                ExperimentOptions {
                    frames: args.frames,
                    ..ExperimentOptions::default()
                },
                |_, _| {},
            )?;
            for (m, r) in exp.modes.iter().enumerate() {
                per_mode[m].push(r.metrics);
                all.push(serde_json::json!({
                    "scenario": scenario.name,
                    "seed": seed,
                    "mode": r.mode.as_str(),
                    "metrics": r.metrics,
                }));
            }
        }
        for (m, runs) in per_mode.iter().enumerate() {
            print!("{:<16}{:<14}", scenario.name, modes[m].as_str());
            for (_, get) in COLUMNS {
                let v: Vec<f64> = runs.iter().map(get).collect();
                let (mean, sd) = mean_sd(&v);
                print!("{:>18}", format!("{mean:.2} ± {sd:.2}"));
            }
            println!();
        }
    }
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&all)? + "\n")
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    }
    Ok(())
}

/// Mean and sample standard deviation (0 for a single value); NaNs (undefined ratios) skipped.
fn mean_sd(v: &[f64]) -> (f64, f64) {
    let v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    if v.len() < 2 {
        return (mean, 0.0);
    }
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

#[cfg(test)]
mod tests {
    use super::mean_sd;

    #[test]
    fn mean_and_sample_sd_by_hand() {
        let (m, s) = mean_sd(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]);
        assert!((m - 5.0).abs() < 1e-12);
        // Sample variance 32/7.
        assert!((s - (32.0f64 / 7.0).sqrt()).abs() < 1e-12);
        assert_eq!(mean_sd(&[3.0]), (3.0, 0.0));
        assert!(mean_sd(&[f64::NAN]).0.is_nan());
    }
}
