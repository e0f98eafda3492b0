//! `lidartrack demo`: the paper's experiment in one command. Simulates the built-in
//! `paper-crossing` scenario (or another), runs the whole pipeline in both association modes on
//! the same detections, prints the metrics side by side and writes tracks, metrics and pictures.

use super::progress::Progress;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use lidartrack::config::Config;
use lidartrack::eval::{self, Metrics};
use lidartrack::output::tracks;
use lidartrack::sim::Scenario;
use lidartrack::track::AssociationMode;
use lidartrack::types::FEATURE_NAMES;
use lidartrack_studies::experiment::figures::{write_differences_svg, write_window_tracks_svg};
use lidartrack_studies::experiment::real_motion::{Comparison, RealMotionRun};
use lidartrack_studies::experiment::report::{run_report, ReportOptions};
use lidartrack_studies::experiment::windows::{RealMotionOptions, Recording};
use lidartrack_studies::experiment::{run_experiment, Experiment, ExperimentOptions};
use lidartrack_studies::plots::paper as plots;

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
    geometric_model.svg     histograms of one person's geometric model (Fig. 6)\n\n\
Then the real-motion result (skipped with --no-real-motion or without a recording): the first\n\
--real-windows windows of one recorded scene (--trajectories; default the shared ZARA1 file\n\
under $LIDARTRACK_TEST_DATA or ../shared/data), both modes on the same detections:\n  \
    real_motion.json               the table's numbers and every window's metrics\n  \
    real_motion_differences.svg    per window, enhanced − conventional (IDSW, MOTA)\n  \
    real_motion_tracks.svg         identities over time in the window where the modes differ most")]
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
    #[command(flatten)]
    config: super::flags::ConfigFlag,
    /// Stop after this many frames.
    #[arg(long)]
    frames: Option<usize>,
    /// Recorded trajectory CSV (t,id,x,y) for the real-motion part.
    #[arg(long, value_name = "FILE.csv")]
    trajectories: Option<PathBuf>,
    /// Windows (30 s each, the recording's first ones) of the real-motion part.
    #[arg(long, default_value_t = 3, value_name = "N")]
    real_windows: usize,
    /// Skip the real-motion part.
    #[arg(long)]
    no_real_motion: bool,
}

pub fn run(args: DemoArgs) -> anyhow::Result<()> {
    let cfg = args.config.load()?;
    let scenario = Scenario::load(&args.scenario)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let modes = [AssociationMode::Conventional, AssociationMode::Enhanced];

    let bar = Progress::new(
        format!("demo: simulating and tracking {}", scenario.name),
        "frames",
        None,
    );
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
        |done, total| bar.set(done, total),
    )?;
    drop(bar);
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
    if !args.no_real_motion {
        real_motion(&args, &cfg)?;
    }
    println!("\nwrote {}", args.out.display());
    Ok(())
}

/// The recording of the real-motion part: the one given, else the shared ZARA1 file if present.
fn recording_path(args: &DemoArgs) -> Option<PathBuf> {
    if let Some(p) = &args.trajectories {
        return Some(p.clone());
    }
    let mut roots: Vec<PathBuf> = std::env::var_os("LIDARTRACK_TEST_DATA")
        .map(PathBuf::from)
        .into_iter()
        .collect();
    roots.push(PathBuf::from("../shared/data"));
    roots
        .into_iter()
        .map(|r| r.join("trajectories/zara1.csv"))
        .find(|p| p.is_file())
}

/// The claim as measured on recorded motion, small enough for the demo: a few windows of one
/// scene, both modes on the same detections, the same tables and figure as `compare
/// --trajectories`, and one window's identities.
fn real_motion(args: &DemoArgs, cfg: &Config) -> anyhow::Result<()> {
    let Some(path) = recording_path(args) else {
        println!(
            "\nreal motion: skipped (no recording found; pass --trajectories FILE.csv, e.g. \
             ../shared/data/trajectories/zara1.csv)"
        );
        return Ok(());
    };
    let recording = Recording::read(&path)?;
    let opts = ReportOptions {
        run: RealMotionOptions {
            max_windows: Some(args.real_windows),
            seed: args.seed,
            jobs: 2,
            ..RealMotionOptions::default()
        },
        keep_windows: true,
        ..ReportOptions::default()
    };
    let bar = Progress::new("demo: real motion", "windows", None);
    let report = run_report(
        std::slice::from_ref(&recording),
        cfg,
        &opts,
        |done, total| bar.set(done, total),
    )?;
    drop(bar);
    let Some(table) = report.tables.first() else {
        println!("\nreal motion: {} has no window to score", path.display());
        return Ok(());
    };
    let o = &report.run.options;
    println!(
        "\nreal motion: {} windows of {} s of '{}' ({}), vehicle {}, in {:.1} s; 95 % bootstrap \
         intervals over windows, differences paired on the same windows",
        report.run.windows.len(),
        o.window_s,
        table.scene,
        path.display(),
        o.vehicle.label(),
        report.run_s
    );
    print!("{table}");
    println!(
        "(a few windows only: `lidartrack compare --trajectories …` runs whole recordings; \
         README, Real motion)"
    );
    write_real_motion(&args.out, &path, &report.run, table)
}

/// The real-motion part's files: the table's numbers and every window's metrics, the
/// per-window differences, and the identities in the window where the modes differ most.
fn write_real_motion(
    dir: &Path,
    recording: &Path,
    run: &RealMotionRun,
    table: &Comparison,
) -> anyhow::Result<()> {
    let doc = serde_json::json!({
        "recording": recording.display().to_string(),
        "options": run.options,
        "arms": run.arms,
        "table": table,
        "windows": run.windows,
    });
    let json = dir.join("real_motion.json");
    std::fs::write(&json, serde_json::to_string_pretty(&doc)? + "\n")
        .with_context(|| format!("writing {}", json.display()))?;
    write_differences_svg(&dir.join("real_motion_differences.svg"), run, 0, 1)?;
    if let Some((w, tracked)) = run.most_different_window(0, 1) {
        write_window_tracks_svg(
            &dir.join("real_motion_tracks.svg"),
            w,
            tracked,
            &run.arms,
            run.options.window_s,
        )?;
    }
    Ok(())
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
