"""ROS 2 message types for Cyclone DDS (Python), written from the ROS 2 interface definitions
(sensor_msgs, nav_msgs, geometry_msgs, autoware_perception_msgs 1.x, visualization_msgs,
diagnostic_msgs, Jazzy). They are the independent side of lidartrack's ROS 2 tests: Cyclone's
own CDR encoder and decoder, and the DDS type names (`pkg::msg::dds_::Type_`) ROS 2 uses."""

from dataclasses import dataclass, field

from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import array, float32, float64, int32, sequence, uint8, uint16, uint32


def _t(pkg, name):
    return f"{pkg}::msg::dds_::{name}_"


@dataclass
class Time(IdlStruct, typename=_t("builtin_interfaces", "Time")):
    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
class Duration(IdlStruct, typename=_t("builtin_interfaces", "Duration")):
    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
class Header(IdlStruct, typename=_t("std_msgs", "Header")):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class PointField(IdlStruct, typename=_t("sensor_msgs", "PointField")):
    name: str = ""
    offset: uint32 = 0
    datatype: uint8 = 0
    count: uint32 = 1


@dataclass
class PointCloud2(IdlStruct, typename=_t("sensor_msgs", "PointCloud2")):
    header: Header = field(default_factory=Header)
    height: uint32 = 0
    width: uint32 = 0
    fields: sequence[PointField] = field(default_factory=list)
    is_bigendian: bool = False
    point_step: uint32 = 0
    row_step: uint32 = 0
    data: sequence[uint8] = field(default_factory=bytes)
    is_dense: bool = False


@dataclass
class TruncatedPointCloud2(IdlStruct, typename=_t("sensor_msgs", "PointCloud2")):
    """A cloud cut after its header: what a broken publisher or a mismatched type sends."""
    header: Header = field(default_factory=Header)


@dataclass
class Vector3(IdlStruct, typename=_t("geometry_msgs", "Vector3")):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class Point(IdlStruct, typename=_t("geometry_msgs", "Point")):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class Point32(IdlStruct, typename=_t("geometry_msgs", "Point32")):
    x: float32 = 0.0
    y: float32 = 0.0
    z: float32 = 0.0


@dataclass
class Quaternion(IdlStruct, typename=_t("geometry_msgs", "Quaternion")):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0
    w: float64 = 1.0


@dataclass
class Pose(IdlStruct, typename=_t("geometry_msgs", "Pose")):
    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@dataclass
class PoseWithCovariance(IdlStruct, typename=_t("geometry_msgs", "PoseWithCovariance")):
    pose: Pose = field(default_factory=Pose)
    covariance: array[float64, 36] = field(default_factory=lambda: [0.0] * 36)


@dataclass
class Twist(IdlStruct, typename=_t("geometry_msgs", "Twist")):
    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@dataclass
class TwistWithCovariance(IdlStruct, typename=_t("geometry_msgs", "TwistWithCovariance")):
    twist: Twist = field(default_factory=Twist)
    covariance: array[float64, 36] = field(default_factory=lambda: [0.0] * 36)


@dataclass
class Accel(IdlStruct, typename=_t("geometry_msgs", "Accel")):
    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@dataclass
class AccelWithCovariance(IdlStruct, typename=_t("geometry_msgs", "AccelWithCovariance")):
    accel: Accel = field(default_factory=Accel)
    covariance: array[float64, 36] = field(default_factory=lambda: [0.0] * 36)


@dataclass
class Odometry(IdlStruct, typename=_t("nav_msgs", "Odometry")):
    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    pose: PoseWithCovariance = field(default_factory=PoseWithCovariance)
    twist: TwistWithCovariance = field(default_factory=TwistWithCovariance)


@dataclass
class UUID(IdlStruct, typename=_t("unique_identifier_msgs", "UUID")):
    uuid: array[uint8, 16] = field(default_factory=lambda: [0] * 16)


@dataclass
class ObjectClassification(IdlStruct, typename=_t("autoware_perception_msgs", "ObjectClassification")):
    label: uint8 = 0
    probability: float32 = 0.0


@dataclass
class TrackedObjectKinematics(IdlStruct, typename=_t("autoware_perception_msgs", "TrackedObjectKinematics")):
    pose_with_covariance: PoseWithCovariance = field(default_factory=PoseWithCovariance)
    twist_with_covariance: TwistWithCovariance = field(default_factory=TwistWithCovariance)
    acceleration_with_covariance: AccelWithCovariance = field(default_factory=AccelWithCovariance)
    orientation_availability: uint8 = 0
    is_stationary: bool = False


@dataclass
class Polygon(IdlStruct, typename=_t("geometry_msgs", "Polygon")):
    points: sequence[Point32] = field(default_factory=list)


