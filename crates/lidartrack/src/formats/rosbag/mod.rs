//! ROS 2 bags: a rosbag2 folder (`metadata.yaml` + SQLite `.db3` or MCAP storage) in; scans,
//! raw Velodyne packets and ego poses out.
//!
//! - [`Bag::open`] reads the metadata; [`Bag::topics`] lists what is inside.
//! - [`Bag::point_clouds`] turns a `sensor_msgs/msg/PointCloud2` topic into a [`ScanSource`].
//! - [`Bag::velodyne_scans`] yields the raw packets of a `velodyne_msgs/msg/VelodyneScan` topic
//!   (`(stamp_s, &[u8; 1206])` per packet); [`Bag::velodyne_source`] runs them through the
//!   Velodyne decoder into a [`ScanSource`].
//! - [`Bag::scan_source`] picks between the two by the topic's type.
//! - [`Bag::poses`] reads the ego pose from `nav_msgs/msg/Odometry`,
//!   `geometry_msgs/msg/PoseStamped` or `/tf` into a [`PoseTrack`].
//!
//! Errors name the bag, the topic and the message index (0-based, per topic). A message that
//! fails to decode is skipped and counted ([`SkipCounts`]); a storage file that cannot be read
//! (truncated, not SQLite/MCAP) ends the stream with an error.

pub mod cdr;
pub mod pointcloud;
mod pose;
pub(crate) mod storage;
mod velodyne_source;
pub mod writer;

use std::path::{Path, PathBuf};

pub use crate::types::PoseSelector;
pub use pose::TfChain;
pub use storage::{BagMetadata, MessageReader, RawMessage, StorageKind, TopicInfo};
pub use velodyne_source::VelodyneBagSource;
pub use writer::BagWriter;

use crate::error::{Error, Result};
use crate::source::{ScanSource, SkipCounts};
use crate::types::{Point, PoseTrack, Scan, SensorModel};

/// ROS 2 type name of point clouds.
pub const POINTCLOUD2: &str = "sensor_msgs/msg/PointCloud2";
/// ROS 2 type name of raw Velodyne scans.
pub const VELODYNE_SCAN: &str = "velodyne_msgs/msg/VelodyneScan";
/// ROS 2 type name of odometry.
pub const ODOMETRY: &str = "nav_msgs/msg/Odometry";
/// ROS 2 type name of stamped poses.
pub const POSE_STAMPED: &str = "geometry_msgs/msg/PoseStamped";
/// ROS 2 type name of transforms (`/tf`, `/tf_static`).
pub const TF_MESSAGE: &str = "tf2_msgs/msg/TFMessage";

/// An opened rosbag2 folder.
#[derive(Debug, Clone)]
pub struct Bag {
    meta: BagMetadata,
}

