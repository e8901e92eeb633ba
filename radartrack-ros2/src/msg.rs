//! The ROS 2 messages radartrack publishes, as serde structs whose fields follow the `.msg` definitions in
//! order, so that a CDR serializer gives exactly the bytes a ROS 2 node sends (see [`crate::cdr`]).
//!
//! Names on the wire: a ROS 2 type `pkg/msg/Name` is the DDS type `pkg::msg::dds_::Name_`
//! ([`TypeName::dds_name`]); every nested type is named the same way by the IDL a DDS peer generates.

use serde::{Deserialize, Serialize};
use serde_big_array::BigArray;

/// A ROS 2 message type: its package and name, and the `ros2msg` definition tools such as Foxglove read
/// from an MCAP schema.
pub trait TypeName {
    /// Package, e.g. `geometry_msgs`.
    const PACKAGE: &'static str;
    /// Type name, e.g. `TwistWithCovarianceStamped`.
    const NAME: &'static str;
    /// The message definition with its dependencies appended (the `ros2msg` schema encoding).
    const DEFINITION: &'static str;

    /// `pkg/msg/Name`, as ROS 2 tools print it.
    fn ros_name() -> String {
        format!("{}/msg/{}", Self::PACKAGE, Self::NAME)
    }

    /// `pkg::msg::dds_::Name_`, the DDS type name a ROS 2 middleware registers.
    fn dds_name() -> String {
        format!("{}::msg::dds_::{}_", Self::PACKAGE, Self::NAME)
    }
}

/// `builtin_interfaces/msg/Time`: seconds and nanoseconds since the epoch of the clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Time {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds within the second, 0 to 999,999,999.
    pub nanosec: u32,
}

impl Time {
    /// The time `seconds` after the epoch, rounded to the nanosecond; negative or non-finite values give
    /// zero and values past 2038 saturate (ROS 2's `int32 sec`).
    pub fn from_seconds(seconds: f64) -> Self {
        if !seconds.is_finite() || seconds <= 0.0 {
            return Self::default();
        }
        if seconds >= f64::from(i32::MAX) + 1.0 {
            return Self { sec: i32::MAX, nanosec: 999_999_999 };
        }
        // Whole seconds first: the fraction of an f64 is exact, its product with 1e9 keeps the nanoseconds.
        let whole = seconds.floor();
        let nanos = ((seconds - whole) * 1e9).round();
        let (whole, nanos) = if nanos >= 1e9 { (whole + 1.0, 0.0) } else { (whole, nanos) };
        // whole is in 0..=i32::MAX and nanos in 0..1e9, checked above, so the casts are exact.
        let (sec, nanosec) = (whole as i64, nanos as u32);
        Self { sec: i32::try_from(sec).unwrap_or(i32::MAX), nanosec }
    }

    /// Seconds since the epoch.
    pub fn as_seconds(self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Header {
    /// When the data was captured.
    pub stamp: Time,
    /// The coordinate frame the data is in.
    pub frame_id: String,
}

/// `geometry_msgs/msg/Vector3`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vector3 {
    /// x component.
    pub x: f64,
    /// y component.
    pub y: f64,
    /// z component.
    pub z: f64,
}

/// `geometry_msgs/msg/Twist`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Twist {
    /// Linear velocity, m/s.
    pub linear: Vector3,
    /// Angular velocity, rad/s.
    pub angular: Vector3,
}

/// `geometry_msgs/msg/TwistWithCovariance`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    /// The twist.
    pub twist: Twist,
    /// Row-major 6 × 6 covariance of (vx, vy, vz, ωx, ωy, ωz). A fixed array: CDR writes no length.
    #[serde(with = "BigArray")]
    pub covariance: [f64; 36],
}

/// The definitions of `std_msgs/Header` and `builtin_interfaces/Time`, which every stamped message's full
/// definition (ROS 2's `.msg` text with its dependencies, as MCAP and rosbag2 store it) ends its own part with.
macro_rules! header_definitions {
    () => {
        "\
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
"
    };
}

/// `geometry_msgs/msg/TwistWithCovarianceStamped`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovarianceStamped {
    /// Capture time and frame.
    pub header: Header,
    /// Velocity and covariance.
    pub twist: TwistWithCovariance,
}

impl TypeName for TwistWithCovarianceStamped {
    const PACKAGE: &'static str = "geometry_msgs";
    const NAME: &'static str = "TwistWithCovarianceStamped";
    const DEFINITION: &'static str = concat!(
        "\
std_msgs/Header header
geometry_msgs/TwistWithCovariance twist
",
        header_definitions!(),
        "\
================================================================================
MSG: geometry_msgs/TwistWithCovariance
geometry_msgs/Twist twist
float64[36] covariance
================================================================================
MSG: geometry_msgs/Twist
Vector3  linear
Vector3  angular
================================================================================
MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z
"
    );
}

/// `sensor_msgs/msg/PointField`: one field of a [`PointCloud2`] point.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct PointField {
    /// Field name.
    pub name: String,
    /// Byte offset inside the point.
    pub offset: u32,
    /// Data type: one of the `PointField::*` constants.
    pub datatype: u8,
    /// Number of elements.
    pub count: u32,
}

