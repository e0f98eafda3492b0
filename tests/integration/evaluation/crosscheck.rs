//! Cross-check of `lidartrack::eval` against the independent references: py-motmetrics 1.4.0
//! (CLEAR-MOT, identity) and TrackEval 1.3.0 (HOTA) through `tests/py/eval_reference.py`, and
//! kitti-score's `mot_oracle.py` when the shared data (and so `../tools`) is there. Hand-made
//! cases for each event type, then a seeded random noisy tracking case with swaps, gaps and
//! false tracks. Numbers must agree to 1e-6.

use std::path::{Path, PathBuf};
use std::process::Command;

use lidartrack::eval::{self, HotaSimilarity, Metrics, MetricsOptions, Row};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde_json::Value;

const TOL: f64 = 1e-6;

fn row(frame: i64, id: i64, x_m: f64, y_m: f64) -> Row {
    Row {
        frame,
        id,
        x_m,
        y_m,
    }
}

fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/py/eval_reference.py")
}

fn run_json(cmd: &mut Command) -> Value {
    let out = cmd.output().expect("start python");
    assert!(
        out.status.success(),
        "{cmd:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("reference prints JSON")
}

/// One evaluation to cross-check.
struct Case<'a> {
    name: String,
    gt: &'a [Row],
    hyp: &'a [Row],
    opts: MetricsOptions,
}

/// Writes every case's inputs, reads them back with our reader (so both sides see the same
/// numbers), evaluates them, and runs the references on all cases in one Python process
/// (`oracle`: kitti-score's folder, to run `mot_oracle.evaluate` too).
/// Returns (our metrics, reference JSON, GT path, HYP path) per case.
fn run_cases(
    py: &Path,
    dir: &Path,
    cases: &[Case],
    oracle: Option<&Path>,
) -> Vec<(Metrics, Value, PathBuf, PathBuf)> {
    let mut manifest = Vec::new();
    let mut ours = Vec::new();
    for (k, c) in cases.iter().enumerate() {
        let g = dir.join(format!("{k}_gt.csv"));
        let h = dir.join(format!("{k}_hyp.csv"));
        eval::csv::write_rows(&g, c.gt).unwrap();
        eval::csv::write_rows(&h, c.hyp).unwrap();
        let gt = eval::csv::read_rows(&g).unwrap();
        let hyp = eval::csv::read_rows(&h).unwrap();
        ours.push((
            eval::evaluate(&gt, &hyp, &c.opts).unwrap(),
            g.clone(),
            h.clone(),
        ));
        manifest.push(serde_json::json!({
            "gt": g, "hyp": h, "max_dist": c.opts.max_dist_m,
            "zero_dist": c.opts.hota_similarity.zero_distance_m(c.opts.max_dist_m),
        }));
    }
    let mpath = dir.join("cases.json");
    std::fs::write(&mpath, serde_json::to_vec(&manifest).unwrap()).unwrap();
    let mut cmd = Command::new(py);
    cmd.arg(script()).arg(&mpath);
    if let Some(o) = oracle {
        cmd.arg(o);
    }
    let refs = run_json(&mut cmd);
    let refs = refs.as_array().expect("a list").clone();
    assert_eq!(refs.len(), cases.len());
    ours.into_iter()
        .zip(refs)
        .map(|((m, g, h), r)| (m, r, g, h))
        .collect()
}

fn close(name: &str, key: &str, ours: f64, theirs: &Value) {
    match theirs.as_f64() {
        Some(t) => assert!(
            (ours - t).abs() <= TOL,
            "{name}: {key}: ours {ours}, reference {t}"
        ),
        None => assert!(
            !ours.is_finite(),
            "{name}: {key}: ours {ours}, reference {theirs}"
        ),
    }
}

fn exact(name: &str, key: &str, ours: u64, theirs: &Value) {
    assert_eq!(
        Some(ours),
        theirs.as_u64(),
        "{name}: {key}: ours {ours}, reference {theirs}"
    );
}

