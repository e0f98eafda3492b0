//! Foxglove output: per scan, plain data (points with segment labels, track boxes, the ego
//! pose) in; an `.mcap` file that Foxglove's 3D panel shows directly, and/or the same messages
//! live over the Foxglove WebSocket protocol, out.
//!
//! Written with Foxglove's own SDK crate (`foxglove`), which encodes its well-known schemas as
//! protobuf and writes them through the `mcap` crate, so the schemas are exactly the ones the
//! viewer expects. Topics (all names are constants below):
//!
//! | topic | schema | frame | content |
//! |---|---|---|---|
//! | `/lidartrack/points` | `foxglove.PointCloud` | sensor | x, y, z, intensity (f32), `segment` (i32, −1 = none) |
//! | `/lidartrack/tracks` | `foxglove.SceneUpdate` | world | per track: box, text label, velocity arrow, trail |
//! | `/tf` | `foxglove.FrameTransform` | world → vehicle → sensor | the ego pose and the sensor mount |
//!
//! Each SceneUpdate first deletes all entities, then adds the current tracks, so a track that
//! ended disappears at the next scan.
//!
//! The messages are built once per scan and logged to the writer's channels; the channels go
//! to every target the writer has: the MCAP file ([`FoxgloveWriter::mcap`]) and, with the
//! `live-view` feature, a Foxglove WebSocket server ([`FoxgloveWriter::serve`]), which serves
//! the same topics with the same schemas live.

#[cfg(feature = "live-view")]
mod live;
mod sink;
mod track_boxes;

pub use sink::FoxgloveSink;
pub use track_boxes::TrackBoxes;

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use foxglove::messages::{
    packed_element_field::NumericType, scene_entity_deletion, ArrowPrimitive, Color, CubePrimitive,
    FrameTransform, LinePrimitive, PackedElementField, Point3, PointCloud, Pose as FgPose,
    Quaternion as FgQuat, SceneEntity, SceneEntityDeletion, SceneUpdate, TextPrimitive, Timestamp,
    Vector3 as FgVec,
};
use foxglove::{Channel, Context, McapWriter, McapWriterHandle};

use crate::classify::SemanticClass;
use crate::error::{Error, Result};
use crate::types::{Point, Pose};

/// Topic of the point clouds.
const POINTS_TOPIC: &str = "/lidartrack/points";
/// Topic of the track scene updates.
const TRACKS_TOPIC: &str = "/lidartrack/tracks";
/// Topic of the frame transforms.
const TF_TOPIC: &str = "/tf";

/// Frame names and the sensor mount written to the file.
#[derive(Debug, Clone, PartialEq)]
pub struct FoxgloveOptions {
    /// Fixed world frame (tracks live here).
    pub world_frame: String,
    /// Vehicle frame (the ego pose moves it).
    pub vehicle_frame: String,
    /// Sensor frame (points are expressed here).
    pub sensor_frame: String,
    /// Sensor origin in the vehicle frame, metres, and its yaw, radians.
    pub sensor_in_vehicle: [f64; 4],
}

impl Default for FoxgloveOptions {
    fn default() -> Self {
        Self {
            world_frame: "world".into(),
            vehicle_frame: "vehicle".into(),
            sensor_frame: "lidar".into(),
            sensor_in_vehicle: [0.0; 4],
        }
    }
}

/// One tracked object, in the world frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TrackBox {
    /// Track id (stable over the track's life).
    pub id: u64,
    /// Box centre in the world frame, metres.
    pub centre_m: [f64; 3],
    /// Box size (length along the heading, width, height), metres.
    pub size_m: [f64; 3],
    /// Heading of the box's length axis from world +x, radians.
    pub yaw_rad: f64,
    /// Velocity in the world frame (x, y), metres per second.
    pub velocity_mps: [f64; 2],
    /// Recent centres, oldest first, world frame, metres (drawn as a line when ≥ 2).
    pub trail_m: Vec<[f64; 3]>,
    /// Optional class or status text shown after the id.
    pub label: String,
    /// Whether the track moves: moving tracks are drawn in their own colour, the others
    /// (static structure, parked cars, people standing) in their class's pale tint, so what
    /// moves stands out.
    pub moving: bool,
    /// The track's most likely class (docs/method.md §5.5): a still person is drawn pale
    /// orange, a still vehicle pale blue, other still tracks grey; the class is in the label.
    pub class: SemanticClass,
}

