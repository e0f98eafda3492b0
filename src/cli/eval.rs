//! `lidartrack eval`: reads ground truth and tracks (`frame,id,x,y` CSV), prints the metrics as a
//! table or as one JSON object.

use std::path::PathBuf;

use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::Args;
use lidartrack::eval::{self, HotaSimilarity, Metrics, MetricsOptions};

#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  lidartrack eval --gt out/sim/ground_truth.csv --tracks out/run/tracks.csv\n  \
                        lidartrack eval --gt gt.csv --tracks tracks.csv --max-dist 2.0 --json\n\n\
Both CSV files need a header naming frame,id,x,y or frame,id,x_m,y_m (extra columns are\n\
ignored); x, y in metres. A simulation's ground_truth.csv holds every person, seen or not\n\
(`run` on the simulation folder scores only those seen, in metrics.json).\n\
Definitions of every metric: docs/evaluation.md."
)]
pub struct EvalArgs {
    /// Ground truth CSV (frame,id,x,y; metres).
    #[arg(long, value_name = "GT.csv")]
    gt: PathBuf,
    /// Tracker output CSV (frame,id,x,y; metres).
    #[arg(long, value_name = "TRACKS.csv")]
    tracks: PathBuf,
    /// Matching distance on the ground plane, metres (pairs match iff d <= max-dist).
    #[arg(long, default_value_t = 1.0, value_name = "METRES")]
    max_dist: f64,
    /// Scale of HOTA's similarity: half, sim = max(0, 1 - d / (2·max_dist)) (TrackEval MOT-3D,
    /// kitti-score's CLI); full, sim = max(0, 1 - d / max_dist)
    #[arg(long, default_value = "half", value_name = "SIM",
          value_parser = PossibleValuesParser::new(HotaSimilarity::NAMES).try_map(|s| s.parse::<HotaSimilarity>()))]
    hota_sim: HotaSimilarity,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

pub fn run(args: EvalArgs) -> anyhow::Result<()> {
    let gt = eval::csv::read_truth(&args.gt)?;
    let tracks = eval::csv::read_rows(&args.tracks)?;
    let opts = MetricsOptions {
        max_dist_m: args.max_dist,
        hota_similarity: args.hota_sim,
    };
    let m = eval::evaluate(&gt, &tracks, &opts)?;
    if args.json {
        println!("{}", serde_json::to_string(&m)?);
    } else {
        print!("{}", table(&m));
    }
    Ok(())
}

/// A two-column table: metric and value (ratios in percent, MOTP in metres).
pub fn table(m: &Metrics) -> String {
    let pct = |v: f64| format!("{:.2} %", 100.0 * v);
    let rows: Vec<(&str, String)> = vec![
        ("MOTA", pct(m.mota)),
        ("MOTP (m)", format!("{:.3}", m.motp)),
        ("IDF1", pct(m.idf1)),
        ("IDP", pct(m.idp)),
        ("IDR", pct(m.idr)),
        ("ID switches", m.idsw.to_string()),
        ("fragmentations", m.frag.to_string()),
        ("MT / PT / ML", format!("{} / {} / {}", m.mt, m.pt, m.ml)),
        ("FP", m.fp.to_string()),
        ("FN", m.fn_.to_string()),
        ("HOTA", pct(m.hota)),
        ("DetA", pct(m.deta)),
        ("AssA", pct(m.assa)),
        ("LocA", pct(m.loca)),
        ("frames", m.num_frames.to_string()),
        ("GT rows / ids", format!("{} / {}", m.gt, m.gt_ids)),
        ("track rows / ids", format!("{} / {}", m.hyp, m.hyp_ids)),
        ("gate (m)", format!("{}", m.max_dist_m)),
    ];
    let mut out = String::new();
    for (k, v) in rows {
        out.push_str(&format!("{k:<18} {v:>14}\n"));
    }
    out
}
