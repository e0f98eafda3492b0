//! Labelled segment descriptors from the three sources at hand: LiDARNet's HDL-32E object
//! segments (cut by their authors' clustering), the simulator's scans (per-point labels) and
//! KITTI sequences' scans (segments labelled by the box rule). In: a dataset. Out: [`Sample`]s,
//! each with a fold key ([`Sample::block`]) that keeps neighbouring frames together.

use std::collections::HashMap;
use std::path::Path;

use crate::kitti::dataset::Sequence;
use crate::kitti::segments::kitti_scans::KittiScans;
use crate::kitti::segments::options::kitti_config;
use crate::kitti::segments::report::{in_view, LabelBox, BOX_MARGIN_M};
use lidartrack::classify::{describe, AngularResolution, Classifier, Descriptor, SemanticClass};
use lidartrack::config::Config;
use lidartrack::dataset::lidarnet::read_segment_folder;
use lidartrack::detect::{Detector, FeatureExtractor};
use lidartrack::error::{Error, Result};
use lidartrack::sensor::rings;
use lidartrack::sim::{self, Label, ObjectClass, Scenario};
use lidartrack::source::ScanSource;

/// Where a sample came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Source {
    /// LiDARNet (HDL-32E, UGV outdoors).
    LidarNet,
    /// The simulator's built-in scenarios (HDL-32E model).
    Simulator,
    /// A KITTI tracking sequence (HDL-64E).
    Kitti,
}

impl Source {
    /// Every source.
    pub const ALL: [Source; 3] = [Source::LidarNet, Source::Simulator, Source::Kitti];

    /// Name as in the tables.
    pub fn as_str(self) -> &'static str {
        match self {
            Source::LidarNet => "LiDARNet",
            Source::Simulator => "simulator",
            Source::Kitti => "KITTI",
        }
    }
}

/// One labelled segment.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Its descriptor.
    pub descriptor: Descriptor,
    /// Its class.
    pub class: SemanticClass,
    /// Its source.
    pub source: Source,
    /// Fold key within its source: LiDARNet file number mod 5; simulator scenario; KITTI
    /// block of frames.
    pub block: usize,
}

/// Where a LiDARNet segment's lowest point is taken to be above the ground, metres: the
/// median for standing objects (people, cars) of the simulator's and KITTI's segments, 0.13 to
/// 0.20 m, whose lowest returns ground removal takes.
pub const LIDARNET_BOTTOM_M: f64 = 0.15;

/// LiDARNet's `Pedestrian`, `Car`, `Bush`, `Trunk` folders under `root`, coordinates times
/// `unit_m`. Its second axis is vertical and its origin the sensor (every return's elevation
/// falls on the HDL-32E's 1.33° grid), so points are turned z-up and rings are that grid's
/// steps; the resolution is the HDL-32E's at 10 Hz (LiDARNet's own column spacing: median
/// 0.17°). Its segments come without the ground around them: each is taken to stand
/// [`LIDARNET_BOTTOM_M`] above the ground (its people, cars, trunks and bushes are cut out down
/// to the ground).
pub fn lidarnet(root: &Path, unit_m: f64) -> Result<Vec<Sample>> {
    let files = read_segment_folder(root, unit_m)?;
    let res = AngularResolution::HDL32E_10HZ;
    let mut ex = FeatureExtractor::new();
    let mut out = Vec::new();
    for (i, f) in files.iter().enumerate() {
        let class = match f.class.as_str() {
            "Pedestrian" => SemanticClass::Person,
            "Car" => SemanticClass::Vehicle,
            "Bush" | "Trunk" => SemanticClass::Other,
            other => {
                return Err(Error::invalid(
                    f.path.display().to_string(),
                    format!("class folder '{other}' is none of Pedestrian, Car, Bush, Trunk"),
                ))
            }
        };
        let xyz: Vec<[f64; 3]> = f.points.iter().map(|p| [p[0], p[2], p[1]]).collect();
        let mut rings: Vec<i64> = xyz
            .iter()
            .map(|p| (p[2].atan2(p[0].hypot(p[1])) / res.vertical_rad).round() as i64)
            .collect();
        rings.sort_unstable();
        rings.dedup();
        let features = ex.compute(xyz.iter().copied()).features;
        if features.iter().any(|v| !v.is_finite()) {
            return Err(Error::invalid(
                f.path.display().to_string(),
                format!(
                    "{} points: too few or degenerate for the features",
                    xyz.len()
                ),
            ));
        }
        let lowest = xyz.iter().map(|p| p[2]).fold(f64::INFINITY, f64::min);
        out.push(Sample {
            descriptor: describe(
                &xyz,
                xyz.len(),
                &features,
                rings.len(),
                &res,
                Some(lowest - LIDARNET_BOTTOM_M),
            ),
            class,
            source: Source::LidarNet,
            block: i % 5,
        });
    }
    Ok(out)
}

