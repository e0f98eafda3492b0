//! CDR decoding of the ROS 2 messages lidartrack reads: raw message bytes (as stored in a bag,
//! with their 4-byte encapsulation header) in, typed Rust structs out.
//!
//! The wire format itself (alignment, strings, sequences, byte order) is handled by the
//! `cdr-encoding` crate (the CDR layer of RustDDS), which borrows byte blobs instead of copying
//! them and checks every length against the remaining input, so a corrupt length field gives an
//! error rather than a huge allocation. This file only declares the message layouts and reads
//! the encapsulation header, which says the byte order.
//!
//! Structs may stop before the end of a message: CDR fields are sequential, so trailing fields we
//! do not need (an Odometry's covariances and twist) are simply not read.

use byteorder::{BigEndian, LittleEndian};
use serde::{Deserialize, Serialize};

/// Why a message could not be decoded.
type DecodeError = String;

/// Byte order of a CDR payload, from its encapsulation header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ByteOrder {
    /// `CDR_LE` (representation id 0x0001), what every ROS 2 machine writes in practice.
    Little,
    /// `CDR_BE` (representation id 0x0000).
    Big,
}

/// Splits a serialized message into its byte order and payload.
pub fn encapsulation(bytes: &[u8]) -> Result<(ByteOrder, &[u8]), DecodeError> {
    if bytes.len() < 4 {
        return Err(format!(
            "message is {} bytes, shorter than the 4-byte CDR encapsulation header",
            bytes.len()
        ));
    }
    // Representation ids from the DDS-XTypes spec: 0 CDR_BE, 1 CDR_LE, 2 PL_CDR_BE, 3 PL_CDR_LE.
    // ROS 2 messages are plain (final) structs, for which the parameter-list forms never occur.
    let order = match (bytes[0], bytes[1]) {
        (0, 0) => ByteOrder::Big,
        (0, 1) => ByteOrder::Little,
        (a, b) => {
            return Err(format!(
                "unsupported CDR encapsulation 0x{a:02x}{b:02x} (expected 0x0000 CDR_BE or 0x0001 CDR_LE)"
            ))
        }
    };
    Ok((order, &bytes[4..]))
}

/// Decodes one message of type `T` from its serialized bytes (encapsulation header included).
pub fn decode<'de, T: Deserialize<'de>>(bytes: &'de [u8]) -> Result<T, DecodeError> {
    let (order, payload) = encapsulation(bytes)?;
    let res = match order {
        ByteOrder::Little => cdr_encoding::from_bytes::<T, LittleEndian>(payload),
        ByteOrder::Big => cdr_encoding::from_bytes::<T, BigEndian>(payload),
    };
    res.map(|(v, _)| v)
        .map_err(|e| format!("CDR decoding failed: {e}"))
}

/// Serializes `value` as a ROS 2 message (encapsulation header + payload) in the given byte
/// order. Used for writing rosbag2 files and test bags.
pub fn encode<T: Serialize>(value: &T, order: ByteOrder) -> Result<Vec<u8>, DecodeError> {
    let (header, body) = match order {
        ByteOrder::Little => (
            [0u8, 1, 0, 0],
            cdr_encoding::to_vec::<T, LittleEndian>(value),
        ),
        ByteOrder::Big => ([0u8, 0, 0, 0], cdr_encoding::to_vec::<T, BigEndian>(value)),
    };
    let body = body.map_err(|e| format!("CDR encoding failed: {e}"))?;
    let mut out = Vec::with_capacity(4 + body.len());
    out.extend_from_slice(&header);
    out.extend_from_slice(&body);
    Ok(out)
}

/// `builtin_interfaces/msg/Time`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Time {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds within the second.
    pub nanosec: u32,
}

impl Time {
    /// The time in seconds.
    pub fn as_secs_f64(&self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }

    /// The time in nanoseconds.
    pub fn as_nanos(&self) -> i64 {
        self.sec as i64 * 1_000_000_000 + self.nanosec as i64
    }

    /// A time from seconds (rounded to the nanosecond).
    pub fn from_secs_f64(t_s: f64) -> Self {
        let ns = (t_s * 1e9).round() as i64;
        Self {
            sec: ns.div_euclid(1_000_000_000) as i32,
            nanosec: ns.rem_euclid(1_000_000_000) as u32,
        }
    }
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Header {
    /// Acquisition time.
    pub stamp: Time,
    /// Coordinate frame of the data.
    pub frame_id: String,
}

/// `sensor_msgs/msg/PointField`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PointField {
    /// Field name (`x`, `intensity`, `ring`, ...).
    pub name: String,
    /// Byte offset within a point record.
    pub offset: u32,
    /// Datatype code: 1 INT8, 2 UINT8, 3 INT16, 4 UINT16, 5 INT32, 6 UINT32, 7 FLOAT32, 8 FLOAT64.
    pub datatype: u8,
    /// Number of elements (1 for scalars).
    pub count: u32,
}