impl Bag {
    /// Opens the bag folder at `path` (or its `metadata.yaml`).
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        Ok(Self {
            meta: BagMetadata::open(path.as_ref())?,
        })
    }

    /// The bag folder.
    pub fn path(&self) -> &Path {
        &self.meta.dir
    }

    /// The parsed metadata.
    pub fn metadata(&self) -> &BagMetadata {
        &self.meta
    }

    /// Topics, in `metadata.yaml` order.
    pub fn topics(&self) -> &[TopicInfo] {
        &self.meta.topics
    }

    /// Messages per topic as found in storage (not as claimed by `metadata.yaml`).
    pub fn count_messages(&self) -> Result<Vec<u64>> {
        storage::count_messages(&self.meta)
    }

    /// Raw messages of `topics`, in storage order.
    pub fn messages(&self, topics: &[&str]) -> MessageReader {
        MessageReader::new(&self.meta, topics)
    }

    /// The topic called `name`, checked to have one of the `types`.
    pub fn topic_of_type(&self, name: &str, types: &[&str]) -> Result<&TopicInfo> {
        let t = self.meta.topic(name).ok_or_else(|| {
            let names: Vec<&str> = self.meta.topics.iter().map(|t| t.name.as_str()).collect();
            Error::invalid(
                format!("bag {}", self.meta.dir.display()),
                format!("no topic '{name}' (topics: {})", names.join(", ")),
            )
        })?;
        if !types.contains(&t.type_name.as_str()) {
            return Err(Error::invalid(
                format!("bag {}: topic {name}", self.meta.dir.display()),
                format!(
                    "message type {} is not supported here (expected {})",
                    t.type_name,
                    types.join(" or ")
                ),
            ));
        }
        if t.serialization_format != "cdr" && !t.serialization_format.is_empty() {
            return Err(Error::invalid(
                format!("bag {}: topic {name}", self.meta.dir.display()),
                format!(
                    "serialization format '{}' is not supported (expected cdr)",
                    t.serialization_format
                ),
            ));
        }
        Ok(t)
    }

    /// The only LiDAR topic (PointCloud2 or VelodyneScan) of the bag, if there is exactly one.
    pub fn default_lidar_topic(&self) -> Option<&TopicInfo> {
        let mut it = self
            .meta
            .topics
            .iter()
            .filter(|t| t.type_name == POINTCLOUD2 || t.type_name == VELODYNE_SCAN);
        let first = it.next()?;
        it.next().is_none().then_some(first)
    }

    /// A scan source over a PointCloud2 topic; `sensor` is recorded in every scan.
    pub fn point_clouds(&self, topic: &str, sensor: SensorModel) -> Result<PointCloudSource> {
        self.topic_of_type(topic, &[POINTCLOUD2])?;
        Ok(PointCloudSource {
            ctx: MessageContext::new(&self.meta.dir, topic),
            reader: self.messages(&[topic]),
            sensor,
            skipped: SkipCounts::default(),
            last_skip: None,
            capacity: 0,
        })
    }

    /// The raw-packet messages of a VelodyneScan topic.
    pub fn velodyne_scans(&self, topic: &str) -> Result<VelodyneScanReader> {
        self.topic_of_type(topic, &[VELODYNE_SCAN])?;
        Ok(VelodyneScanReader {
            ctx: MessageContext::new(&self.meta.dir, topic),
            reader: self.messages(&[topic]),
            skipped: SkipCounts::default(),
            last_skip: None,
        })
    }

    /// A scan source over a VelodyneScan topic: its packets decoded by the Velodyne decoder.
    pub fn velodyne_source(
        &self,
        topic: &str,
        options: crate::sensor::velodyne::DecodeOptions,
    ) -> Result<VelodyneBagSource> {
        Ok(VelodyneBagSource::new(self.velodyne_scans(topic)?, options))
    }

    /// A scan source over `topic` (PointCloud2 or VelodyneScan), or over the bag's only LiDAR
    /// topic when `topic` is `None`. `sensor` labels PointCloud2 scans; Velodyne scans carry the
    /// model the decoder found.
    pub fn scan_source(
        &self,
        topic: Option<&str>,
        sensor: SensorModel,
        options: crate::sensor::velodyne::DecodeOptions,
    ) -> Result<Box<dyn ScanSource>> {
        let name = match topic {
            Some(t) => t.to_string(),
            None => self
                .default_lidar_topic()
                .ok_or_else(|| {
                    Error::invalid(
                        format!("bag {}", self.meta.dir.display()),
                        "no single PointCloud2 or VelodyneScan topic; choose one with --topic (see lidartrack info)",
                    )
                })?
                .name
                .clone(),
        };
        let t = self.topic_of_type(&name, &[POINTCLOUD2, VELODYNE_SCAN])?;
        if t.type_name == POINTCLOUD2 {
            Ok(Box::new(self.point_clouds(&name, sensor)?))
        } else {
            Ok(Box::new(self.velodyne_source(&name, options)?))
        }
    }

    /// The ego pose track chosen by `selector` (see [`PoseSelector`]), with what was skipped.
    pub fn poses(&self, selector: &PoseSelector) -> Result<(PoseTrack, SkipCounts)> {
        pose::read_poses(self, selector)
    }
}

/// Where a message came from, for error texts.
#[derive(Debug, Clone)]
struct MessageContext {
    bag: PathBuf,
    topic: String,
    index: u64,
}

impl MessageContext {
    fn new(bag: &Path, topic: &str) -> Self {
        Self {
            bag: bag.to_path_buf(),
            topic: topic.to_string(),
            index: 0,
        }
    }

    /// `bag B: topic T`.
    fn topic_location(&self) -> String {
        format!("bag {}: topic {}", self.bag.display(), self.topic)
    }

    /// `bag B: topic T: message N`, for the message just read.
    fn location(&self) -> String {
        format!(
            "bag {}: topic {}: message {}",
            self.bag.display(),
            self.topic,
            self.index.saturating_sub(1)
        )
    }

    fn storage_error(&self, e: Error) -> Error {
        Error::format(
            format!(
                "bag {}: topic {}: message {}",
                self.bag.display(),
                self.topic,
                self.index
            ),
            e.to_string(),
        )
    }
}