/// Every metric of ours against motmetrics (CLEAR, identity) and TrackEval (HOTA).
fn compare(name: &str, m: &Metrics, r: &Value) {
    let mm = &r["motmetrics"];
    for (k, v) in [
        ("mota", m.mota),
        ("motp", m.motp),
        ("idf1", m.idf1),
        ("idp", m.idp),
        ("idr", m.idr),
    ] {
        close(name, k, v, &mm[k]);
    }
    for (k, v) in [
        ("idsw", m.idsw),
        ("frag", m.frag),
        ("mt", m.mt),
        ("pt", m.pt),
        ("ml", m.ml),
        ("fp", m.fp),
        ("fn", m.fn_),
        ("num_frames", m.num_frames),
        ("gt", m.gt),
        ("gt_ids", m.gt_ids),
        ("hyp", m.hyp),
        ("tp", m.tp),
        ("idtp", m.idtp),
    ] {
        exact(name, k, v, &mm[k]);
    }
    let h = &r["hota"];
    for (k, v) in [
        ("hota", m.hota),
        ("deta", m.deta),
        ("assa", m.assa),
        ("loca", m.loca),
    ] {
        close(name, k, v, &h[k]);
    }
}

/// Two people walking along x, 3 m apart, for `n` frames.
fn two_walkers(n: i64) -> Vec<Row> {
    (0..n)
        .flat_map(|t| {
            let x = 0.5 * t as f64;
            [row(t, 1, x, 0.0), row(t, 2, x, 3.0)]
        })
        .collect()
}

/// Hand-made cases: (name, gt, hyp). Offsets differ per object so no assignment has ties.
fn hand_cases() -> Vec<(&'static str, Vec<Row>, Vec<Row>)> {
    let mut cases = Vec::new();

    // One ID switch: object 1's track changes id at frame 4.
    let gt = two_walkers(8);
    let hyp: Vec<Row> = gt
        .iter()
        .map(|r| {
            let id = match (r.id, r.frame) {
                (1, f) if f < 4 => 10,
                (1, _) => 11,
                _ => 20,
            };
            row(r.frame, id, r.x_m + 0.13, r.y_m + 0.07 * r.id as f64)
        })
        .collect();
    cases.push(("id_switch", gt, hyp));

    // Fragmentation: object 2 is missed in frames 3 and 4, then tracked again (same id);
    // object 1 is missed only at the end (no fragmentation: the gap is not closed).
    let gt = two_walkers(9);
    let hyp: Vec<Row> = gt
        .iter()
        .filter(|r| !((r.id == 2 && (3..=4).contains(&r.frame)) || (r.id == 1 && r.frame >= 7)))
        .map(|r| row(r.frame, r.id + 30, r.x_m - 0.21, r.y_m + 0.11))
        .collect();
    cases.push(("fragmentation", gt, hyp));

    // A false track: a hypothesis 1.6 m off object 1 for five frames, and a track far away.
    let gt = two_walkers(6);
    let mut hyp: Vec<Row> = gt
        .iter()
        .map(|r| row(r.frame, r.id, r.x_m + 0.05 * r.id as f64, r.y_m))
        .collect();
    for t in 1..6 {
        hyp.push(row(t, 77, 0.5 * t as f64, -1.6));
        hyp.push(row(t, 78, 40.0 + t as f64, 40.0));
    }
    cases.push(("false_track", gt, hyp));

    // Empty frames: no tracker output in frame 2, no ground truth in frame 5 (one hypothesis),
    // and frame 6 has neither (so it is not a frame at all).
    let mut gt = two_walkers(5);
    gt.push(row(7, 1, 3.5, 0.0));
    let mut hyp: Vec<Row> = gt
        .iter()
        .filter(|r| r.frame != 2)
        .map(|r| row(r.frame, r.id + 5, r.x_m + 0.3, r.y_m - 0.02 * r.id as f64))
        .collect();
    hyp.push(row(5, 99, 2.5, 0.0));
    cases.push(("empty_frame", gt, hyp));

    // GT ids that reappear after leaving the scene (frames 3..5 unlabelled, while a third
    // object, id 3, stays): object 1 is picked up again by its old track, object 2 by a new one.
    let gt: Vec<Row> = two_walkers(10)
        .into_iter()
        .filter(|r| !(3..=5).contains(&r.frame))
        .chain((0..10).map(|t| row(t, 3, -20.0, 0.4 * t as f64)))
        .collect();
    let hyp: Vec<Row> = gt
        .iter()
        .map(|r| {
            let id = if r.id == 2 && r.frame > 5 {
                21
            } else {
                r.id + 10
            };
            row(r.frame, id, r.x_m + 0.17, r.y_m + 0.09 * r.id as f64)
        })
        .collect();
    cases.push(("reappearing_gt", gt, hyp));

    // MT's boundary: object 1 matched in exactly 4 of 5 frames (80 %), object 2 in 1 of 5 (20 %).
    let gt = two_walkers(5);
    let hyp: Vec<Row> = gt
        .iter()
        .filter(|r| (r.id == 1 && r.frame != 2) || (r.id == 2 && r.frame == 0))
        .map(|r| row(r.frame, r.id, r.x_m + 0.1, r.y_m + 0.05 * r.id as f64))
        .collect();
    cases.push(("mt_boundary", gt, hyp));

    // A crossing with a swap: the tracks exchange objects at frame 4 while both are within
    // the gate of both (motmetrics keeps the old pairs there), then diverge (switches).
    let gt: Vec<Row> = (0..7)
        .flat_map(|t| {
            let x = t as f64 * 0.6;
            let y = (t as f64 - 3.5) * 0.3;
            [row(t, 1, x, y), row(t, 2, x, -y)]
        })
        .collect();
    let hyp: Vec<Row> = gt
        .iter()
        .map(|r| {
            // From frame 4 on, each track sits on the other object.
            let id = if r.frame < 4 { r.id } else { 3 - r.id };
            row(r.frame, id + 40, r.x_m + 0.04 * id as f64, r.y_m + 0.01)
        })
        .collect();
    cases.push(("swap", gt, hyp));
    cases
}