/// `sensor_msgs/msg/PointCloud2`, with the point records borrowed from the message bytes.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PointCloud2<'a> {
    /// Stamp and frame.
    pub header: Header,
    /// Rows (1 for an unorganised cloud).
    pub height: u32,
    /// Points per row.
    pub width: u32,
    /// Record layout.
    pub fields: Vec<PointField>,
    /// Byte order of the point records (independent of the CDR byte order).
    pub is_bigendian: bool,
    /// Bytes per point record.
    pub point_step: u32,
    /// Bytes per row.
    pub row_step: u32,
    /// The point records.
    #[serde(borrow, with = "serde_bytes")]
    pub data: &'a [u8],
    /// True when no point is invalid (NaN).
    pub is_dense: bool,
}

/// Size in bytes of one raw Velodyne data packet (UDP payload).
pub const VELODYNE_PACKET_BYTES: usize = 1206;

/// `velodyne_msgs/msg/VelodynePacket`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VelodynePacket {
    /// Time the packet was received.
    pub stamp: Time,
    /// The UDP payload (a fixed-size `uint8[1206]`: no length prefix on the wire).
    #[serde(with = "fixed_array")]
    pub data: [u8; VELODYNE_PACKET_BYTES],
}

/// `velodyne_msgs/msg/VelodyneScan`: one revolution (or so) of raw packets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VelodyneScan {
    /// Stamp and frame.
    pub header: Header,
    /// The packets in arrival order.
    pub packets: Vec<VelodynePacket>,
}

/// `geometry_msgs/msg/Point` or `Vector3`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vector3 {
    /// x, metres.
    pub x: f64,
    /// y, metres.
    pub y: f64,
    /// z, metres.
    pub z: f64,
}

/// `geometry_msgs/msg/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Self {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

impl Quaternion {
    /// Heading (rotation about +z), radians, for the usual z-y-x (yaw-pitch-roll) convention.
    pub fn yaw_rad(&self) -> f64 {
        let (x, y, z, w) = (self.x, self.y, self.z, self.w);
        (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
    }

    /// A pure rotation about +z by `yaw_rad`.
    pub fn from_yaw(yaw_rad: f64) -> Self {
        let (s, c) = (yaw_rad / 2.0).sin_cos();
        Self {
            x: 0.0,
            y: 0.0,
            z: s,
            w: c,
        }
    }

    /// Hamilton product `self * other`.
    pub fn mul(&self, o: &Quaternion) -> Quaternion {
        let (a, b) = (self, o);
        Quaternion {
            w: a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
            x: a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
            y: a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
            z: a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w,
        }
    }

    /// Rotates vector `v` by this (unit) quaternion.
    pub fn rotate(&self, v: &Vector3) -> Vector3 {
        let p = Quaternion {
            x: v.x,
            y: v.y,
            z: v.z,
            w: 0.0,
        };
        let conj = Quaternion {
            x: -self.x,
            y: -self.y,
            z: -self.z,
            w: self.w,
        };
        let r = self.mul(&p).mul(&conj);
        Vector3 {
            x: r.x,
            y: r.y,
            z: r.z,
        }
    }
}

/// `geometry_msgs/msg/Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct GeoPose {
    /// Position, metres.
    pub position: Vector3,
    /// Orientation.
    pub orientation: Quaternion,
}

/// `geometry_msgs/msg/PoseStamped`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PoseStamped {
    /// Stamp and the frame the pose is expressed in.
    pub header: Header,
    /// The pose.
    pub pose: GeoPose,
}

/// The leading part of `nav_msgs/msg/Odometry` (covariances and twist are not read).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct OdometryPose {
    /// Stamp and the parent (world) frame.
    pub header: Header,
    /// The body frame whose pose this is.
    pub child_frame_id: String,
    /// `pose.pose` (the first member of `PoseWithCovariance`).
    pub pose: GeoPose,
}

/// `geometry_msgs/msg/Transform`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Transform {
    /// Translation, metres.
    pub translation: Vector3,
    /// Rotation.
    pub rotation: Quaternion,
}

/// `geometry_msgs/msg/TransformStamped`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TransformStamped {
    /// Stamp and parent frame.
    pub header: Header,
    /// Child frame.
    pub child_frame_id: String,
    /// Child → parent transform.
    pub transform: Transform,
}

/// `tf2_msgs/msg/TFMessage`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TfMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}