/// [`ScanSource`] over a PointCloud2 topic: one message is one scan.
pub struct PointCloudSource {
    ctx: MessageContext,
    reader: MessageReader,
    sensor: SensorModel,
    skipped: SkipCounts,
    last_skip: Option<String>,
    capacity: usize,
}

impl PointCloudSource {
    /// The error text of the most recent skipped message, to show next to the counts.
    pub fn last_skip_reason(&self) -> Option<&str> {
        self.last_skip.as_deref()
    }
}

impl ScanSource for PointCloudSource {
    fn next_scan(&mut self) -> Option<Result<Scan>> {
        loop {
            let raw = match self.reader.next()? {
                Ok(m) => m,
                Err(e) => return Some(Err(self.ctx.storage_error(e))),
            };
            self.ctx.index += 1;
            let pc: cdr::PointCloud2 = match cdr::decode(&raw.data) {
                Ok(pc) => pc,
                Err(e) => {
                    self.skipped.add("corrupt PointCloud2 message");
                    self.last_skip = Some(format!("{}: {e}", self.ctx.location()));
                    continue;
                }
            };
            // A layout without x/y/z is not a corrupt message but the wrong data: stop.
            let layout = match pointcloud::CloudLayout::new(&pc) {
                Ok(l) => l,
                Err(e) => return Some(Err(Error::format(self.ctx.location(), e))),
            };
            let mut points: Vec<Point> = Vec::with_capacity(self.capacity);
            match pointcloud::decode_points(&pc, &layout, &mut points) {
                Ok(timestamp_s) => {
                    self.capacity = self.capacity.max(points.len());
                    return Some(Ok(Scan {
                        timestamp_s,
                        sensor: self.sensor,
                        points,
                        partial: false,
                    }));
                }
                Err(e) => {
                    self.skipped
                        .add("PointCloud2 with inconsistent size or times");
                    self.last_skip = Some(format!("{}: {e}", self.ctx.location()));
                }
            }
        }
    }

    fn skipped(&self) -> SkipCounts {
        self.skipped.clone()
    }
}

/// One decoded `velodyne_msgs/msg/VelodyneScan`.
#[derive(Debug, Clone)]
pub struct VelodyneScanMessage {
    /// Header stamp, seconds.
    pub stamp_s: f64,
    /// Header frame.
    pub frame_id: String,
    /// Storage receive time, seconds.
    pub log_time_s: f64,
    /// 0-based index of the message on its topic.
    pub index: u64,
    packets: Vec<cdr::VelodynePacket>,
}

impl VelodyneScanMessage {
    /// The raw packets: `(packet stamp in seconds, UDP payload)`.
    pub fn packets(&self) -> impl Iterator<Item = (f64, &[u8; cdr::VELODYNE_PACKET_BYTES])> {
        self.packets
            .iter()
            .map(|p| (p.stamp.as_secs_f64(), &p.data))
    }

    /// Number of packets.
    pub fn num_packets(&self) -> usize {
        self.packets.len()
    }
}

/// Reads the messages of a VelodyneScan topic; corrupt messages are skipped and counted.
pub struct VelodyneScanReader {
    ctx: MessageContext,
    reader: MessageReader,
    skipped: SkipCounts,
    last_skip: Option<String>,
}

impl VelodyneScanReader {
    /// `bag B: topic T`, for error texts.
    pub fn topic_location(&self) -> String {
        self.ctx.topic_location()
    }

    /// What was skipped so far.
    pub fn skipped(&self) -> &SkipCounts {
        &self.skipped
    }

    /// The error text of the most recent skipped message.
    pub fn last_skip_reason(&self) -> Option<&str> {
        self.last_skip.as_deref()
    }
}

impl Iterator for VelodyneScanReader {
    type Item = Result<VelodyneScanMessage>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            let raw = match self.reader.next()? {
                Ok(m) => m,
                Err(e) => return Some(Err(self.ctx.storage_error(e))),
            };
            self.ctx.index += 1;
            match cdr::decode::<cdr::VelodyneScan>(&raw.data) {
                Ok(msg) => {
                    return Some(Ok(VelodyneScanMessage {
                        stamp_s: msg.header.stamp.as_secs_f64(),
                        frame_id: msg.header.frame_id,
                        log_time_s: raw.log_time_ns as f64 * 1e-9,
                        index: self.ctx.index - 1,
                        packets: msg.packets,
                    }))
                }
                Err(e) => {
                    self.skipped.add("corrupt VelodyneScan message");
                    self.last_skip = Some(format!("{}: {e}", self.ctx.location()));
                }
            }
        }
    }
}