/// Share of a segment's points that must carry one object's label for the segment to be that
/// object's (the rest: a segment of two things, not used).
const MAJORITY: f64 = 0.7;

/// Simulated yards of clutter ([`clutter_scenario`]) among the simulator's samples.
pub const CLUTTER_YARDS: u64 = 8;

/// The segments of every `step`-th frame of the simulator's built-in scenarios and of
/// [`CLUTTER_YARDS`] yards of clutter (layouts `seed − 1` on; the scans' noise `seed`), detected
/// with
/// `cfg`'s detection section and labelled by their points' majority label: people are
/// persons, parked cars vehicles, walls, poles and trees other.
pub fn simulator(cfg: &Config, step: usize, seed: u64) -> Result<Vec<Sample>> {
    let mut out = Vec::new();
    let mut detector = Detector::new(&cfg.detection)?;
    let mut classifier = Classifier::shipped()?;
    let mut scenarios = Vec::new();
    for name in sim::scenario::BUILTIN_NAMES {
        scenarios.push(Scenario::builtin(name)?);
    }
    for k in 0..CLUTTER_YARDS {
        let text = clutter_scenario(seed.wrapping_sub(1).wrapping_add(k));
        scenarios.push(Scenario::from_toml_str(
            &text,
            &format!("clutter yard {k}"),
        )?);
    }
    for (block, scenario) in scenarios.iter().enumerate() {
        let mut s = sim::Simulator::new(scenario, seed)?;
        let classes: HashMap<u32, ObjectClass> =
            s.scene().objects.iter().map(|o| (o.id, o.class)).collect();
        for index in (0..s.num_frames()).step_by(step.max(1)) {
            let frame = s.frame(index);
            detector.detect(&frame.scan)?;
            let segs = detector.segments();
            classifier.classify(&frame.scan.points, detector.ground_mask(), segs);
            for (seg, d) in segs.iter().zip(classifier.descriptors()) {
                let mut count: HashMap<Label, usize> = HashMap::new();
                for &i in &seg.point_indices {
                    *count.entry(frame.labels[i as usize]).or_default() += 1;
                }
                let Some((&label, &n)) = count.iter().max_by_key(|(_, n)| **n) else {
                    continue;
                };
                if (n as f64) < MAJORITY * seg.point_indices.len() as f64 {
                    continue;
                }
                let class = match label {
                    Label::Ground => continue,
                    Label::Person(_) => SemanticClass::Person,
                    Label::Static(id) => match classes.get(&id) {
                        Some(ObjectClass::Car) => SemanticClass::Vehicle,
                        Some(ObjectClass::Person) => SemanticClass::Person,
                        Some(_) => SemanticClass::Other,
                        None => continue,
                    },
                };
                out.push(Sample {
                    descriptor: *d,
                    class,
                    source: Source::Simulator,
                    block,
                });
            }
        }
    }
    Ok(out)
}

/// KITTI label types by class; `None`: not used for training (cyclists: too few, and not a
/// class of the other sources; Misc).
fn kitti_class(t: &str) -> Option<SemanticClass> {
    match t.to_ascii_lowercase().as_str() {
        "pedestrian" | "person_sitting" | "person" => Some(SemanticClass::Person),
        "car" | "van" | "truck" | "tram" => Some(SemanticClass::Vehicle),
        _ => None,
    }
}