/// Serde support for fixed-size arrays longer than serde's built-in 32 (CDR writes them as the
/// bare elements, which is serde's tuple form).
pub(crate) mod fixed_array {
    use serde::de::{Deserializer, Error, SeqAccess, Visitor};
    use serde::ser::{SerializeTuple, Serializer};

    pub fn serialize<S: Serializer, const N: usize>(v: &[u8; N], s: S) -> Result<S::Ok, S::Error> {
        let mut t = s.serialize_tuple(N)?;
        for b in v {
            t.serialize_element(b)?;
        }
        t.end()
    }

    struct ArrayVisitor<const N: usize>;

    impl<'de, const N: usize> Visitor<'de> for ArrayVisitor<N> {
        type Value = [u8; N];
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            write!(f, "an array of {N} bytes")
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
            let mut out = [0u8; N];
            for (i, slot) in out.iter_mut().enumerate() {
                *slot = seq
                    .next_element()?
                    .ok_or_else(|| A::Error::invalid_length(i, &self))?;
            }
            Ok(out)
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>, const N: usize>(
        d: D,
    ) -> Result<[u8; N], D::Error> {
        d.deserialize_tuple(N, ArrayVisitor::<N>)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A hand-assembled little-endian PointCloud2 header checks the alignment rules independently
    /// of the crate's serializer: after `frame_id` ("ab\0", 3 bytes at payload offset 12) the u32
    /// `height` is padded to offset 16.
    #[test]
    fn decodes_hand_built_message_with_padding() {
        let mut b = vec![0u8, 1, 0, 0];
        b.extend_from_slice(&5i32.to_le_bytes()); // stamp.sec
        b.extend_from_slice(&7u32.to_le_bytes()); // stamp.nanosec
        b.extend_from_slice(&3u32.to_le_bytes()); // frame_id length incl. NUL
        b.extend_from_slice(b"ab\0");
        b.push(0); // pad to 4
        b.extend_from_slice(&1u32.to_le_bytes()); // height
        b.extend_from_slice(&2u32.to_le_bytes()); // width
        b.extend_from_slice(&0u32.to_le_bytes()); // no fields
        b.push(1); // is_bigendian
        b.extend_from_slice(&[0, 0, 0]); // pad
        b.extend_from_slice(&4u32.to_le_bytes()); // point_step
        b.extend_from_slice(&8u32.to_le_bytes()); // row_step
        b.extend_from_slice(&2u32.to_le_bytes()); // data length
        b.extend_from_slice(&[9, 8]);
        b.push(1); // is_dense
        let pc: PointCloud2 = decode(&b).unwrap();
        assert_eq!(pc.header.stamp, Time { sec: 5, nanosec: 7 });
        assert_eq!(pc.header.frame_id, "ab");
        assert_eq!(
            (pc.height, pc.width, pc.point_step, pc.row_step),
            (1, 2, 4, 8)
        );
        assert!(pc.is_bigendian && pc.is_dense);
        assert_eq!(pc.data, &[9, 8]);
        // Our encoder writes the very same bytes.
        assert_eq!(encode(&pc, ByteOrder::Little).unwrap(), b);
    }

    #[test]
    fn big_endian_round_trip_and_bad_header() {
        let msg = PoseStamped {
            header: Header {
                stamp: Time::from_secs_f64(12.5),
                frame_id: "map".into(),
            },
            pose: GeoPose {
                position: Vector3 {
                    x: 1.0,
                    y: 2.0,
                    z: 3.0,
                },
                orientation: Quaternion::from_yaw(0.5),
            },
        };
        let be = encode(&msg, ByteOrder::Big).unwrap();
        assert_eq!(&be[..4], &[0, 0, 0, 0]);
        let back: PoseStamped = decode(&be).unwrap();
        assert_eq!(back, msg);
        assert!((back.pose.orientation.yaw_rad() - 0.5).abs() < 1e-12);
        assert!(decode::<PoseStamped>(&[0, 1])
            .unwrap_err()
            .contains("shorter"));
        assert!(decode::<PoseStamped>(&[0, 7, 0, 0])
            .unwrap_err()
            .contains("encapsulation"));
        // A length field claiming far more bytes than present is an error, not an allocation.
        let mut bad = encode(&msg, ByteOrder::Little).unwrap();
        bad[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(decode::<PoseStamped>(&bad).is_err());
    }

    #[test]
    fn quaternion_rotation_matches_yaw() {
        let q = Quaternion::from_yaw(std::f64::consts::FRAC_PI_2);
        let v = q.rotate(&Vector3 {
            x: 1.0,
            y: 0.0,
            z: 0.0,
        });
        assert!(v.x.abs() < 1e-12 && (v.y - 1.0).abs() < 1e-12);
        let q2 = q.mul(&q);
        assert!((q2.yaw_rad().abs() - std::f64::consts::PI).abs() < 1e-12);
    }
}