/// Everything written for one scan.
#[derive(Debug, Clone, Copy)]
pub struct FoxgloveFrame<'a> {
    /// Scan time, seconds (the MCAP log time).
    pub time_s: f64,
    /// The scan's points, sensor frame.
    pub points: &'a [Point],
    /// Segment label per point (same length as `points`, −1 = no segment), or empty.
    pub segment_labels: &'a [i32],
    /// Confirmed tracks.
    pub tracks: &'a [TrackBox],
    /// Ego pose (vehicle → world) at `time_s`.
    pub ego: Pose,
}

/// Messages written per topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FoxgloveCounts {
    /// `foxglove.PointCloud` messages.
    pub point_clouds: u64,
    /// `foxglove.SceneUpdate` messages.
    pub scene_updates: u64,
    /// `foxglove.FrameTransform` messages (two per scan).
    pub frame_transforms: u64,
}

/// Writes Foxglove messages, one [`FoxgloveFrame`] at a time, to an MCAP file and/or a live
/// WebSocket server.
pub struct FoxgloveWriter {
    /// The MCAP file, when there is one.
    path: Option<PathBuf>,
    // Own context, so several writers (tests, tools) never share channels.
    ctx: Arc<Context>,
    handle: Option<McapWriterHandle<BufWriter<File>>>,
    #[cfg(feature = "live-view")]
    live: Option<live::LiveServer>,
    points: Channel<PointCloud>,
    tracks: Channel<SceneUpdate>,
    tf: Channel<FrameTransform>,
    opts: FoxgloveOptions,
    counts: FoxgloveCounts,
    buf: Vec<u8>,
}

fn ts(time_s: f64) -> Timestamp {
    let t = time_s.max(0.0);
    let sec = t.floor();
    Timestamp::new(
        sec as u32,
        (((t - sec) * 1e9).round() as u32).min(999_999_999),
    )
}

fn vec3(x: f64, y: f64, z: f64) -> Option<FgVec> {
    Some(FgVec { x, y, z })
}

fn yaw_quat(yaw: f64) -> Option<FgQuat> {
    let (s, c) = (yaw / 2.0).sin_cos();
    Some(FgQuat {
        x: 0.0,
        y: 0.0,
        z: s,
        w: c,
    })
}

fn pose(x: f64, y: f64, z: f64, yaw: f64) -> Option<FgPose> {
    Some(FgPose {
        position: vec3(x, y, z),
        orientation: yaw_quat(yaw),
    })
}

/// The cube of a track that does not move, by class: people and vehicles keep a pale tint of
/// their own, the rest is grey.
fn still_colour(class: SemanticClass) -> Color {
    let (r, g, b) = match class {
        SemanticClass::Person => (1.0, 0.7, 0.4),
        SemanticClass::Vehicle => (0.5, 0.7, 1.0),
        SemanticClass::Other => (0.6, 0.6, 0.6),
    };
    Color { r, g, b, a: 0.25 }
}

/// A stable, well-spread colour per track id (golden-ratio hue steps).
fn track_colour(id: u64, alpha: f64) -> Option<Color> {
    let h = (id as f64 * 0.618_033_988_75).fract() * 6.0;
    let x = 1.0 - (h % 2.0 - 1.0).abs();
    let (r, g, b) = match h as u32 {
        0 => (1.0, x, 0.0),
        1 => (x, 1.0, 0.0),
        2 => (0.0, 1.0, x),
        3 => (0.0, x, 1.0),
        4 => (x, 0.0, 1.0),
        _ => (1.0, 0.0, x),
    };
    Some(Color { r, g, b, a: alpha })
}

