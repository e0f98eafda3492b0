//! A live ROS 2 node (feature `ros2`): point clouds and the ego pose in from DDS topics,
//! tracked objects, markers and diagnostics out, through the same [`crate::pipeline::Pipeline`]
//! as `lidartrack run`. No ROS installation is needed: DDS (RTPS over UDP) is spoken by the
//! pure-Rust `rustdds` through `ros2-client`.
//!
//! - In: `sensor_msgs/msg/PointCloud2` (any driver's layout, fields read by name as the bag
//!   reader does) or `velodyne_msgs/msg/VelodyneScan` (raw packets, decoded here); the ego pose
//!   from `nav_msgs/msg/Odometry` or `/tf` (`tf2_msgs/msg/TFMessage`, the chain from the world
//!   frame to the vehicle frame).
//! - Out, per scan, stamped with the cloud's header stamp, in the world frame:
//!   `autoware_perception_msgs/msg/TrackedObjects` and `visualization_msgs/msg/MarkerArray`;
//!   once a second `diagnostic_msgs/msg/DiagnosticArray` on `/diagnostics` and a status line.
//! - Bad input never stops the node: a message that does not decode, a cloud without x/y/z or
//!   whose sizes lie, a stamp that goes backwards, a scan with no pose: each is counted
//!   ([`NodeStats`]) and the node goes on. A stamp more than [`RESET_JUMP_S`] back (a bag
//!   played again) resets the tracker; later ids continue above the earlier ones.
//!
//! [`run_node`] runs until the stop flag is set (Ctrl-C/SIGTERM) or, with an idle timeout, until
//! no cloud has come for that long; with an output folder it writes the same track files as
//! `run`.

mod convert;
pub mod msgs;
mod node;
mod publish;
mod source;

pub use convert::{track_uuid, tracked_objects, uuid_track_id};
pub use node::{run_node, NodeReport};
pub use source::NodeStats;

use std::path::PathBuf;

/// A backward jump of the cloud stamps larger than this (seconds) is a restarted recording:
/// the tracker starts again instead of skipping every scan until time catches up.
pub const RESET_JUMP_S: f64 = 1.0;

/// The DDS domain a ROS 2 node joins when none is given: `ROS_DOMAIN_ID` as ROS 2 reads it
/// (unset or empty: 0). An error names the variable when its value is not a domain id.
pub fn domain_id_from_env() -> crate::error::Result<u16> {
    match std::env::var("ROS_DOMAIN_ID") {
        Ok(v) if !v.trim().is_empty() => v
            .trim()
            .parse::<u16>()
            .ok()
            .filter(|d| *d <= 232)
            .ok_or_else(|| {
                crate::error::Error::invalid(
                    "ROS_DOMAIN_ID",
                    format!("'{v}' is not a domain id in [0, 232]"),
                )
            }),
        _ => Ok(0),
    }
}

/// What the node subscribes to for its points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PointsType {
    /// `sensor_msgs/msg/PointCloud2`.
    #[default]
    PointCloud2,
    /// `velodyne_msgs/msg/VelodyneScan` (raw packets).
    VelodyneScan,
}

/// Where the ego pose (vehicle → world) comes from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PoseInput {
    /// `nav_msgs/msg/Odometry` on this topic (header frame = world, child frame = vehicle).
    Odometry(String),
    /// `/tf` and `/tf_static`: the chain from `world_frame` down to `vehicle_frame`.
    Tf,
    /// No pose: the vehicle frame is the world frame.
    None,
}

/// Options of [`run_node`]; the CLI's `lidartrack ros2` flags map to these one to one.
#[derive(Debug, Clone)]
pub struct NodeOptions {
    /// Node name (namespace `/`).
    pub node_name: String,
    /// DDS domain id (`ROS_DOMAIN_ID`).
    pub domain_id: u16,
    /// Use only the network interfaces with these addresses (all when empty).
    pub only_networks: Vec<std::net::IpAddr>,
    /// Points topic.
    pub points_topic: String,
    /// Its type.
    pub points_type: PointsType,
    /// Subscribe to the points reliably (default best effort, as drivers publish sensor data).
    pub points_reliable: bool,
    /// Ego pose source.
    pub pose: PoseInput,
    /// World frame: the frame of the outputs, and the top of the `/tf` chain.
    pub world_frame: String,
    /// Vehicle frame: the bottom of the `/tf` chain.
    pub vehicle_frame: String,
    /// How long a cloud waits for a pose at or after its stamp, seconds (then the newest pose
    /// is held and the wait is counted).
    pub pose_wait_s: f64,
    /// Output topics.
    pub objects_topic: String,
    /// MarkerArray topic.
    pub markers_topic: String,
    /// DiagnosticArray topic.
    pub diagnostics_topic: String,
    /// Seconds between status lines and diagnostics.
    pub status_period_s: f64,
    /// End after this long without a cloud, seconds (`None`: run until stopped).
    pub idle_timeout_s: Option<f64>,
    /// Also write `tracks.csv` and `tracks.jsonl` here at the end, as `run` does.
    pub out_dir: Option<PathBuf>,
}

impl Default for NodeOptions {
    fn default() -> Self {
        Self {
            node_name: "lidartrack".into(),
            domain_id: 0,
            only_networks: Vec::new(),
            points_topic: "/points".into(),
            points_type: PointsType::PointCloud2,
            points_reliable: false,
            pose: PoseInput::Odometry("/odom".into()),
            world_frame: "map".into(),
            vehicle_frame: "base_link".into(),
            pose_wait_s: 0.1,
            objects_topic: "/lidartrack/objects".into(),
            markers_topic: "/lidartrack/markers".into(),
            diagnostics_topic: "/diagnostics".into(),
            status_period_s: 1.0,
            idle_timeout_s: None,
            out_dir: None,
        }
    }
}