/// The events each hand-made case was built to contain, so the cases cannot silently drift.
#[test]
fn hand_made_cases_contain_their_events() {
    let o = MetricsOptions::default();
    let by_name: std::collections::HashMap<_, _> = hand_cases()
        .into_iter()
        .map(|(n, g, h)| (n, eval::evaluate(&g, &h, &o).unwrap()))
        .collect();
    assert_eq!(by_name["id_switch"].idsw, 1);
    assert_eq!(by_name["fragmentation"].frag, 1);
    assert_eq!(by_name["fragmentation"].fn_, 4);
    assert_eq!(by_name["false_track"].fp, 10);
    assert_eq!(by_name["empty_frame"].num_frames, 7);
    assert_eq!(
        (
            by_name["reappearing_gt"].idsw,
            by_name["reappearing_gt"].frag
        ),
        (1, 0)
    );
    assert_eq!(
        (by_name["mt_boundary"].mt, by_name["mt_boundary"].pt),
        (1, 1)
    );
    assert_eq!(by_name["swap"].idsw, 2);
}

/// A seeded noisy tracker over moving objects: position noise (some beyond the gate), missed
/// frames, GT ids that leave and return, identity changes, swaps between objects, false tracks.
fn random_case(seed: u64, frames: i64, objects: usize) -> (Vec<Row>, Vec<Row>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, 0.3).unwrap();
    let mut gt = Vec::new();
    let mut hyp = Vec::new();
    let mut next_hyp_id = 100i64;
    // hyp id currently assigned to each object, per frame (to allow swaps later).
    let mut hyp_of: Vec<Vec<Option<i64>>> = vec![vec![None; frames as usize]; objects];
    let mut pos: Vec<Vec<Option<(f64, f64)>>> = vec![vec![None; frames as usize]; objects];
    for (o, (hyp_o, pos_o)) in hyp_of.iter_mut().zip(pos.iter_mut()).enumerate() {
        let start = rng.gen_range(0..frames / 2);
        let len = rng.gen_range(frames / 4..frames);
        let end = (start + len).min(frames);
        let (mut x, mut y) = (rng.gen_range(-15.0..15.0), rng.gen_range(-15.0..15.0));
        let (vx, vy) = (rng.gen_range(-0.4..0.4), rng.gen_range(-0.4..0.4));
        let gap = if rng.gen_bool(0.3) {
            let a = rng.gen_range(start..end);
            a..(a + rng.gen_range(2..6))
        } else {
            0..0
        };
        let mut id = next_hyp_id;
        next_hyp_id += 1;
        for t in start..end {
            x += vx + 0.05 * noise.sample(&mut rng);
            y += vy + 0.05 * noise.sample(&mut rng);
            if gap.contains(&t) {
                continue;
            }
            gt.push(row(t, o as i64 + 1, x, y));
            pos_o[t as usize] = Some((x, y));
            if rng.gen_bool(0.03) {
                id = next_hyp_id; // the tracker loses the object and starts a new track
                next_hyp_id += 1;
            }
            if !rng.gen_bool(0.1) {
                hyp_o[t as usize] = Some(id);
            }
        }
    }
    // Swaps: two objects exchange their tracks from frame k on.
    for _ in 0..objects / 3 {
        let a = rng.gen_range(0..objects);
        let b = rng.gen_range(0..objects);
        let k = rng.gen_range(0..frames) as usize;
        if a == b {
            continue;
        }
        let (lo, hi) = (a.min(b), a.max(b));
        let (head, tail) = hyp_of.split_at_mut(hi);
        for (ha, hb) in head[lo][k..].iter_mut().zip(&mut tail[0][k..]) {
            if ha.is_some() && hb.is_some() {
                std::mem::swap(ha, hb);
            }
        }
    }
    for t in 0..frames as usize {
        for o in 0..objects {
            if let (Some(id), Some((x, y))) = (hyp_of[o][t], pos[o][t]) {
                let sigma = if rng.gen_bool(0.05) { 3.0 } else { 1.0 };
                hyp.push(row(
                    t as i64,
                    id,
                    x + sigma * noise.sample(&mut rng),
                    y + sigma * noise.sample(&mut rng),
                ));
            }
        }
    }
    // False tracks.
    for _ in 0..objects / 2 {
        let id = next_hyp_id;
        next_hyp_id += 1;
        let start = rng.gen_range(0..frames);
        let (mut x, mut y) = (rng.gen_range(-15.0..15.0), rng.gen_range(-15.0..15.0));
        for t in start..(start + rng.gen_range(3..20)).min(frames) {
            x += 0.3 * noise.sample(&mut rng);
            y += 0.3 * noise.sample(&mut rng);
            hyp.push(row(t, id, x, y));
        }
    }
    hyp.sort_by_key(|r| r.frame);
    (gt, hyp)
}