const POINT_STRIDE: usize = 20;

impl FoxgloveWriter {
    /// Creates (or truncates) the MCAP file `path`.
    pub fn create(path: impl AsRef<Path>, opts: FoxgloveOptions) -> Result<Self> {
        Self::new(opts).mcap(path)
    }

    /// A writer with its channels and no target yet: add them with [`FoxgloveWriter::mcap`] and
    /// [`FoxgloveWriter::serve`]. Without a target the frames are checked and dropped.
    pub fn new(opts: FoxgloveOptions) -> Self {
        let ctx = Context::new();
        Self {
            points: ctx.channel_builder(POINTS_TOPIC).build::<PointCloud>(),
            tracks: ctx.channel_builder(TRACKS_TOPIC).build::<SceneUpdate>(),
            tf: ctx.channel_builder(TF_TOPIC).build::<FrameTransform>(),
            ctx,
            handle: None,
            #[cfg(feature = "live-view")]
            live: None,
            path: None,
            opts,
            counts: FoxgloveCounts::default(),
            buf: Vec::new(),
        }
    }

    /// Also writes the MCAP file `path` (created or truncated). One file per writer.
    pub fn mcap(mut self, path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        if let Some(old) = &self.path {
            return Err(Error::invalid(
                path.display().to_string(),
                format!("this writer already writes {}", old.display()),
            ));
        }
        // Truncates an existing file, as the other outputs do (the SDK's
        // `create_new_buffered_file` refused one: a second run into the same path failed).
        let file = File::create(&path).map_err(|e| Error::io(&path, e))?;
        let handle = McapWriter::new()
            .context(&self.ctx)
            .create(BufWriter::new(file))
            .map_err(|e| {
                Error::format(
                    path.display().to_string(),
                    format!("cannot create MCAP: {e}"),
                )
            })?;
        self.handle = Some(handle);
        self.path = Some(path);
        Ok(self)
    }

    /// Also serves the messages live over the Foxglove WebSocket protocol on `addr` (port 0:
    /// any free port; [`FoxgloveWriter::live_addr`] says which). One server per writer.
    #[cfg(feature = "live-view")]
    pub fn serve(mut self, addr: std::net::SocketAddr) -> Result<Self> {
        if self.live.is_some() {
            return Err(Error::invalid(
                format!("Foxglove WebSocket {addr}"),
                "this writer already serves a live view",
            ));
        }
        self.live = Some(live::LiveServer::start(&self.ctx, addr)?);
        Ok(self)
    }

    /// The address the live view listens on, when there is one.
    #[cfg(feature = "live-view")]
    pub fn live_addr(&self) -> Option<std::net::SocketAddr> {
        self.live.as_ref().map(live::LiveServer::addr)
    }

    /// Blocks until a live-view client has subscribed to a channel (so it sees the run from its
    /// first frame), or `stop` is set; true when one did. Returns at once without a live view.
    #[cfg(feature = "live-view")]
    pub fn wait_for_subscriber(&self, stop: Option<&std::sync::atomic::AtomicBool>) -> bool {
        self.live
            .as_ref()
            .is_some_and(|l| l.wait_for_subscriber(stop))
    }

