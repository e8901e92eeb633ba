//! Estimates as an MCAP file that Foxglove and ROS 2 tools read: one `geometry_msgs/msg/TwistWithCovarianceStamped`
//! per frame and estimator on `/radartrack/phase/twist` and `/radartrack/doppler/twist`, and (when given)
//! each frame's `sensor_msgs/msg/PointCloud2` on `/radartrack/points`.
//!
//! The messages are radartrack-ros2's, CDR-encoded by the same serde encoder the ROS 2 publisher uses, so a
//! file and a live topic carry the same bytes: REP-103 axes of the radar's frame (`frame_id` "radar": x
//! forward, y left, z up), the yaw rate as `angular.z`, the unmeasured terms (vz, the roll and pitch rates, and
//! the yaw rate when there is none) with a large variance; see
//! `radartrack_ros2::convert::twists` for how each method's velocity and covariance are filled.

use std::{collections::BTreeMap, fs, io::BufWriter, path::Path};

use anyhow::Context as _;
use radartrack_core::{Point, PointClass, SpeedEstimate};
use radartrack_ros2::{
    cdr,
    convert::{self, point_cloud},
    msg::{PointCloud2, TwistWithCovarianceStamped, TypeName},
};
use serde::Serialize;

/// Topic of the phase-based twist.
pub(crate) const PHASE_TOPIC: &str = "/radartrack/phase/twist";
/// Topic of the Doppler-based twist.
pub(crate) const DOPPLER_TOPIC: &str = "/radartrack/doppler/twist";
/// Topic of the point cloud.
pub(crate) const POINTS_TOPIC: &str = "/radartrack/points";
/// `header.frame_id` of every message.
pub(crate) const FRAME_ID: &str = "radar";

/// Writes estimates into an MCAP file through `<path>.partial`, renamed on [`finish`](Self::finish).
pub(crate) struct McapWriter {
    writer: mcap::Writer<BufWriter<fs::File>>,
    phase_channel: u16,
    doppler_channel: u16,
    points_channel: u16,
    sequence: u32,
    partial: std::path::PathBuf,
    path: std::path::PathBuf,
    buffer: Vec<u8>,
}

impl McapWriter {
    pub(crate) fn create(path: &Path) -> anyhow::Result<Self> {
        let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
        name.push(".partial");
        let partial = path.with_file_name(name);
        let file = fs::File::create(&partial)
            .with_context(|| format!("cannot create {}", partial.display()))?;
        let mut writer = mcap::WriteOptions::new()
            .compression(None)
            .profile("ros2")
            .create(BufWriter::new(file))
            .context("cannot start the MCAP file")?;
        let twist = writer.add_schema(
            &TwistWithCovarianceStamped::ros_name(),
            "ros2msg",
            TwistWithCovarianceStamped::DEFINITION.as_bytes(),
        )?;
        let cloud = writer.add_schema(
            &PointCloud2::ros_name(),
            "ros2msg",
            PointCloud2::DEFINITION.as_bytes(),
        )?;
        let meta = BTreeMap::new();
        let phase_channel = writer.add_channel(twist, PHASE_TOPIC, "cdr", &meta)?;
        let doppler_channel = writer.add_channel(twist, DOPPLER_TOPIC, "cdr", &meta)?;
        let points_channel = writer.add_channel(cloud, POINTS_TOPIC, "cdr", &meta)?;
        Ok(Self {
            writer,
            phase_channel,
            doppler_channel,
            points_channel,
            sequence: 0,
            partial,
            path: path.to_path_buf(),
            buffer: Vec::new(),
        })
    }

    /// Writes the frame's twists (those it has).
    pub(crate) fn write(&mut self, e: &SpeedEstimate) -> anyhow::Result<()> {
        let (phase, doppler) = convert::twists(e, FRAME_ID);
        if let Some(t) = phase {
            self.emit(self.phase_channel, e.timestamp_s, &t)?;
        }
        if let Some(t) = doppler {
            self.emit(self.doppler_channel, e.timestamp_s, &t)?;
        }
        Ok(())
    }

    /// Writes the frame's point cloud; `labels[i]` classifies `points[i]`.
    pub(crate) fn write_points(
        &mut self,
        stamp_s: f64,
        points: &[Point],
        labels: &[PointClass],
    ) -> anyhow::Result<()> {
        let cloud = point_cloud(stamp_s, FRAME_ID, points, labels);
        self.emit(self.points_channel, stamp_s, &cloud)
    }

    fn emit<T: Serialize>(
        &mut self,
        channel_id: u16,
        stamp_s: f64,
        message: &T,
    ) -> anyhow::Result<()> {
        self.buffer.clear();
        cdr::encode_into(message, &mut self.buffer).context("cannot encode an MCAP message")?;
        let stamp = radartrack_ros2::msg::Time::from_seconds(stamp_s);
        let stamp_ns =
            u64::try_from(stamp.sec).unwrap_or(0) * 1_000_000_000 + u64::from(stamp.nanosec);
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time: stamp_ns,
            publish_time: stamp_ns,
        };
        self.sequence = self.sequence.wrapping_add(1);
        self.writer
            .write_to_known_channel(&header, &self.buffer)
            .context("cannot write to the MCAP file")?;
        Ok(())
    }

    pub(crate) fn finish(mut self) -> anyhow::Result<()> {
        self.writer.finish().context("cannot finish the MCAP file")?;
        drop(self.writer);
        fs::rename(&self.partial, &self.path).with_context(|| {
            format!("cannot rename {} to {}", self.partial.display(), self.path.display())
        })?;
        Ok(())
    }
}