/// The segments of sequence `seq` under `data` (KITTI tracking layout), detected with the
/// KITTI profile ([`kitti_config`]) and labelled by the box rule: most of their points
/// (≥ 70 %) inside one labelled box grown by [`BOX_MARGIN_M`] take its class; a segment in
/// the camera's view with less than 10 % of its points in any box is other; the rest (cut,
/// merged, out of view where nothing is labelled) are not used. Blocks are `block_frames`
/// consecutive frames.
pub fn kitti(data: &Path, seq: u32, block_frames: usize) -> Result<Vec<Sample>> {
    let sequence = Sequence::load(data, seq)?;
    let labels = sequence
        .labels
        .clone()
        .ok_or_else(|| Error::invalid(format!("sequence {seq:04}"), "no labels to train on"))?;
    let boxes = LabelBox::by_frame(&sequence.calib, &labels);
    let cfg = kitti_config();
    let mut detector = Detector::new(&cfg.detection)?;
    let mut classifier = Classifier::shipped()?;
    let frames = 0..sequence.poses.len() as i64;
    let mut source = KittiScans::open(data, seq, frames.clone())?;
    let mut out = Vec::new();
    let mut frame = frames.start;
    while let Some(scan) = source.next_scan() {
        let mut scan = scan?;
        if rings::rings_missing(&scan.points) {
            rings::infer_rings_how(&mut scan.points, scan.sensor);
        }
        detector.detect(&scan)?;
        let segs = detector.segments();
        classifier.classify(&scan.points, detector.ground_mask(), segs);
        let in_frame = boxes.get(&frame).map(Vec::as_slice).unwrap_or(&[]);
        for (seg, d) in segs.iter().zip(classifier.descriptors()) {
            let n = seg.point_indices.len() as f64;
            let mut best: Option<(&LabelBox, usize)> = None;
            let mut any = 0usize;
            for b in in_frame {
                let k = seg
                    .point_indices
                    .iter()
                    .filter(|&&i| b.contains(&scan.points[i as usize], BOX_MARGIN_M))
                    .count();
                any = any.max(k);
                if k > 0 && best.is_none_or(|(_, kb)| k > kb) {
                    best = Some((b, k));
                }
            }
            let class = match best {
                Some((b, k)) if k as f64 >= MAJORITY * n => match kitti_class(&b.class) {
                    Some(c) => c,
                    None => continue,
                },
                _ if (any as f64) < 0.1 * n && in_view(&sequence.calib, seg.centroid_m) => {
                    SemanticClass::Other
                }
                _ => continue,
            };
            out.push(Sample {
                descriptor: *d,
                class,
                source: Source::Kitti,
                block: (frame - frames.start) as usize / block_frames.max(1),
            });
        }
        source.recycle(scan);
        frame += 1;
    }
    Ok(out)
}

