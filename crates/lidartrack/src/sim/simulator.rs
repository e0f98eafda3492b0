//! The ray caster: an HDL-32E's revolution through a scene.
//!
//! In: a [`Scenario`] and a seed. Out: [`SimFrame`]s, one per revolution, in any order
//! ([`Simulator::frame_into`]) or in sequence ([`run`]). Timing, the rolling shutter, culling
//! and randomness are described in the module docs of [`super`]. The culling (which solids can
//! a firing column's rays reach) lives with the casting because it fills the buffers the cast
//! loop reads and its margins follow from how the columns' origins are computed.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::geometry::{AzimuthSpan, Primitive};
use super::scenario::{PlacedObject, GROUND_INTENSITY};
use super::{gps, hdl32e, GroundTruth, Label, ObjectClass, Scenario, Scene, SimFrame};
use crate::error::Result;
use crate::types::{Point, Pose, SensorModel};

/// Simulates `scenario` with `seed`: an iterator over all its frames.
pub fn run(scenario: &Scenario, seed: u64) -> Result<SimRun> {
    let sim = Simulator::new(scenario, seed)?;
    let end = sim.num_frames();
    Ok(SimRun { sim, next: 0, end })
}

/// Iterator returned by [`run`].
pub struct SimRun {
    sim: Simulator,
    next: usize,
    end: usize,
}

impl SimRun {
    /// Stops after `frames` frames (which may exceed the scenario's duration: the scene then
    /// stands still where the paths end).
    pub fn with_frames(mut self, frames: usize) -> Self {
        self.end = frames;
        self
    }

    /// The simulator behind the iterator.
    pub fn simulator(&self) -> &Simulator {
        &self.sim
    }
}

impl Iterator for SimRun {
    type Item = SimFrame;
    fn next(&mut self) -> Option<SimFrame> {
        if self.next >= self.end {
            return None;
        }
        let f = self.sim.frame(self.next);
        self.next += 1;
        Some(f)
    }
}

/// The ray caster with its reusable buffers.
pub struct Simulator {
    scene: Scene,
    seed: u64,
    beams: [(f64, f64); hdl32e::NUM_LASERS],
    columns: usize,
    omega: f64,
    column_step: f64,
    placed: Vec<PlacedObject>,
    prims: Vec<(Primitive, u32)>,
    bins: Vec<Vec<u32>>,
    always: Vec<u32>,
    counts: Vec<u32>,
    /// Per firing column: sensor origin (world, metres) and (sin, cos) of the heading.
    column_origins: Vec<([f64; 3], (f64, f64))>,
}

/// Sensor-frame azimuth at which a revolution starts (facing backwards), radians.
const START_AZIMUTH_RAD: f64 = std::f64::consts::PI;

impl Simulator {
    /// Validates the scenario and allocates the buffers.
    pub fn new(scenario: &Scenario, seed: u64) -> Result<Self> {
        let scene = Scene::new(scenario)?;
        let hz = scenario.sensor.rotation_hz;
        let mut beams = [(0.0, 0.0); hdl32e::NUM_LASERS];
        for (b, el) in beams.iter_mut().zip(hdl32e::ELEVATION_DEG_BY_LASER) {
            *b = el.to_radians().sin_cos();
        }
        let columns = hdl32e::cycles_per_revolution(hz);
        let n = scene.objects.len();
        Ok(Self {
            scene,
            seed,
            beams,
            columns,
            omega: std::f64::consts::TAU * hz,
            column_step: hdl32e::azimuth_step_rad(hz),
            placed: vec![PlacedObject::default(); n],
            prims: Vec::new(),
            bins: vec![Vec::new(); columns],
            always: Vec::new(),
            counts: vec![0; n],
            column_origins: Vec::with_capacity(columns),
        })
    }

    /// The validated scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Number of frames in the scenario's duration.
    pub fn num_frames(&self) -> usize {
        self.scene.num_frames()
    }

    /// Time of frame `index`, seconds.
    pub fn frame_time_s(&self, index: usize) -> f64 {
        index as f64 / self.scene.scenario.sensor.rotation_hz
    }

    /// True vehicle pose at which firing column `column` of frame `index` is cast: at the
    /// frame time plus `column` × 46.08 µs (the rolling shutter, module docs).
    pub fn column_pose(&self, index: usize, column: usize) -> Pose {
        self.scene
            .ego_pose(self.frame_time_s(index) + column as f64 * hdl32e::CYCLE_S)
    }