@dataclass
class Shape(IdlStruct, typename=_t("autoware_perception_msgs", "Shape")):
    type: uint8 = 0
    footprint: Polygon = field(default_factory=Polygon)
    dimensions: Vector3 = field(default_factory=Vector3)


@dataclass
class TrackedObject(IdlStruct, typename=_t("autoware_perception_msgs", "TrackedObject")):
    object_id: UUID = field(default_factory=UUID)
    existence_probability: float32 = 0.0
    classification: sequence[ObjectClassification] = field(default_factory=list)
    kinematics: TrackedObjectKinematics = field(default_factory=TrackedObjectKinematics)
    shape: Shape = field(default_factory=Shape)


@dataclass
class TrackedObjects(IdlStruct, typename=_t("autoware_perception_msgs", "TrackedObjects")):
    header: Header = field(default_factory=Header)
    objects: sequence[TrackedObject] = field(default_factory=list)


@dataclass
class ColorRGBA(IdlStruct, typename=_t("std_msgs", "ColorRGBA")):
    r: float32 = 0.0
    g: float32 = 0.0
    b: float32 = 0.0
    a: float32 = 0.0


@dataclass
class CompressedImage(IdlStruct, typename=_t("sensor_msgs", "CompressedImage")):
    header: Header = field(default_factory=Header)
    format: str = ""
    data: sequence[uint8] = field(default_factory=bytes)


@dataclass
class UVCoordinate(IdlStruct, typename=_t("visualization_msgs", "UVCoordinate")):
    u: float32 = 0.0
    v: float32 = 0.0


@dataclass
class MeshFile(IdlStruct, typename=_t("visualization_msgs", "MeshFile")):
    filename: str = ""
    data: sequence[uint8] = field(default_factory=bytes)


@dataclass
class Marker(IdlStruct, typename=_t("visualization_msgs", "Marker")):
    header: Header = field(default_factory=Header)
    ns: str = ""
    id: int32 = 0
    type: int32 = 0
    action: int32 = 0
    pose: Pose = field(default_factory=Pose)
    scale: Vector3 = field(default_factory=Vector3)
    color: ColorRGBA = field(default_factory=ColorRGBA)
    lifetime: Duration = field(default_factory=Duration)
    frame_locked: bool = False
    points: sequence[Point] = field(default_factory=list)
    colors: sequence[ColorRGBA] = field(default_factory=list)
    texture_resource: str = ""
    texture: CompressedImage = field(default_factory=CompressedImage)
    uv_coordinates: sequence[UVCoordinate] = field(default_factory=list)
    text: str = ""
    mesh_resource: str = ""
    mesh_file: MeshFile = field(default_factory=MeshFile)
    mesh_use_embedded_materials: bool = False


@dataclass
class MarkerArray(IdlStruct, typename=_t("visualization_msgs", "MarkerArray")):
    markers: sequence[Marker] = field(default_factory=list)


@dataclass
class KeyValue(IdlStruct, typename=_t("diagnostic_msgs", "KeyValue")):
    key: str = ""
    value: str = ""


@dataclass
class DiagnosticStatus(IdlStruct, typename=_t("diagnostic_msgs", "DiagnosticStatus")):
    level: uint8 = 0
    name: str = ""
    message: str = ""
    hardware_id: str = ""
    values: sequence[KeyValue] = field(default_factory=list)


@dataclass
class DiagnosticArray(IdlStruct, typename=_t("diagnostic_msgs", "DiagnosticArray")):
    header: Header = field(default_factory=Header)
    status: sequence[DiagnosticStatus] = field(default_factory=list)


@dataclass
class Transform(IdlStruct, typename=_t("geometry_msgs", "Transform")):
    translation: Vector3 = field(default_factory=Vector3)
    rotation: Quaternion = field(default_factory=Quaternion)


@dataclass
class TransformStamped(IdlStruct, typename=_t("geometry_msgs", "TransformStamped")):
    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    transform: Transform = field(default_factory=Transform)


@dataclass
class TFMessage(IdlStruct, typename=_t("tf2_msgs", "TFMessage")):
    transforms: sequence[TransformStamped] = field(default_factory=list)


@dataclass
class VelodynePacket(IdlStruct, typename=_t("velodyne_msgs", "VelodynePacket")):
    stamp: Time = field(default_factory=Time)
    data: array[uint8, 1206] = field(default_factory=lambda: [0] * 1206)


@dataclass
class VelodyneScan(IdlStruct, typename=_t("velodyne_msgs", "VelodyneScan")):
    header: Header = field(default_factory=Header)
    packets: sequence[VelodynePacket] = field(default_factory=list)
