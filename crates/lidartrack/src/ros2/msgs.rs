//! The ROS 2 messages the node exchanges, as serde structs whose field order is the CDR
//! layout of their interface definitions (`.msg` files of `sensor_msgs`, `nav_msgs`,
//! `geometry_msgs`, `autoware_perception_msgs` 1.x, `visualization_msgs`, `diagnostic_msgs`,
//! as of ROS 2 Jazzy). The wire encoding itself is the `cdr-encoding` crate's, the same one
//! the bag reader uses; [`crate::formats::rosbag::cdr`] already declares the small shared
//! types (header, time, vectors), which are reused here.
//!
//! DDS matches topics by type name only, so a field added or moved in a later release of a
//! package breaks the exchange silently; the names and layouts here are checked byte for byte
//! against Cyclone DDS's own encoding of the same messages (tests/integration/ros2).

use serde::{Deserialize, Serialize};

/// `tf2_msgs/msg/TFMessage`.
pub use crate::formats::rosbag::cdr::TfMessage;
pub use crate::formats::rosbag::cdr::{
    GeoPose as Pose, Header, PointField, Quaternion, Time, TransformStamped, Vector3,
    VelodynePacket, VelodyneScan,
};

/// `sensor_msgs/msg/PointCloud2`, owning its point records (the bag reader borrows them).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PointCloud2 {
    /// Stamp and frame.
    pub header: Header,
    /// Rows (1 for an unorganised cloud).
    pub height: u32,
    /// Points per row.
    pub width: u32,
    /// Record layout.
    pub fields: Vec<PointField>,
    /// Byte order of the point records.
    pub is_bigendian: bool,
    /// Bytes per point record.
    pub point_step: u32,
    /// Bytes per row.
    pub row_step: u32,
    /// The point records.
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
    /// True when no point is invalid (NaN).
    pub is_dense: bool,
}

impl PointCloud2 {
    /// The same message with its records borrowed, as the shared decoder takes it.
    pub fn borrowed(&self) -> crate::formats::rosbag::cdr::PointCloud2<'_> {
        crate::formats::rosbag::cdr::PointCloud2 {
            header: self.header.clone(),
            height: self.height,
            width: self.width,
            fields: self.fields.clone(),
            is_bigendian: self.is_bigendian,
            point_step: self.point_step,
            row_step: self.row_step,
            data: &self.data,
            is_dense: self.is_dense,
        }
    }
}

/// `geometry_msgs/msg/PoseWithCovariance` (covariance row-major over x y z roll pitch yaw).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    /// The pose.
    pub pose: Pose,
    /// 6 × 6 covariance, row-major.
    #[serde(with = "fixed_f64")]
    pub covariance: [f64; 36],
}

/// `geometry_msgs/msg/Twist`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Twist {
    /// Linear velocity, m/s.
    pub linear: Vector3,
    /// Angular velocity, rad/s.
    pub angular: Vector3,
}

/// `geometry_msgs/msg/TwistWithCovariance`; also the layout of `AccelWithCovariance`
/// (linear and angular acceleration, m/s² and rad/s²).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    /// The twist.
    pub twist: Twist,
    /// 6 × 6 covariance, row-major.
    #[serde(with = "fixed_f64")]
    pub covariance: [f64; 36],
}

impl Default for PoseWithCovariance {
    fn default() -> Self {
        Self {
            pose: Pose::default(),
            covariance: [0.0; 36],
        }
    }
}

impl Default for TwistWithCovariance {
    fn default() -> Self {
        Self {
            twist: Twist::default(),
            covariance: [0.0; 36],
        }
    }
}

/// `nav_msgs/msg/Odometry`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Odometry {
    /// Stamp and the parent (world) frame.
    pub header: Header,
    /// The body (vehicle) frame whose pose this is.
    pub child_frame_id: String,
    /// Body → world pose.
    pub pose: PoseWithCovariance,
    /// Body velocity, in the child frame.
    pub twist: TwistWithCovariance,
}

/// `unique_identifier_msgs/msg/UUID`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Uuid {
    /// The 16 bytes (a fixed array: no length on the wire).
    pub uuid: [u8; 16],
}

/// `autoware_perception_msgs/msg/ObjectClassification`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ObjectClassification {
    /// One of the `LABEL_*` constants.
    pub label: u8,
    /// Its probability.
    pub probability: f32,
}

impl ObjectClassification {
    /// `UNKNOWN`.
    pub const LABEL_UNKNOWN: u8 = 0;
    /// `CAR`.
    pub const LABEL_CAR: u8 = 1;
    /// `PEDESTRIAN`.
    pub const LABEL_PEDESTRIAN: u8 = 7;
}

/// `autoware_perception_msgs/msg/TrackedObjectKinematics`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TrackedObjectKinematics {
    /// World pose and its covariance.
    pub pose_with_covariance: PoseWithCovariance,
    /// Velocity in the object's own frame (x along its heading), and its covariance.
    pub twist_with_covariance: TwistWithCovariance,
    /// Acceleration (the constant-velocity model has none: zeros).
    pub acceleration_with_covariance: TwistWithCovariance,
    /// `UNAVAILABLE` 0, `SIGN_UNKNOWN` 1, `AVAILABLE` 2.
    pub orientation_availability: u8,
    /// True when the object is not moving.
    pub is_stationary: bool,
}

/// `geometry_msgs/msg/Point32`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point32 {
    /// x, metres.
    pub x: f32,
    /// y, metres.
    pub y: f32,
    /// z, metres.
    pub z: f32,
}

/// `autoware_perception_msgs/msg/Shape`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Shape {
    /// `BOUNDING_BOX` 0, `CYLINDER` 1, `POLYGON` 2.
    #[serde(rename = "type")]
    pub shape_type: u8,
    /// `geometry_msgs/Polygon` (its only member, `points`), for `POLYGON` shapes.
    pub footprint: Vec<Point32>,
    /// Length, width, height, metres.
    pub dimensions: Vector3,
}