/// kitti-score's folder when the shared data is there (its `tools/` sits beside `data/`).
fn oracle_dir(test: &str) -> Option<PathBuf> {
    let data = crate::common::data_dir(test)?;
    let d = data.join("../tools/kitti-score");
    assert!(
        d.join("mot_oracle.py").exists(),
        "{} is missing",
        d.display()
    );
    Some(d)
}

/// Ours against `mot_oracle.evaluate` (issue 8's scoring rule), key by key.
fn compare_oracle(name: &str, m: &Metrics, r: &Value) {
    let n = format!("mot_oracle {name}");
    for (k, v) in [
        ("MOTA", m.mota),
        ("MOTP", m.motp),
        ("IDF1", m.idf1),
        ("IDP", m.idp),
        ("IDR", m.idr),
        ("HOTA", m.hota),
    ] {
        close(&n, k, v, &r[k]);
    }
    for (k, v) in [
        ("IDSW", m.idsw),
        ("Frag", m.frag),
        ("MT", m.mt),
        ("PT", m.pt),
        ("ML", m.ml),
        ("FP", m.fp),
        ("FN", m.fn_),
        ("TP", m.tp),
        ("GT", m.gt),
        ("num_frames", m.num_frames),
    ] {
        exact(&n, k, v, &r[k]);
    }
    for (k, v) in [("DetA", m.deta), ("AssA", m.assa), ("LocA", m.loca)] {
        close(&n, k, v, &r["trackeval"][k]);
    }
}