/// Reads every message of `topic` back from an MCAP file.
#[cfg(test)]
pub(crate) fn read_topic<T: serde::de::DeserializeOwned>(
    path: &Path,
    topic: &str,
) -> anyhow::Result<Vec<T>> {
    let bytes = fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut out = Vec::new();
    for message in mcap::MessageStream::new(&bytes)? {
        let message = message?;
        if message.channel.topic == topic {
            out.push(cdr::decode(&message.data)?);
        }
    }
    Ok(out)
}

#[cfg(test)]
#[allow(clippy::float_cmp, reason = "the rotation only permutes and negates: exact values")]
mod tests {
    use radartrack_ros2::convert::UNKNOWN_VARIANCE;

    use super::*;

    #[test]
    fn cdr_layout_matches_the_ros2_message() {
        let e = SpeedEstimate {
            timestamp_s: 1.5,
            doppler_speed_mps: Some(0.25),
            velocity_mps: Some([0.01, 0.25]),
            velocity_covariance: Some([2e-4, 0.0, 0.0, 1e-4]),
            ..SpeedEstimate::default()
        };
        let (_, doppler) = convert::twists(&e, FRAME_ID);
        let mut buf = Vec::new();
        cdr::encode_into(&doppler.unwrap(), &mut buf).unwrap();
        // header 4 + sec 4 + nanosec 4 + len 4 + "radar\0" 6 = 22, padded to 24 (20 after the header, aligned 8)
        // then 42 float64.
        assert_eq!(buf.len(), 4 + 24 + 42 * 8);
        assert_eq!(&buf[..4], &[0, 1, 0, 0]);
        assert_eq!(&buf[4..8], &1i32.to_le_bytes());
        assert_eq!(&buf[8..12], &500_000_000u32.to_le_bytes());
        assert_eq!(&buf[12..16], &6u32.to_le_bytes());
        assert_eq!(&buf[16..22], b"radar\0");
        let f64_at = |i: usize| f64::from_le_bytes(buf[28 + 8 * i..36 + 8 * i].try_into().unwrap());
        assert_eq!((f64_at(0), f64_at(1)), (0.25, -0.01), "REP-103: x forward, y left");
        let cov = |k: usize| f64_at(6 + k);
        assert_eq!((cov(0), cov(7)), (1e-4, 2e-4));
        assert_eq!(cov(14).to_bits(), UNKNOWN_VARIANCE.to_bits(), "z variance");
        assert_eq!(cov(35).to_bits(), UNKNOWN_VARIANCE.to_bits(), "yaw-rate variance");
    }

    #[test]
    fn an_mcap_file_reads_back_with_the_mcap_crate() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("est.mcap");
        let mut w = McapWriter::create(&path).unwrap();
        let points = [Point { range_m: 2.0, snr_db: 12.0, ..Point::default() }];
        for frame in 0..5u64 {
            let e = SpeedEstimate {
                frame,
                timestamp_s: frame as f64 * 0.1,
                phase_speed_mps: Some(0.3),
                phase_sigma_mps: Some(0.001),
                heading_rad: Some(0.0),
                doppler_speed_mps: Some(0.31),
                velocity_mps: Some([0.0, 0.31]),
                velocity_covariance: Some([1e-4, 0.0, 0.0, 1e-4]),
                ..SpeedEstimate::default()
            };
            w.write(&e).unwrap();
            w.write_points(e.timestamp_s, &points, &[PointClass::Static]).unwrap();
        }
        assert!(!path.exists(), "only the .partial file exists before finish");
        w.finish().unwrap();
        let phase: Vec<TwistWithCovarianceStamped> = read_topic(&path, PHASE_TOPIC).unwrap();
        let doppler: Vec<TwistWithCovarianceStamped> = read_topic(&path, DOPPLER_TOPIC).unwrap();
        let clouds: Vec<PointCloud2> = read_topic(&path, POINTS_TOPIC).unwrap();
        assert_eq!((phase.len(), doppler.len(), clouds.len()), (5, 5, 5));
        assert!((phase[2].twist.twist.linear.x - 0.3).abs() < 1e-12, "forward is REP-103 x");
        assert!((doppler[4].twist.twist.linear.x - 0.31).abs() < 1e-12);
        assert_eq!(
            phase[3].header.stamp,
            radartrack_ros2::msg::Time { sec: 0, nanosec: 300_000_000 }
        );
        assert_eq!(clouds[1].width, 1);
        assert_eq!(&clouds[1].data[..4], &2.0f32.to_le_bytes(), "2 m ahead");
    }
}