impl PointField {
    /// `uint8`.
    pub const UINT8: u8 = 2;
    /// `float32`.
    pub const FLOAT32: u8 = 7;
    /// `float64`.
    pub const FLOAT64: u8 = 8;
}

/// `sensor_msgs/msg/PointCloud2`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct PointCloud2 {
    /// Capture time and frame.
    pub header: Header,
    /// Rows (1 for an unordered cloud).
    pub height: u32,
    /// Points per row.
    pub width: u32,
    /// Layout of one point.
    pub fields: Vec<PointField>,
    /// Byte order of `data`.
    pub is_bigendian: bool,
    /// Bytes per point.
    pub point_step: u32,
    /// Bytes per row.
    pub row_step: u32,
    /// The points, `point_step` bytes each.
    pub data: Vec<u8>,
    /// No invalid (NaN) points.
    pub is_dense: bool,
}

impl TypeName for PointCloud2 {
    const PACKAGE: &'static str = "sensor_msgs";
    const NAME: &'static str = "PointCloud2";
    const DEFINITION: &'static str = concat!(
        "\
std_msgs/Header header
uint32 height
uint32 width
PointField[] fields
bool    is_bigendian
uint32  point_step
uint32  row_step
uint8[] data
bool is_dense
",
        header_definitions!(),
        "\
================================================================================
MSG: sensor_msgs/PointField
uint8 INT8    = 1
uint8 UINT8   = 2
uint8 INT16   = 3
uint8 UINT16  = 4
uint8 INT32   = 5
uint8 UINT32  = 6
uint8 FLOAT32 = 7
uint8 FLOAT64 = 8
string name
uint32 offset
uint8  datatype
uint32 count
"
    );
}

/// `diagnostic_msgs/msg/KeyValue`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct KeyValue {
    /// Name of the value.
    pub key: String,
    /// The value, as text.
    pub value: String,
}

/// `diagnostic_msgs/msg/DiagnosticStatus`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// `OK`, `WARN`, `ERROR` or `STALE`.
    pub level: u8,
    /// What is being reported on, e.g. `radartrack: capture`.
    pub name: String,
    /// A one-line summary.
    pub message: String,
    /// Which device.
    pub hardware_id: String,
    /// The figures.
    pub values: Vec<KeyValue>,
}

impl DiagnosticStatus {
    /// Level: working as it should.
    pub const OK: u8 = 0;
    /// Level: working, with a problem worth a look.
    pub const WARN: u8 = 1;
    /// Level: not working.
    pub const ERROR: u8 = 2;
    /// Level: no recent information.
    pub const STALE: u8 = 3;
}

/// `diagnostic_msgs/msg/DiagnosticArray`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    /// When the figures were taken.
    pub header: Header,
    /// One status per component.
    pub status: Vec<DiagnosticStatus>,
}

impl TypeName for DiagnosticArray {
    const PACKAGE: &'static str = "diagnostic_msgs";
    const NAME: &'static str = "DiagnosticArray";
    const DEFINITION: &'static str = concat!(
        "\
std_msgs/Header header
DiagnosticStatus[] status
",
        header_definitions!(),
        "\
================================================================================
MSG: diagnostic_msgs/DiagnosticStatus
byte OK=0
byte WARN=1
byte ERROR=2
byte STALE=3
byte level
string name
string message
string hardware_id
KeyValue[] values
================================================================================
MSG: diagnostic_msgs/KeyValue
string key
string value
"
    );
}

#[cfg(test)]
#[allow(clippy::float_cmp, reason = "exact values on both sides")]
mod tests {
    use super::*;

    #[test]
    fn dds_type_names_follow_the_ros2_middleware_convention() {
        assert_eq!(
            TwistWithCovarianceStamped::dds_name(),
            "geometry_msgs::msg::dds_::TwistWithCovarianceStamped_"
        );
        assert_eq!(PointCloud2::ros_name(), "sensor_msgs/msg/PointCloud2");
        assert_eq!(DiagnosticArray::dds_name(), "diagnostic_msgs::msg::dds_::DiagnosticArray_");
    }

    #[test]
    fn time_splits_seconds_and_nanoseconds() {
        assert_eq!(Time::from_seconds(1.5), Time { sec: 1, nanosec: 500_000_000 });
        assert_eq!(
            Time::from_seconds(1_765_000_000.25),
            Time { sec: 1_765_000_000, nanosec: 250_000_000 }
        );
        let t = Time::from_seconds(1_765_000_000.123_456_7);
        assert_eq!(t.sec, 1_765_000_000);
        assert!(t.nanosec.abs_diff(123_456_700) < 500, "within the f64's resolution: {t:?}");
        assert_eq!(Time::from_seconds(0.999_999_999_9), Time { sec: 1, nanosec: 0 });
        assert_eq!(Time::from_seconds(-3.0), Time::default());
        assert_eq!(Time::from_seconds(f64::NAN), Time::default());
        assert_eq!(Time::from_seconds(1e12).sec, i32::MAX);
    }
}
