//! `lidartrack demo`: the paper's experiment in one command. Simulates the built-in
//! `paper-crossing` scenario (or another), runs the whole pipeline in both association modes on
//! the same detections, prints the metrics side by side and writes tracks, metrics and pictures.

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use lidartrack::config::Config;
use lidartrack::eval::{self, Metrics};
use lidartrack::experiment::{run_experiment, Experiment, ExperimentOptions};
use lidartrack::output::{plots, tracks};
use lidartrack::sim::Scenario;
use lidartrack::track::AssociationMode;
use lidartrack::types::FEATURE_NAMES;

#[derive(Debug, Args)]
#[command(after_help = "Examples:\n  lidartrack demo\n  \
    lidartrack demo --out out/demo --seed 3\n  \
    lidartrack demo --scenario side-by-side --out out/side\n\n\
Writes into the output folder:\n  \
    metrics.json            {\"conventional\": {...}, \"enhanced\": {...}}\n  \
    tracks_<mode>.csv       frame,id,x,y,... of every confirmed track (world frame, metres)\n  \
    ground_truth.csv        frame,id,x,y of the people that are scored\n  \
    observations.svg        all observations and the vehicle path (paper Fig. 7)\n  \
    tracks.svg              identities over time, truth and both modes (Figs. 8-10)\n  \
    geometric_model.svg     histograms of one person's geometric model (Fig. 6)")]
pub struct DemoArgs {
    /// Output folder.
    #[arg(long, default_value = "out/demo", value_name = "DIR")]
    out: PathBuf,
    /// Built-in scenario name or scenario TOML file.
    #[arg(long, default_value = "paper-crossing", value_name = "NAME|FILE")]
    scenario: String,
    /// Random seed of the simulation.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Configuration file (default: the built-in defaults).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Stop after this many frames.
    #[arg(long)]
    frames: Option<usize>,
}

pub fn run(args: DemoArgs) -> anyhow::Result<()> {
    let cfg = match &args.config {
        Some(p) => Config::from_file(p)?,
        None => Config::default(),
    };
    let scenario = Scenario::load(&args.scenario)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let modes = [AssociationMode::Conventional, AssociationMode::Enhanced];

    let bar = progress_bar(&scenario.name);
    let started = std::time::Instant::now();
    let exp = run_experiment(
        &scenario,
        args.seed,
        &cfg,
        &modes,
        ExperimentOptions {
            frames: args.frames,
            ..ExperimentOptions::default()
        },
        |done, total| {
            if let Some(b) = &bar {
                b.set_length(total as u64);
                b.set_position(done as u64);
            }
        },
    )?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let elapsed = started.elapsed().as_secs_f64();

    println!(
        "lidartrack demo: scenario '{}', seed {}, {} frames ({:.1} s of data) in {:.1} s",
        exp.scenario,
        exp.seed,
        exp.frames,
        exp.frame_times_s.last().copied().unwrap_or(0.0)
            - exp.frame_times_s.first().copied().unwrap_or(0.0),
        elapsed
    );
    println!(
        "people scored: {} ground-truth rows of {} people; match distance 1.0 m\n",
        exp.truth.len(),
        exp.truth
            .iter()
            .map(|r| r.id)
            .collect::<std::collections::BTreeSet<_>>()
            .len()
    );
    print!("{}", side_by_side(&exp));
    write_outputs(&args.out, &exp)?;
    println!("\nwrote {}", args.out.display());
    Ok(())
}

fn progress_bar(name: &str) -> Option<indicatif::ProgressBar> {
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let b = indicatif::ProgressBar::new(0);
    b.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} frames {eta}")
            .ok()?
            .progress_chars("=> "),
    );
    b.set_message(format!("simulating and tracking {name}"));
    Some(b)
}