    /// Writes one scan's points, tracks and transforms, all logged at `frame.time_s`.
    pub fn write_frame(&mut self, frame: &FoxgloveFrame) -> Result<()> {
        if !frame.segment_labels.is_empty() && frame.segment_labels.len() != frame.points.len() {
            return Err(Error::invalid(
                "Foxglove frame",
                format!(
                    "{} segment labels for {} points",
                    frame.segment_labels.len(),
                    frame.points.len()
                ),
            ));
        }
        if !frame.time_s.is_finite() || frame.time_s < 0.0 {
            return Err(Error::invalid(
                "Foxglove frame",
                format!("time {} s is not a non-negative number", frame.time_s),
            ));
        }
        let log_ns = (frame.time_s * 1e9).round() as u64;
        let stamp = ts(frame.time_s);
        let o = &self.opts;

        // Transforms: world → vehicle (ego pose), vehicle → sensor (mount).
        let e = frame.ego;
        self.tf.log_with_time(
            &FrameTransform {
                timestamp: Some(stamp),
                parent_frame_id: o.world_frame.clone(),
                child_frame_id: o.vehicle_frame.clone(),
                translation: vec3(e.x_m, e.y_m, e.z_m),
                rotation: yaw_quat(e.yaw_rad),
            },
            log_ns,
        );
        let m = o.sensor_in_vehicle;
        self.tf.log_with_time(
            &FrameTransform {
                timestamp: Some(stamp),
                parent_frame_id: o.vehicle_frame.clone(),
                child_frame_id: o.sensor_frame.clone(),
                translation: vec3(m[0], m[1], m[2]),
                rotation: yaw_quat(m[3]),
            },
            log_ns,
        );
        self.counts.frame_transforms += 2;

        // Points: packed little-endian records, reusing one buffer across scans.
        self.buf.clear();
        self.buf.reserve(frame.points.len() * POINT_STRIDE);
        for (i, p) in frame.points.iter().enumerate() {
            let label = frame.segment_labels.get(i).copied().unwrap_or(-1);
            self.buf.extend_from_slice(&p.x.to_le_bytes());
            self.buf.extend_from_slice(&p.y.to_le_bytes());
            self.buf.extend_from_slice(&p.z.to_le_bytes());
            self.buf.extend_from_slice(&p.intensity.to_le_bytes());
            self.buf.extend_from_slice(&label.to_le_bytes());
        }
        let field = |name: &str, offset: u32, t: NumericType| PackedElementField {
            name: name.into(),
            offset,
            r#type: t as i32,
        };
        self.points.log_with_time(
            &PointCloud {
                timestamp: Some(stamp),
                frame_id: o.sensor_frame.clone(),
                pose: pose(0.0, 0.0, 0.0, 0.0),
                point_stride: POINT_STRIDE as u32,
                fields: vec![
                    field("x", 0, NumericType::Float32),
                    field("y", 4, NumericType::Float32),
                    field("z", 8, NumericType::Float32),
                    field("intensity", 12, NumericType::Float32),
                    field("segment", 16, NumericType::Int32),
                ],
                data: foxglove::bytes::Bytes::copy_from_slice(&self.buf),
            },
            log_ns,
        );
        self.counts.point_clouds += 1;

        // Tracks: clear everything, then draw the current ones.
        let entities = frame
            .tracks
            .iter()
            .map(|t| self.track_entity(t, stamp))
            .collect();
        self.tracks.log_with_time(
            &SceneUpdate {
                deletions: vec![SceneEntityDeletion {
                    timestamp: Some(stamp),
                    r#type: scene_entity_deletion::Type::All as i32,
                    id: String::new(),
                }],
                entities,
            },
            log_ns,
        );
        self.counts.scene_updates += 1;
        Ok(())
    }