    /// The firing column of a point of this simulator's scans, from its time offset and laser.
    pub fn point_column(time_offset_s: f32, laser: u8) -> usize {
        let column_time = time_offset_s as f64 - hdl32e::laser_time_s(laser as usize);
        (column_time / hdl32e::CYCLE_S).round().max(0.0) as usize
    }

    /// Rays per revolution (firing cycles × 32).
    pub fn rays_per_frame(&self) -> usize {
        self.columns * hdl32e::NUM_LASERS
    }

    /// Simulates frame `index`.
    pub fn frame(&mut self, index: usize) -> SimFrame {
        let mut f = SimFrame::default();
        self.frame_into(index, &mut f);
        f
    }

    /// Simulates frame `index` into `out`, reusing its buffers.
    pub fn frame_into(&mut self, index: usize, out: &mut SimFrame) {
        let t = self.frame_time_s(index);
        let sensor = self.scene.scenario.sensor.clone();
        let pose = self.scene.ego_pose(t);
        let origin = [pose.x_m, pose.y_m, pose.z_m + sensor.height_m];
        let (travel_m, turn_rad) = self.place_columns(index, &pose, origin, sensor.height_m);
        self.bin_primitives(t, &pose, origin, sensor.max_range_m, travel_m, turn_rad);

        out.index = index;
        out.scan.timestamp_s = t;
        out.scan.sensor = SensorModel::Hdl32e;
        out.scan.partial = false;
        out.scan.points.clear();
        out.labels.clear();
        out.lasers.clear();
        out.true_pose = pose;
        self.counts.iter_mut().for_each(|c| *c = 0);

        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(index as u64);
        let ground = &self.scene.scenario.ground;
        let objects = &self.scene.objects;
        for col in 0..self.columns {
            let col_time = col as f64 * hdl32e::CYCLE_S;
            let candidates = &self.bins[col];
            let (origin, (yaw_s, yaw_c)) = self.column_origins[col];
            for (laser, &(sin_el, cos_el)) in self.beams.iter().enumerate() {
                let time = col_time + hdl32e::laser_time_s(laser);
                let az = (START_AZIMUTH_RAD - self.omega * time).rem_euclid(std::f64::consts::TAU);
                let (sa, ca) = az.sin_cos();
                let ds = [cos_el * ca, cos_el * sa, sin_el];
                let dw = [
                    yaw_c * ds[0] - yaw_s * ds[1],
                    yaw_s * ds[0] + yaw_c * ds[1],
                    ds[2],
                ];
                let mut best = sensor.max_range_m;
                let mut hit: Option<Label> = None;
                if let Some(tg) = ground.intersect(origin, dw, best) {
                    best = tg;
                    hit = Some(Label::Ground);
                }
                let mut hit_obj = u32::MAX;
                for &pi in candidates.iter().chain(self.always.iter()) {
                    let (prim, obj) = &self.prims[pi as usize];
                    if let Some(tp) = prim.intersect(origin, dw, best) {
                        best = tp;
                        hit_obj = *obj;
                    }
                }
                if hit_obj != u32::MAX {
                    let o = &objects[hit_obj as usize];
                    hit = Some(if o.class == ObjectClass::Person {
                        Label::Person(o.id)
                    } else {
                        Label::Static(o.id)
                    });
                }
                let Some(label) = hit else { continue };
                if sensor.dropout_probability > 0.0 && rng.gen::<f64>() < sensor.dropout_probability
                {
                    continue;
                }
                let noise: f64 = if sensor.range_noise_sigma_m > 0.0 {
                    let z: f64 = StandardNormal.sample(&mut rng);
                    z * sensor.range_noise_sigma_m
                } else {
                    0.0
                };
                let r = best + noise;
                if r <= 0.0 {
                    continue;
                }
                let intensity = if hit_obj != u32::MAX {
                    self.counts[hit_obj as usize] += 1;
                    objects[hit_obj as usize].class.intensity()
                } else {
                    GROUND_INTENSITY
                };
                out.scan.points.push(Point {
                    x: (ds[0] * r) as f32,
                    y: (ds[1] * r) as f32,
                    z: (ds[2] * r) as f32,
                    intensity,
                    ring: hdl32e::RING_BY_LASER[laser],
                    azimuth_rad: az as f32,
                    range_m: r as f32,
                    time_offset_s: time as f32,
                });
                out.labels.push(label);
                out.lasers.push(laser as u8);
            }
        }

        self.ground_truth_into(index, t, &mut out.ground_truth);
        out.gps_pose = gps::frame_samples(
            &self.scene,
            self.seed,
            t,
            self.frame_time_s(index + 1),
            &mut out.gps_samples,
        );
    }

