//! `lidartrack features ...`: features of labelled segment folders (LiDARNet layout
//! `ROOT/<Class>/*.csv`): learn the normaliser into a config file, or report how well each
//! feature separates one class from others.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, Subcommand};
use lidartrack::config::Config;
use lidartrack::dataset::lidarnet::read_segment_folder;
use lidartrack::detect::normaliser::{mean_std, separation};
use lidartrack::detect::{FeatureExtractor, Normaliser};
use lidartrack::types::{FeatureVector, FEATURE_NAMES};

#[derive(Debug, Args)]
pub struct FeaturesArgs {
    #[command(subcommand)]
    what: FeaturesCommand,
}

#[derive(Debug, Subcommand)]
enum FeaturesCommand {
    /// Learn per-feature mean and standard deviation and write them into a config file.
    Learn(LearnArgs),
    /// Per-class mean ± std of each feature, and AUC / Fisher ratio of one class against others.
    Separation(SeparationArgs),
}

#[derive(Debug, Args)]
#[command(after_help = "Example:\n  \
    lidartrack features learn --segments ../shared/data/objects/lidarnet --unit-m 0.2 \\\n    \
    --out lidartrack.toml\n\nThe file named by --out is updated if it exists (other sections are \
    kept), created otherwise.")]
struct LearnArgs {
    /// Folder of `<Class>/*.csv` segment files.
    #[arg(long, value_name = "DIR")]
    segments: PathBuf,
    /// Metres per coordinate unit of the CSVs (LiDARNet: about 0.2).
    #[arg(long, default_value_t = 1.0, value_parser = super::positive)]
    unit_m: f64,
    /// Config file to write the normaliser into.
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
}

#[derive(Debug, Args)]
#[command(after_help = "Example:\n  \
    lidartrack features separation --segments ../shared/data/objects/lidarnet --unit-m 0.2 \\\n    \
    --positive Pedestrian --negative Trunk,Bush")]
struct SeparationArgs {
    /// Folder of `<Class>/*.csv` segment files.
    #[arg(long, value_name = "DIR")]
    segments: PathBuf,
    /// Metres per coordinate unit of the CSVs.
    #[arg(long, default_value_t = 1.0, value_parser = super::positive)]
    unit_m: f64,
    /// The positive class (folder name).
    #[arg(long, default_value = "Pedestrian")]
    positive: String,
    /// The negative classes, comma separated.
    #[arg(long, value_delimiter = ',', default_value = "Trunk,Bush")]
    negative: Vec<String>,
}

pub fn run(args: FeaturesArgs) -> anyhow::Result<()> {
    match args.what {
        FeaturesCommand::Learn(a) => learn(a),
        FeaturesCommand::Separation(a) => separation_table(a),
    }
}

fn features_by_class(
    root: &std::path::Path,
    unit_m: f64,
) -> anyhow::Result<Vec<(String, FeatureVector)>> {
    let files = read_segment_folder(root, unit_m)?;
    let mut ex = FeatureExtractor::new();
    files
        .into_iter()
        .map(|f| {
            let v = ex.compute(f.points.iter().copied()).features;
            // A degenerate segment (too few or collinear points) gives a NaN feature, which
            // would turn the normaliser's mean into NaN.
            if let Some(k) = v.iter().position(|x| !x.is_finite()) {
                anyhow::bail!(
                    "{}: feature f{} is {} ({} points: too few or degenerate for the features)",
                    f.path.display(),
                    k + 1,
                    v[k],
                    f.points.len()
                );
            }
            Ok((f.class, v))
        })
        .collect()
}

fn learn(args: LearnArgs) -> anyhow::Result<()> {
    let feats = features_by_class(&args.segments, args.unit_m)?;
    let all: Vec<FeatureVector> = feats.iter().map(|(_, f)| *f).collect();
    let norm = Normaliser::learn(&all)?;
    let mut cfg = if args.out.exists() {
        Config::from_file(&args.out)?
    } else {
        Config::default()
    };
    cfg.detection.normaliser_mean = norm.mean;
    cfg.detection.normaliser_std = norm.std;
    let text = cfg.to_documented_toml()?;
    std::fs::write(&args.out, text).with_context(|| format!("writing {}", args.out.display()))?;
    eprintln!(
        "learned from {} segments in {} ({} m per unit), written to {}",
        all.len(),
        args.segments.display(),
        args.unit_m,
        args.out.display()
    );
    println!("| feature | mean | std |\n|---|---|---|");
    for (k, name) in FEATURE_NAMES.iter().enumerate() {
        println!("| {name} | {:.6e} | {:.6e} |", norm.mean[k], norm.std[k]);
    }
    Ok(())
}

fn separation_table(args: SeparationArgs) -> anyhow::Result<()> {
    let feats = features_by_class(&args.segments, args.unit_m)?;
    let mut classes: Vec<String> = feats.iter().map(|(c, _)| c.clone()).collect();
    classes.dedup();
    if !classes.contains(&args.positive) {
        anyhow::bail!("class '{}' not among {:?}", args.positive, classes);
    }
    let count = |c: &str| feats.iter().filter(|(k, _)| k == c).count();
    print!("| feature |");
    for c in &classes {
        print!(" {c} (n={}) |", count(c));
    }
    println!(
        " AUC {} vs {} | Fisher ratio |",
        args.positive,
        args.negative.join("+")
    );
    println!("|---|{}---|---|", "---|".repeat(classes.len()));
    for k in 0..8 {
        print!("| f{} {} |", k + 1, FEATURE_NAMES[k]);
        for c in &classes {
            let v: Vec<f64> = feats
                .iter()
                .filter(|(x, _)| x == c)
                .map(|(_, f)| f[k])
                .collect();
            let (m, s) = mean_std(&v);
            print!(" {} ± {} |", fmt(m), fmt(s));
        }
        let pos: Vec<f64> = feats
            .iter()
            .filter(|(c, _)| *c == args.positive)
            .map(|(_, f)| f[k])
            .collect();
        let neg: Vec<f64> = feats
            .iter()
            .filter(|(c, _)| args.negative.contains(c))
            .map(|(_, f)| f[k])
            .collect();
        if neg.is_empty() {
            anyhow::bail!("no segments of the negative classes {:?}", args.negative);
        }
        let s = separation(&pos, &neg);
        println!(" {:.3} | {:.3} |", s.auc, s.fisher);
    }
    Ok(())
}

fn fmt(v: f64) -> String {
    if v.abs() >= 1000.0 || (v != 0.0 && v.abs() < 0.01) {
        format!("{v:.3e}")
    } else {
        format!("{v:.3}")
    }
}