    fn track_entity(&self, t: &TrackBox, stamp: Timestamp) -> SceneEntity {
        let [cx, cy, cz] = t.centre_m;
        let [vx, vy] = t.velocity_mps;
        let speed = vx.hypot(vy);
        let top = cz + t.size_m[2] / 2.0;
        let text = if t.label.is_empty() {
            format!("#{} {:.1} m/s", t.id, speed)
        } else {
            format!("#{} {} {:.1} m/s", t.id, t.label, speed)
        };
        let mut lines = Vec::new();
        if t.trail_m.len() >= 2 {
            lines.push(LinePrimitive {
                r#type: foxglove::messages::line_primitive::Type::LineStrip as i32,
                pose: pose(0.0, 0.0, 0.0, 0.0),
                thickness: 0.08,
                scale_invariant: false,
                points: t
                    .trail_m
                    .iter()
                    .map(|p| Point3 {
                        x: p[0],
                        y: p[1],
                        z: p[2],
                    })
                    .collect(),
                color: track_colour(t.id, 0.9),
                colors: Vec::new(),
                indices: Vec::new(),
            });
        }
        SceneEntity {
            timestamp: Some(stamp),
            frame_id: self.opts.world_frame.clone(),
            id: format!("track-{}", t.id),
            lifetime: None,
            frame_locked: false,
            metadata: vec![foxglove::messages::KeyValuePair {
                key: "track_id".into(),
                value: t.id.to_string(),
            }],
            cubes: vec![CubePrimitive {
                pose: pose(cx, cy, cz, t.yaw_rad),
                size: vec3(t.size_m[0], t.size_m[1], t.size_m[2]),
                color: if t.moving {
                    track_colour(t.id, 0.35)
                } else {
                    Some(still_colour(t.class))
                },
            }],
            texts: vec![TextPrimitive {
                pose: pose(cx, cy, top + 0.5, 0.0),
                billboard: true,
                font_size: 14.0,
                scale_invariant: true,
                color: Some(Color {
                    r: 1.0,
                    g: 1.0,
                    b: 1.0,
                    a: 1.0,
                }),
                text,
            }],
            // Arrow length = distance covered in one second.
            arrows: vec![ArrowPrimitive {
                pose: pose(cx, cy, top, vy.atan2(vx)),
                shaft_length: speed.max(0.01),
                shaft_diameter: 0.1,
                head_length: 0.3,
                head_diameter: 0.25,
                color: track_colour(t.id, 1.0),
            }],
            lines,
            ..Default::default()
        }
    }

    /// Messages written so far.
    pub fn counts(&self) -> FoxgloveCounts {
        self.counts
    }

    /// Writes the summary and closes the file; stops the live view.
    pub fn finish(mut self) -> Result<FoxgloveCounts> {
        self.close()?;
        Ok(self.counts)
    }

    fn close(&mut self) -> Result<()> {
        #[cfg(feature = "live-view")]
        if let Some(l) = self.live.as_mut() {
            l.stop();
        }
        if let Some(h) = self.handle.take() {
            h.close().map_err(|e| {
                Error::format(
                    self.path
                        .as_deref()
                        .map_or_else(|| "MCAP".into(), |p| p.display().to_string()),
                    format!("cannot finish MCAP: {e}"),
                )
            })?;
        }
        Ok(())
    }
}

impl Drop for FoxgloveWriter {
    fn drop(&mut self) {
        // Best effort: a writer dropped without `finish` still leaves a readable file.
        let _ = self.close();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_still_track_is_tinted_by_its_class_and_a_moving_one_keeps_its_own_colour() {
        let dir = tempfile::tempdir().unwrap();
        let w =
            FoxgloveWriter::create(dir.path().join("t.mcap"), FoxgloveOptions::default()).unwrap();
        let stamp = Timestamp::new(1, 0);
        let colour = |class: SemanticClass, moving: bool| {
            let t = TrackBox {
                id: 3,
                size_m: [0.5, 0.5, 1.7],
                moving,
                class,
                ..Default::default()
            };
            w.track_entity(&t, stamp).cubes[0].color.unwrap()
        };
        let person = colour(SemanticClass::Person, false);
        let vehicle = colour(SemanticClass::Vehicle, false);
        let other = colour(SemanticClass::Other, false);
        assert_eq!((person.r, person.g, person.b), (1.0, 0.7, 0.4));
        assert_eq!((vehicle.r, vehicle.g, vehicle.b), (0.5, 0.7, 1.0));
        assert_eq!((other.r, other.g, other.b), (0.6, 0.6, 0.6));
        let moving = colour(SemanticClass::Person, true);
        assert_eq!(Some(moving), track_colour(3, 0.35));
    }
}