/// The metrics of every mode as one table, a column per mode.
fn side_by_side(exp: &Experiment) -> String {
    let mut out = format!("{:<10}", "metric");
    for m in &exp.modes {
        out.push_str(&format!("{:>14}", m.mode.as_str()));
    }
    out.push('\n');
    type Getter = fn(&Metrics) -> String;
    let rows: [(&str, Getter); 16] = [
        ("MOTA %", |m| format!("{:.1}", 100.0 * m.mota)),
        ("MOTP m", |m| format!("{:.3}", m.motp)),
        ("IDF1 %", |m| format!("{:.1}", 100.0 * m.idf1)),
        ("IDP %", |m| format!("{:.1}", 100.0 * m.idp)),
        ("IDR %", |m| format!("{:.1}", 100.0 * m.idr)),
        ("IDSW", |m| m.idsw.to_string()),
        ("Frag", |m| m.frag.to_string()),
        ("MT", |m| m.mt.to_string()),
        ("PT", |m| m.pt.to_string()),
        ("ML", |m| m.ml.to_string()),
        ("FP", |m| m.fp.to_string()),
        ("FN", |m| m.fn_.to_string()),
        ("HOTA %", |m| format!("{:.1}", 100.0 * m.hota)),
        ("DetA %", |m| format!("{:.1}", 100.0 * m.deta)),
        ("AssA %", |m| format!("{:.1}", 100.0 * m.assa)),
        ("LocA %", |m| format!("{:.1}", 100.0 * m.loca)),
    ];
    for (name, get) in rows {
        out.push_str(&format!("{name:<10}"));
        for m in &exp.modes {
            out.push_str(&format!("{:>14}", get(&m.metrics)));
        }
        out.push('\n');
    }
    out.push_str(&format!("{:<10}", "tracks"));
    for m in &exp.modes {
        let ids: std::collections::BTreeSet<u64> =
            m.rows.iter().filter(|r| r.moving).map(|r| r.id).collect();
        out.push_str(&format!("{:>14}", format!("{} moving", ids.len())));
    }
    out.push('\n');
    out.push_str(&format!("{:<10}", ""));
    for m in &exp.modes {
        out.push_str(&format!(
            "{:>14}",
            format!("{} static", m.stationary_tracks)
        ));
    }
    out.push('\n');
    out.push_str(&format!("{:<10}", "update ms"));
    for m in &exp.modes {
        out.push_str(&format!(
            "{:>14}",
            format!("{:.3}", 1e3 * m.median_update_s)
        ));
    }
    out.push('\n');
    out
}

fn write_outputs(dir: &Path, exp: &Experiment) -> anyhow::Result<()> {
    let mut metrics = serde_json::Map::new();
    for m in &exp.modes {
        metrics.insert(
            m.mode.as_str().to_string(),
            serde_json::to_value(m.metrics)?,
        );
        tracks::write_csv(
            &dir.join(format!("tracks_{}.csv", m.mode.as_str())),
            &m.rows,
        )?;
    }
    let path = dir.join("metrics.json");
    std::fs::write(&path, serde_json::to_string_pretty(&metrics)? + "\n")
        .with_context(|| format!("writing {}", path.display()))?;
    eval::csv::write_rows(&dir.join("ground_truth.csv"), &exp.truth)?;

    plots::top_view_svg(
        &dir.join("observations.svg"),
        &format!(
            "{}: all observations (segment centroids) and the vehicle path, world frame",
            exp.scenario
        ),
        &exp.observations_world,
        &exp.vehicle_path,
    )?;

    let time_of = |frame: i64| {
        exp.frame_times_s
            .get(frame as usize)
            .copied()
            .unwrap_or(0.0)
    };
    let mut truth: BTreeMap<i64, plots::Path2> = BTreeMap::new();
    for r in &exp.truth {
        truth
            .entry(r.id)
            .or_default()
            .push((time_of(r.frame), r.x_m, r.y_m));
    }
    let per_mode: Vec<BTreeMap<i64, plots::Path2>> = exp
        .modes
        .iter()
        .map(|m| {
            let mut paths: BTreeMap<i64, plots::Path2> = BTreeMap::new();
            for r in m.rows.iter().filter(|r| r.moving) {
                paths
                    .entry(r.id as i64)
                    .or_default()
                    .push((r.time_s, r.x_m, r.y_m));
            }
            paths
        })
        .collect();
    let mut panels: Vec<(&str, &BTreeMap<i64, plots::Path2>)> = vec![("ground truth", &truth)];
    for (m, paths) in exp.modes.iter().zip(&per_mode) {
        panels.push((m.mode.as_str(), paths));
    }
    plots::tracks_svg(
        &dir.join("tracks.svg"),
        &format!(
            "{}: people's identities over time (one colour per identity)",
            exp.scenario
        ),
        &panels,
        &exp.vehicle_path,
    )?;

    let samples: Vec<Vec<f64>> = (0..8)
        .map(|k| exp.person_model.iter().map(|f| f[k]).collect())
        .collect();
    plots::histograms_svg(
        &dir.join("geometric_model.svg"),
        &format!(
            "Geometric model of the longest person track: last {} normalised feature vectors",
            exp.person_model.len()
        ),
        &FEATURE_NAMES,
        &samples,
    )?;
    Ok(())
}