/// A simulated yard of structure of every size (`seed` decides the layout): walls from a
/// bollard-sized block to a façade, poles from a post to a lamp, trees with low and high
/// crowns, among a few people and parked cars, seen from a vehicle driving slowly through.
/// The built-in scenarios hold only the structure a tracking scenario needs (tall poles, two
/// trees, long walls), so "other" would be learned as tall or long; real streets also hold
/// hedges, bins, posts and fragments that are person-sized.
pub fn clutter_scenario(seed: u64) -> String {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut out = format!(
        "name = \"clutter {seed}\"\nduration_s = 8.0\n[ego]\npath = [[-4.0, 0.0], [4.0, 0.0]]\n\
         speed_mps = 1.0\n"
    );
    let mut placed: Vec<[f64; 2]> = Vec::new();
    let mut spot = |rng: &mut rand_chacha::ChaCha8Rng, clear_m: f64| -> [f64; 2] {
        loop {
            let r: f64 = rng.gen_range(4.0..30.0);
            let a: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
            let p = [r * a.cos(), r * a.sin()];
            if p[1].abs() > 2.5
                && placed
                    .iter()
                    .all(|q| (p[0] - q[0]).hypot(p[1] - q[1]) > clear_m)
            {
                placed.push(p);
                return p;
            }
        }
    };
    for _ in 0..14 {
        let p = spot(&mut rng, 3.5);
        out.push_str(&format!(
            "[[wall]]\nx_m = {:.2}\ny_m = {:.2}\nyaw_rad = {:.3}\nlength_m = {:.2}\nwidth_m = {:.2}\n\
             height_m = {:.2}\n",
            p[0],
            p[1],
            rng.gen_range(0.0..std::f64::consts::PI),
            rng.gen_range(0.3..5.0),
            rng.gen_range(0.1..1.2),
            rng.gen_range(0.3..3.0)
        ));
    }
    for _ in 0..8 {
        let p = spot(&mut rng, 3.0);
        out.push_str(&format!(
            "[[pole]]\nx_m = {:.2}\ny_m = {:.2}\nradius_m = {:.3}\nheight_m = {:.2}\n",
            p[0],
            p[1],
            rng.gen_range(0.03..0.4),
            rng.gen_range(0.5..5.0)
        ));
    }
    for _ in 0..5 {
        let p = spot(&mut rng, 4.0);
        out.push_str(&format!(
            "[[tree]]\nx_m = {:.2}\ny_m = {:.2}\ntrunk_radius_m = {:.3}\ntrunk_height_m = {:.2}\n\
             crown_radius_m = {:.2}\ncrown_half_height_m = {:.2}\n",
            p[0],
            p[1],
            rng.gen_range(0.08..0.3),
            rng.gen_range(0.8..3.0),
            rng.gen_range(0.5..2.2),
            rng.gen_range(0.3..1.4)
        ));
    }
    for _ in 0..3 {
        let p = spot(&mut rng, 5.0);
        out.push_str(&format!(
            "[[car]]\nx_m = {:.2}\ny_m = {:.2}\nyaw_rad = {:.3}\nlength_m = {:.2}\nwidth_m = {:.2}\n\
             height_m = {:.2}\n",
            p[0],
            p[1],
            rng.gen_range(0.0..std::f64::consts::PI),
            rng.gen_range(3.6..5.2),
            rng.gen_range(1.6..2.0),
            rng.gen_range(1.35..1.9)
        ));
    }
    // A row of cars parked nose to tail, as along a kerb: each hides part of the next.
    {
        let p = spot(&mut rng, 12.0);
        let yaw: f64 = rng.gen_range(0.0..std::f64::consts::PI);
        let mut along = -6.0;
        for _ in 0..4 {
            let length: f64 = rng.gen_range(3.6..5.2);
            along += length / 2.0;
            out.push_str(&format!(
                "[[car]]\nx_m = {:.2}\ny_m = {:.2}\nyaw_rad = {yaw:.3}\nlength_m = {length:.2}\n\
                 width_m = {:.2}\nheight_m = {:.2}\n",
                p[0] + along * yaw.cos(),
                p[1] + along * yaw.sin(),
                rng.gen_range(1.6..2.0),
                rng.gen_range(1.35..1.9)
            ));
            along += length / 2.0 + rng.gen_range(0.6..1.5);
        }
    }
    // A van.
    {
        let p = spot(&mut rng, 6.0);
        out.push_str(&format!(
            "[[car]]\nx_m = {:.2}\ny_m = {:.2}\nyaw_rad = {:.3}\nlength_m = {:.2}\nwidth_m = {:.2}\n\
             height_m = {:.2}\n",
            p[0],
            p[1],
            rng.gen_range(0.0..std::f64::consts::PI),
            rng.gen_range(4.8..6.5),
            rng.gen_range(1.9..2.1),
            rng.gen_range(1.9..2.6)
        ));
    }
    for _ in 0..4 {
        let p = spot(&mut rng, 3.0);
        let a: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
        out.push_str(&format!(
            "[[person]]\nheight_m = {:.2}\nwidth_m = {:.2}\ndepth_m = {:.2}\n\
             path = [[{:.2}, {:.2}], [{:.2}, {:.2}]]\nspeed_mps = {:.2}\n",
            rng.gen_range(1.5..1.95),
            rng.gen_range(0.38..0.52),
            rng.gen_range(0.24..0.32),
            p[0],
            p[1],
            p[0] + 8.0 * a.cos(),
            p[1] + 8.0 * a.sin(),
            rng.gen_range(0.8..1.6)
        ));
    }
    out
}