/// `autoware_perception_msgs/msg/TrackedObject`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TrackedObject {
    /// The track's identity.
    pub object_id: Uuid,
    /// Probability that the object exists.
    pub existence_probability: f32,
    /// Class hypotheses.
    pub classification: Vec<ObjectClassification>,
    /// Pose, twist, acceleration.
    pub kinematics: TrackedObjectKinematics,
    /// Box.
    pub shape: Shape,
}

/// `autoware_perception_msgs/msg/TrackedObjects`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TrackedObjects {
    /// The scan's stamp and the world frame.
    pub header: Header,
    /// The objects.
    pub objects: Vec<TrackedObject>,
}

/// `std_msgs/msg/ColorRGBA`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ColorRgba {
    /// Red, 0–1.
    pub r: f32,
    /// Green, 0–1.
    pub g: f32,
    /// Blue, 0–1.
    pub b: f32,
    /// Alpha, 0–1.
    pub a: f32,
}

/// `builtin_interfaces/msg/Duration`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Duration {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds.
    pub nanosec: u32,
}

/// `sensor_msgs/msg/CompressedImage` (a marker's texture; empty here).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct CompressedImage {
    /// Stamp and frame.
    pub header: Header,
    /// `jpeg`, `png`, ...
    pub format: String,
    /// The image bytes.
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
}

/// `visualization_msgs/msg/UVCoordinate`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct UvCoordinate {
    /// u.
    pub u: f32,
    /// v.
    pub v: f32,
}

/// `visualization_msgs/msg/MeshFile`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MeshFile {
    /// File name.
    pub filename: String,
    /// Its bytes.
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
}

/// `visualization_msgs/msg/Marker`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Marker {
    /// Stamp and frame.
    pub header: Header,
    /// Namespace.
    pub ns: String,
    /// Id within the namespace.
    pub id: i32,
    /// `ARROW` 0, `CUBE` 1, `TEXT_VIEW_FACING` 9, ...
    #[serde(rename = "type")]
    pub marker_type: i32,
    /// `ADD` 0, `DELETE` 2, `DELETEALL` 3.
    pub action: i32,
    /// Pose.
    pub pose: Pose,
    /// Scale, metres.
    pub scale: Vector3,
    /// Colour.
    pub color: ColorRgba,
    /// How long the marker stays without an update.
    pub lifetime: Duration,
    /// Whether it moves with its frame.
    pub frame_locked: bool,
    /// Points (arrows: start and end).
    pub points: Vec<Vector3>,
    /// Per-point colours.
    pub colors: Vec<ColorRgba>,
    /// Texture resource.
    pub texture_resource: String,
    /// Texture.
    pub texture: CompressedImage,
    /// Texture coordinates.
    pub uv_coordinates: Vec<UvCoordinate>,
    /// Text (`TEXT_VIEW_FACING`).
    pub text: String,
    /// Mesh resource.
    pub mesh_resource: String,
    /// Mesh file.
    pub mesh_file: MeshFile,
    /// Mesh materials.
    pub mesh_use_embedded_materials: bool,
}

impl Marker {
    /// `ARROW`.
    pub const ARROW: i32 = 0;
    /// `CUBE`.
    pub const CUBE: i32 = 1;
    /// `TEXT_VIEW_FACING`.
    pub const TEXT_VIEW_FACING: i32 = 9;
    /// `ADD`.
    pub const ADD: i32 = 0;
    /// `DELETEALL`.
    pub const DELETEALL: i32 = 3;
}

/// `visualization_msgs/msg/MarkerArray`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MarkerArray {
    /// The markers.
    pub markers: Vec<Marker>,
}

/// `diagnostic_msgs/msg/KeyValue`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct KeyValue {
    /// Key.
    pub key: String,
    /// Value.
    pub value: String,
}

/// `diagnostic_msgs/msg/DiagnosticStatus`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// `OK` 0, `WARN` 1, `ERROR` 2, `STALE` 3.
    pub level: u8,
    /// Component name.
    pub name: String,
    /// Summary.
    pub message: String,
    /// Hardware id.
    pub hardware_id: String,
    /// The counters.
    pub values: Vec<KeyValue>,
}

impl DiagnosticStatus {
    /// `OK`.
    pub const OK: u8 = 0;
    /// `WARN`.
    pub const WARN: u8 = 1;
}

/// `diagnostic_msgs/msg/DiagnosticArray`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct DiagnosticArray {
    /// Stamp.
    pub header: Header,
    /// One status per component.
    pub status: Vec<DiagnosticStatus>,
}

/// Serde for `float64[36]` (serde's own arrays stop at 32; CDR writes the bare elements).
mod fixed_f64 {
    use serde::de::{Deserializer, Error, SeqAccess, Visitor};
    use serde::ser::{SerializeTuple, Serializer};

    pub fn serialize<S: Serializer>(v: &[f64; 36], s: S) -> Result<S::Ok, S::Error> {
        let mut t = s.serialize_tuple(36)?;
        for x in v {
            t.serialize_element(x)?;
        }
        t.end()
    }

    struct V;
    impl<'de> Visitor<'de> for V {
        type Value = [f64; 36];
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("36 float64")
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<[f64; 36], A::Error> {
            let mut out = [0.0; 36];
            for (i, slot) in out.iter_mut().enumerate() {
                *slot = seq
                    .next_element()?
                    .ok_or_else(|| A::Error::invalid_length(i, &self))?;
            }
            Ok(out)
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 36], D::Error> {
        d.deserialize_tuple(36, V)
    }
}