    /// Rolling shutter: the origin and heading of every firing column of frame `index` (sensor
    /// `height_m` above the vehicle), and how far they stray from the frame's `pose` and
    /// `origin` (distance, heading), which widens the culling.
    fn place_columns(
        &mut self,
        index: usize,
        pose: &Pose,
        origin: [f64; 3],
        height_m: f64,
    ) -> (f64, f64) {
        self.column_origins.clear();
        let (mut travel_m, mut turn_rad) = (0.0f64, 0.0f64);
        for col in 0..self.columns {
            let p = self.column_pose(index, col);
            let o = [p.x_m, p.y_m, p.z_m + height_m];
            travel_m = travel_m.max((o[0] - origin[0]).hypot(o[1] - origin[1]));
            turn_rad = turn_rad.max(crate::types::wrap_angle(p.yaw_rad - pose.yaw_rad).abs());
            self.column_origins.push((o, p.yaw_rad.sin_cos()));
        }
        (travel_m, turn_rad)
    }

    /// The ground truth of frame `index` at `t`: every object present, with the points of the
    /// frame just cast that hit it.
    fn ground_truth_into(&self, index: usize, t: f64, out: &mut Vec<GroundTruth>) {
        out.clear();
        for (i, o) in self.scene.objects.iter().enumerate() {
            if !self.placed[i].present {
                continue; // a recorded person before their first or after their last sample
            }
            let c = self.placed[i].centre;
            out.push(GroundTruth {
                frame: index,
                time_s: t,
                id: o.id,
                class: o.class,
                x_m: c[0],
                y_m: c[1],
                z_m: c[2],
                visible_points: self.counts[i],
            });
        }
    }

    /// Places every object at `t`, drops what is out of range and puts each primitive into the
    /// bins of the firing columns whose rays can reach it. The spans are computed from the
    /// frame's `origin` and heading; the columns' own origins lie within `travel_m` of it and
    /// their headings within `turn_rad`, so each span is widened by `asin(travel / distance)`
    /// + `turn` (a primitive within `2 · travel` goes to every column).
    fn bin_primitives(
        &mut self,
        t: f64,
        pose: &Pose,
        origin: [f64; 3],
        max_range: f64,
        travel_m: f64,
        turn_rad: f64,
    ) {
        self.prims.clear();
        self.always.clear();
        for b in &mut self.bins {
            b.clear();
        }
        let tau = std::f64::consts::TAU;
        let step = self.column_step;
        let n = self.columns as i64;
        for i in 0..self.scene.objects.len() {
            self.scene.place(i, t, &mut self.placed[i]);
            for &prim in &self.placed[i].primitives {
                let dist = prim.min_horizontal_distance(origin[0], origin[1]);
                if dist > max_range + travel_m {
                    continue;
                }
                let idx = self.prims.len() as u32;
                self.prims.push((prim, i as u32));
                let span = if dist <= 2.0 * travel_m {
                    AzimuthSpan::Full
                } else {
                    prim.azimuth_span(origin[0], origin[1])
                };
                match span {
                    AzimuthSpan::Full => self.always.push(idx),
                    AzimuthSpan::Arc { .. } if turn_rad >= std::f64::consts::FRAC_PI_2 => {
                        self.always.push(idx)
                    }
                    AzimuthSpan::Arc { start, width } => {
                        let margin = if travel_m > 0.0 {
                            (travel_m / dist).asin() + turn_rad
                        } else {
                            turn_rad
                        };
                        let (start, width) = (start - margin, width + 2.0 * margin);
                        if width >= tau {
                            self.always.push(idx);
                            continue;
                        }
                        // Column c's rays have u = (start azimuth + yaw − world azimuth) in
                        // [c·step, c·step + 31 × 1.152 µs × ω]; u falls as the world azimuth grows.
                        let b = (START_AZIMUTH_RAD + pose.yaw_rad - start).rem_euclid(tau);
                        let a = b - width;
                        let mut push = |lo: f64, hi: f64| {
                            let c0 = ((lo / step).floor() as i64 - 1).max(0);
                            let c1 = ((hi / step).floor() as i64 + 1).min(n - 1);
                            for c in c0..=c1 {
                                self.bins[c as usize].push(idx);
                            }
                        };
                        if a >= 0.0 {
                            push(a, b);
                        } else {
                            push(a + tau, tau);
                            push(0.0, b);
                        }
                    }
                }
            }
        }
    }
}
