"""ROS 2 message types as Cyclone DDS IDL structs, with the DDS type names rmw_cyclonedds uses
(`pkg::msg::dds_::Type_`), for the interop peers.

`uint8[]` fields are read and written as one `bytes` object: Cyclone's Python binding (11.0) turns
`types.sequence[types.uint8]` into a list of ints, ~20 ms of CPU for each 2.5 MB image, more than the
transport takes, which a C or C++ reader (rmw_cyclonedds) never pays. The wire form is the same (a length,
then the bytes: cyclonedds/idl/_machinery.py, BytesMachine and PlainCdrV2SequenceOfPrimitiveMachine), and
the type object still says sequence<uint8>."""
from dataclasses import dataclass

from cyclonedds.idl import IdlStruct, _builder, _machinery, types

_machine_for_type = _builder.Builder._machine_for_type.__func__


def _bytes_for_uint8_sequences(cls, _type, memberid_muflag, add_size_header, use_version_2):
    if isinstance(_type, types.sequence) and _type.subtype in (types.uint8, types.byte):
        return _machinery.BytesMachine(bound=_type.max_length)
    return _machine_for_type(cls, _type, memberid_muflag, add_size_header, use_version_2)


_builder.Builder._machine_for_type = classmethod(_bytes_for_uint8_sequences)


def valid(samples):
    """The data samples of a `take`: Cyclone also returns `InvalidSample`s, which carry only a state
    change (a writer unregistered or disposed, as when its participant ends)."""
    from cyclonedds.internal import InvalidSample

    return [s for s in samples if not isinstance(s, InvalidSample)]


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: types.int32
    nanosec: types.uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class Image(IdlStruct, typename="sensor_msgs::msg::dds_::Image_"):
    header: Header
    height: types.uint32
    width: types.uint32
    encoding: str
    is_bigendian: types.uint8
    step: types.uint32
    data: types.sequence[types.uint8]


@dataclass
class RegionOfInterest(IdlStruct, typename="sensor_msgs::msg::dds_::RegionOfInterest_"):
    x_offset: types.uint32
    y_offset: types.uint32
    height: types.uint32
    width: types.uint32
    do_rectify: bool


@dataclass
class CameraInfo(IdlStruct, typename="sensor_msgs::msg::dds_::CameraInfo_"):
    header: Header
    height: types.uint32
    width: types.uint32
    distortion_model: str
    d: types.sequence[types.float64]
    k: types.array[types.float64, 9]
    r: types.array[types.float64, 9]
    p: types.array[types.float64, 12]
    binning_x: types.uint32
    binning_y: types.uint32
    roi: RegionOfInterest


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: types.float64
    y: types.float64
    z: types.float64


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: types.float64
    y: types.float64
    z: types.float64
    w: types.float64


@dataclass
class Transform(IdlStruct, typename="geometry_msgs::msg::dds_::Transform_"):
    translation: Vector3
    rotation: Quaternion


@dataclass
class TransformStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TransformStamped_"):
    header: Header
    child_frame_id: str
    transform: Transform


@dataclass
class TFMessage(IdlStruct, typename="tf2_msgs::msg::dds_::TFMessage_"):
    transforms: types.sequence[TransformStamped]


@dataclass
class DisparityImage(IdlStruct, typename="stereo_msgs::msg::dds_::DisparityImage_"):
    header: Header
    image: Image
    f: types.float32
    t: types.float32
    valid_window: RegionOfInterest
    min_disparity: types.float32
    max_disparity: types.float32
    delta_d: types.float32


@dataclass
class PointField(IdlStruct, typename="sensor_msgs::msg::dds_::PointField_"):
    name: str
    offset: types.uint32
    datatype: types.uint8
    count: types.uint32


@dataclass
class PointCloud2(IdlStruct, typename="sensor_msgs::msg::dds_::PointCloud2_"):
    header: Header
    height: types.uint32
    width: types.uint32
    fields: types.sequence[PointField]
    is_bigendian: bool
    point_step: types.uint32
    row_step: types.uint32
    data: types.sequence[types.uint8]
    is_dense: bool
