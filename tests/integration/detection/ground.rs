//! Ground removal measured on the simulator's labelled points (`sim` module): the paper-crossing
//! scenario on flat, sloped and undulating terrain. Prints ground precision and recall and the
//! fraction of each person's points wrongly removed as ground, and asserts bounds on them.
//! Reproduce the figures: `cargo test --release --test detect_ground -- --nocapture`.

use lidartrack::detect::{DetectionConfig, GroundFilter, GroundParams};
use lidartrack::sim::{Label, Scenario, Simulator};

fn params(cfg: &DetectionConfig) -> GroundParams {
    GroundParams {
        sector_deg: cfg.ground_sector_deg,
        max_slope_deg: cfg.ground_max_slope_deg,
        height_tolerance_m: cfg.ground_height_tolerance_m,
        slope_run_cap_m: cfg.ground_slope_run_cap_m,
    }
}

#[test]
fn ground_precision_recall_and_people_kept_on_simulated_terrain() {
    let cfg = DetectionConfig::default();
    let base = Scenario::builtin("paper-crossing").expect("built-in scenario");
    let mut filter = GroundFilter::new();
    let mut flags = vec![];
    println!("| terrain | frames | ground precision | ground recall | person points removed (mean / worst person-frame) | static-object points removed |");
    println!("|---|---|---|---|---|---|");
    for (name, slope_x, slope_y, amp) in [
        ("flat", 0.0, 0.0, 0.0),
        ("sloped 5% / 3%", 0.05, 0.03, 0.0),
        ("undulating ±0.3 m, λ 20 m", 0.0, 0.0, 0.3),
    ] {
        let mut sc = base.clone();
        sc.ground.slope_x = slope_x;
        sc.ground.slope_y = slope_y;
        sc.ground.amplitude_m = amp;
        let mut sim = Simulator::new(&sc, 7).expect("simulator");
        let frames: Vec<usize> = (0..sim.num_frames()).step_by(25).take(8).collect();
        let (mut tp, mut fp, mut fneg) = (0usize, 0usize, 0usize);
        let (mut static_total, mut static_removed) = (0usize, 0usize);
        let mut person_fracs = vec![];
        for &f in &frames {
            let frame = sim.frame(f);
            filter.classify(&frame.scan.points, &params(&cfg), &mut flags);
            let mut people: std::collections::BTreeMap<u32, (usize, usize)> = Default::default();
            for (label, &g) in frame.labels.iter().zip(&flags) {
                match label {
                    Label::Ground => {
                        if g {
                            tp += 1
                        } else {
                            fneg += 1
                        }
                    }
                    Label::Person(id) => {
                        let e = people.entry(*id).or_default();
                        e.0 += 1;
                        if g {
                            e.1 += 1;
                            fp += 1;
                        }
                    }
                    Label::Static(_) => {
                        static_total += 1;
                        if g {
                            static_removed += 1;
                            fp += 1;
                        }
                    }
                }
            }
            for (_, (n, removed)) in people {
                if n >= 20 {
                    person_fracs.push(removed as f64 / n as f64);
                }
            }
        }
        let precision = tp as f64 / (tp + fp) as f64;
        let recall = tp as f64 / (tp + fneg) as f64;
        let mean = person_fracs.iter().sum::<f64>() / person_fracs.len().max(1) as f64;
        let worst = person_fracs.iter().copied().fold(0.0, f64::max);
        let stat = static_removed as f64 / static_total.max(1) as f64;
        println!(
            "| {name} | {} | {precision:.4} | {recall:.4} | {:.2}% / {:.2}% | {:.2}% |",
            frames.len(),
            mean * 100.0,
            worst * 100.0,
            stat * 100.0
        );
        assert!(!person_fracs.is_empty(), "{name}: no person seen");
        assert!(precision > 0.97, "{name}: precision {precision}");
        assert!(recall > 0.95, "{name}: recall {recall}");
        assert!(mean < 0.15, "{name}: {mean} of person points removed");
    }
}
