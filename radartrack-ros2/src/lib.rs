//! ROS 2 for radartrack without a ROS installation: the messages a ROS 2 robot consumes, built from
//! radartrack's estimates, point clouds and capture figures, CDR-encoded with serde exactly as a ROS 2 node
//! sends them; and, with the `dds` feature, a publisher on DDS (the pure-Rust `ros2-client` on RustDDS).
//!
//! - [`msg`]: `geometry_msgs/msg/TwistWithCovarianceStamped`, `sensor_msgs/msg/PointCloud2`,
//!   `diagnostic_msgs/msg/DiagnosticArray` and the types inside them, field for field.
//! - [`convert`]: [`SpeedEstimate`](radartrack_core::SpeedEstimate) → twists in REP-103 axes with their
//!   6 × 6 covariance (REP-145), points → `PointCloud2` (layout in [`convert::point_fields`]), capture
//!   health → `DiagnosticArray`.
//! - [`cdr`]: the encapsulated CDR bytes of any of them (the MCAP writer of `radartrack-cli` uses it too).
//! - `sink` (feature `dds`): `Ros2Sink` publishes them on `<ns>/phase/twist`, `<ns>/doppler/twist`,
//!   `<ns>/points` and `/diagnostics`.

pub mod cdr;
pub mod convert;
pub mod msg;
#[cfg(feature = "dds")]
pub mod sink;

#[cfg(feature = "dds")]
pub use sink::{Ros2Error, Ros2Options, Ros2Sink, domain_id_from_env};