#[test]
fn hand_made_cases_match_motmetrics_trackeval_and_oracle() {
    let Some(py) = crate::common::python("eval_crosscheck hand cases") else {
        return;
    };
    let oracle = oracle_dir("eval_crosscheck hand cases (mot_oracle part)");
    let dir = tempfile::tempdir().unwrap();
    let hand = hand_cases();
    let mut cases = Vec::new();
    for (name, gt, hyp) in &hand {
        for (max_dist_m, sim) in [
            (1.0, HotaSimilarity::Half),
            (1.0, HotaSimilarity::Full),
            (2.0, HotaSimilarity::Half),
        ] {
            cases.push(Case {
                name: format!("{name} {max_dist_m} {sim:?}"),
                gt,
                hyp,
                opts: MetricsOptions {
                    max_dist_m,
                    hota_similarity: sim,
                },
            });
        }
    }
    let results = run_cases(&py, dir.path(), &cases, oracle.as_deref());
    for (c, (m, r, _, _)) in cases.iter().zip(&results) {
        compare(&c.name, m, r);
        if oracle.is_some() {
            compare_oracle(&c.name, m, &r["oracle"]);
        }
        // Where TrackEval's CLEAR agrees with motmetrics by definition, it agrees in number.
        if c.opts.max_dist_m == 1.0 && c.opts.hota_similarity == HotaSimilarity::Half {
            let te = &r["trackeval_clear"];
            exact(&c.name, "te.fp", m.fp, &te["fp"]);
            exact(&c.name, "te.fn", m.fn_, &te["fn"]);
            exact(&c.name, "te.idsw", m.idsw, &te["idsw"]);
            exact(&c.name, "te.idtp", m.idtp, &te["idtp"]);
            close(&c.name, "te.motp_m", m.motp, &te["motp_m"]);
        }
    }
    // Where TrackEval's CLEAR differs by definition (docs/evaluation.md); ours follow motmetrics.
    let get = |n: &str| {
        let k = cases
            .iter()
            .position(|c| c.name == format!("{n} 1 Half"))
            .unwrap();
        (&results[k].0, &results[k].1["trackeval_clear"])
    };
    // MT: > 80 % in TrackEval, >= 80 % in motmetrics.
    let (m, te) = get("mt_boundary");
    assert_eq!((m.mt, te["mt"].as_u64()), (1, Some(0)));
    // A GT id that leaves and comes back starts a new tracked stretch in TrackEval (one
    // fragmentation per object), not in motmetrics.
    let (m, te) = get("reappearing_gt");
    assert_eq!((m.frag, te["frag"].as_u64()), (0, Some(2)));
}

#[test]
fn random_noisy_tracking_matches_references() {
    let Some(py) = crate::common::python("eval_crosscheck random") else {
        return;
    };
    let oracle = oracle_dir("eval_crosscheck random (mot_oracle part)");
    let dir = tempfile::tempdir().unwrap();
    let setups = [
        (7u64, 1.0, HotaSimilarity::Half),
        (8, 1.0, HotaSimilarity::Full),
        (9, 2.0, HotaSimilarity::Half),
    ];
    let data: Vec<(Vec<Row>, Vec<Row>)> =
        setups.iter().map(|s| random_case(s.0, 120, 24)).collect();
    let cases: Vec<Case> = setups
        .iter()
        .zip(&data)
        .map(|(s, (gt, hyp))| Case {
            name: format!("random seed {}", s.0),
            gt,
            hyp,
            opts: MetricsOptions {
                max_dist_m: s.1,
                hota_similarity: s.2,
            },
        })
        .collect();
    let results = run_cases(&py, dir.path(), &cases, oracle.as_deref());
    for (c, (m, r, _, _)) in cases.iter().zip(&results) {
        // The case must exercise every kind of event.
        assert!(
            m.idsw >= 3 && m.frag >= 3 && m.fp >= 20 && m.fn_ >= 20 && m.mt >= 1,
            "{m:?}"
        );
        compare(&c.name, m, r);
        if oracle.is_some() {
            compare_oracle(&c.name, m, &r["oracle"]);
        }
    }
}

/// `mot_oracle.py` run from its command line, as issue 8 scores: its default HOTA scale is
/// `Z = 2·max_dist` (its README; its docstring says `Z = max_dist`), i.e. our `Half`.
#[test]
fn kitti_score_command_line_default_is_half() {
    let Some(tools) = oracle_dir("eval_crosscheck mot_oracle command line") else {
        return;
    };
    let Some(py) = crate::common::python("eval_crosscheck mot_oracle command line") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (gt, hyp) = random_case(11, 60, 10);
    let g = dir.path().join("gt.csv");
    let h = dir.path().join("hyp.csv");
    eval::csv::write_rows(&g, &gt).unwrap();
    eval::csv::write_rows(&h, &hyp).unwrap();
    let (gt, hyp) = (
        eval::csv::read_rows(&g).unwrap(),
        eval::csv::read_rows(&h).unwrap(),
    );
    let r = run_json(
        Command::new(py)
            .arg(tools.join("mot_oracle.py"))
            .arg(&g)
            .arg(&h)
            .args(["--max-dist", "1.0"]),
    );
    let half = eval::evaluate(&gt, &hyp, &MetricsOptions::default()).unwrap();
    let full = eval::evaluate(
        &gt,
        &hyp,
        &MetricsOptions {
            max_dist_m: 1.0,
            hota_similarity: HotaSimilarity::Full,
        },
    )
    .unwrap();
    compare_oracle("command line", &half, &r);
    assert!(
        (half.hota - full.hota).abs() > 0.01,
        "the two scales must differ here"
    );
}
