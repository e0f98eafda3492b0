//! Re-segmentation time per frame in the `crowd` scenario (20 people, HDL-32E), against
//! detection of the same frames as the reference of the same run (quote the ratio: this
//! machine's speed varies). The frames are perceived once with the tracker of the default
//! configuration and re-segmentation off; each frame's claims are that tracker's predictions
//! for it, so the bench splits what a running tracker would ask to be split. `feedback` is the
//! whole per-tracker stage of the pipeline (re-segmentation, the parts classified again and
//! refused unless each is a person, the observations rebuilt).
//! `cargo bench --bench resegment`.

use criterion::{criterion_group, criterion_main, Criterion};
use lidartrack::classify::ClassProbs;
use lidartrack::config::Config;
use lidartrack::detect::Detector;
use lidartrack::detect::Segment;
use lidartrack::pipeline::{Feedback, Perceived, Pipeline};
use lidartrack::resegment::{Resegmenter, SegmentLimits};
use lidartrack::sim::sim_source::SimSource;
use lidartrack::sim::Scenario;
use lidartrack::source::ScanSource;
use lidartrack::track::{Observation, Tracker};
use lidartrack::types::{Point, Pose, Scan};

struct Recorded {
    scan: Scan,
    points: Vec<Point>,
    segments: Vec<Segment>,
    classes: Vec<ClassProbs>,
    claims: Vec<[f64; 2]>,
    /// What the pipeline's feedback stage is given: the tracker before this scan, the scan's
    /// ego pose, observations and ground mask.
    tracker: Tracker,
    ego: Pose,
    observations: Vec<Observation>,
    ground: Vec<bool>,
}

fn record(cfg: &Config) -> Vec<Recorded> {
    let scenario = Scenario::builtin("crowd").unwrap();
    let mut source = SimSource::spawn(&scenario, 1, Some(120)).unwrap();
    let mut off = cfg.clone();
    off.resegmentation.enabled = false;
    let mut pipeline = Pipeline::new(&off).unwrap();
    let mut out = Vec::new();
    let mut world = Vec::new();
    while let Some(scan) = source.next_scan() {
        let mut scan = scan.unwrap();
        let Some(poses) = source.live_poses() else {
            continue;
        };
        world.clear();
        let tracker = pipeline.tracker().clone();
        tracker.predicted_positions(scan.timestamp_s, &mut world);
        let frame = pipeline.process(&mut scan, &poses).unwrap();
        let claims = world
            .iter()
            .map(|&[x, y]| {
                let (xv, yv) = frame.ego.world_to_vehicle(x, y);
                [xv - cfg.sensor.offset_x_m, yv - cfg.sensor.offset_y_m]
            })
            .collect();
        let (segments, classes) = (frame.segments.to_vec(), frame.classes.to_vec());
        let (ego, observations) = (frame.ego, frame.observations.to_vec());
        let ground = pipeline
            .perception()
            .map(|p| p.detector().ground_mask().to_vec())
            .unwrap_or_default();
        out.push(Recorded {
            points: scan.points.clone(),
            scan,
            segments,
            classes,
            claims,
            tracker,
            ego,
            observations,
            ground,
        });
    }
    out
}

fn bench(c: &mut Criterion) {
    let cfg = Config::default();
    let frames = record(&cfg);
    let limits = SegmentLimits {
        min_points: cfg.detection.min_points,
        min_layers: cfg.detection.min_layers,
    };
    let mut r = Resegmenter::new(&cfg.resegmentation, limits).unwrap();
    let mut group = c.benchmark_group("crowd_frame");
    let mut i = 0;
    group.bench_function("resegment", |b| {
        b.iter(|| {
            let f = &frames[i % frames.len()];
            i += 1;
            r.resegment(&f.points, &f.segments, &f.classes, &f.claims)
                .len()
        })
    });
    // The reference: detection of the same frames (ground, clustering, segments, features).
    let mut detector = Detector::new(&cfg.detection).unwrap();
    let mut j = 0;
    group.bench_function("detect", |b| {
        b.iter(|| {
            let f = &frames[j % frames.len()];
            j += 1;
            detector.detect(&f.scan).unwrap().len()
        })
    });
    // What the pipeline spends per tracker: re-segmentation with the tracker's own claims, the
    // parts classified again and refused unless each is a person, the observations rebuilt.
    let mut feedback = Feedback::of(&cfg).unwrap().unwrap();
    let mut l = 0;
    group.bench_function("feedback", |b| {
        b.iter(|| {
            let f = &frames[l % frames.len()];
            l += 1;
            let perceived = Perceived {
                ego: f.ego,
                segments: &f.segments,
                observations: &f.observations,
                classes: &f.classes,
                motion: None,
                ground_mask: &f.ground,
            };
            feedback.apply(&f.tracker, f.scan.timestamp_s, &f.points, &perceived);
            feedback.observations().len()
        })
    });
    let kept = feedback.stats();
    eprintln!(
        "feedback, {} frames: {} split by tracks, {} by shape, {} undone by the classifier",
        frames.len(),
        kept.split_tracked,
        kept.split_untracked,
        kept.undone
    );
    let splits = r.stats();
    eprintln!(
        "crowd, {} frames: {} candidates looked at, {} split by tracks, {} by shape, {} refused",
        frames.len(),
        splits.candidates,
        splits.split_tracked,
        splits.split_untracked,
        splits.refused
    );
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = bench
}
criterion_main!(benches);
