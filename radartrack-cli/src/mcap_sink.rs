//! Estimates as an MCAP file that Foxglove and ROS 2 tools read: one `geometry_msgs/msg/TwistWithCovarianceStamped`
//! per frame and estimator, CDR-encoded, on `/radartrack/phase/twist` and `/radartrack/doppler/twist`.
//!
//! The twist is in REP-103 axes of the radar's frame (`frame_id` "radar": x forward, y left, z up). Linear
//! velocity is filled; the unestimated terms (z and the angular block) carry a large variance, the common
//! convention for "not measured". The phase estimator measures speed along the Doppler heading, so its twist
//! points along that heading with the phase speed's variance on both planar axes.

use std::{borrow::Cow, collections::BTreeMap, fs, io::BufWriter, path::Path};

use anyhow::Context as _;
use radartrack_core::{SpeedEstimate, radar_to_rep103, radar_to_rep103_covariance};

/// The ROS 2 message definition (ros2msg schema encoding, dependencies appended as ROS 2 tools expect).
pub(crate) const TWIST_SCHEMA: &str = "\
std_msgs/Header header
geometry_msgs/TwistWithCovariance twist
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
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
";

/// Variance given to quantities that are not estimated, (m/s)² or (rad/s)².
pub(crate) const UNKNOWN_VARIANCE: f64 = 1e6;

/// Topic of the phase-based twist.
pub(crate) const PHASE_TOPIC: &str = "/radartrack/phase/twist";
/// Topic of the Doppler-based twist.
pub(crate) const DOPPLER_TOPIC: &str = "/radartrack/doppler/twist";

/// Writes estimates into an MCAP file through `<path>.partial`, renamed on [`finish`](Self::finish).
pub(crate) struct McapWriter {
    writer: mcap::Writer<BufWriter<fs::File>>,
    phase_channel: u16,
    doppler_channel: u16,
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
        let schema = writer.add_schema(
            "geometry_msgs/msg/TwistWithCovarianceStamped",
            "ros2msg",
            TWIST_SCHEMA.as_bytes(),
        )?;
        let meta = BTreeMap::new();
        let phase_channel = writer.add_channel(schema, PHASE_TOPIC, "cdr", &meta)?;
        let doppler_channel = writer.add_channel(schema, DOPPLER_TOPIC, "cdr", &meta)?;
        Ok(Self {
            writer,
            phase_channel,
            doppler_channel,
            sequence: 0,
            partial,
            path: path.to_path_buf(),
            buffer: Vec::new(),
        })
    }

    pub(crate) fn write(&mut self, e: &SpeedEstimate) -> anyhow::Result<()> {
        let stamp_ns = (e.timestamp_s.max(0.0) * 1e9).round() as u64;
        let heading = e.heading_rad.unwrap_or(0.0);
        if let Some(speed) = e.phase_speed_mps {
            let v = [speed * heading.sin(), speed * heading.cos()];
            let var = e.phase_sigma_mps.map_or(UNKNOWN_VARIANCE, |s| s * s);
            let twist = Twist {
                stamp_ns,
                linear_mps: radar_to_rep103(v),
                planar_covariance: [var, 0.0, 0.0, var],
            };
            self.emit(self.phase_channel, stamp_ns, &twist)?;
        }
        if let (Some(v), Some(c)) = (e.velocity_mps, e.velocity_covariance) {
            let twist = Twist {
                stamp_ns,
                linear_mps: radar_to_rep103(v),
                planar_covariance: radar_to_rep103_covariance(c),
            };
            self.emit(self.doppler_channel, stamp_ns, &twist)?;
        }
        Ok(())
    }

    fn emit(&mut self, channel_id: u16, stamp_ns: u64, twist: &Twist) -> anyhow::Result<()> {
        self.buffer.clear();
        twist.encode_cdr(&mut self.buffer);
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

/// The fields of one `TwistWithCovarianceStamped` that radartrack fills.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Twist {
    pub(crate) stamp_ns: u64,
    /// REP-103 (x forward, y left), m/s.
    pub(crate) linear_mps: [f64; 2],
    /// Row-major 2×2 covariance of `linear_mps`.
    pub(crate) planar_covariance: [f64; 4],
}

impl Twist {
    /// CDR (little endian, XCDR1) encoding, alignment counted from after the 4-byte encapsulation header.
    pub(crate) fn encode_cdr(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&[0x00, 0x01, 0x00, 0x00]);
        let sec = i32::try_from(self.stamp_ns / 1_000_000_000).unwrap_or(i32::MAX);
        let nanosec = (self.stamp_ns % 1_000_000_000) as u32;
        out.extend_from_slice(&sec.to_le_bytes());
        out.extend_from_slice(&nanosec.to_le_bytes());
        let frame_id = b"radar\0";
        out.extend_from_slice(&(frame_id.len() as u32).to_le_bytes());
        out.extend_from_slice(frame_id);
        let mut f64s = [0.0f64; 42];
        f64s[0] = self.linear_mps[0];
        f64s[1] = self.linear_mps[1];
        let cov = &mut f64s[6..];
        for i in 0..6 {
            cov[i * 6 + i] = UNKNOWN_VARIANCE;
        }
        let c = self.planar_covariance;
        (cov[0], cov[1], cov[6], cov[7]) = (c[0], c[1], c[2], c[3]);
        for value in f64s {
            while (out.len() - 4) % 8 != 0 {
                out.push(0);
            }
            out.extend_from_slice(&value.to_le_bytes());
        }
    }

    /// Decodes what [`encode_cdr`](Self::encode_cdr) wrote (for tests and readers of our own files).
    pub(crate) fn decode_cdr(buf: &[u8]) -> Option<(Self, [f64; 36])> {
        let body = buf.strip_prefix(&[0x00, 0x01, 0x00, 0x00])?;
        let u32_at =
            |o: usize| body.get(o..o + 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]));
        let sec = u64::from(u32_at(0)?);
        let nanosec = u64::from(u32_at(4)?);
        let len = u32_at(8)? as usize;
        let mut offset = (12 + len).next_multiple_of(8);
        let mut f = [0.0f64; 42];
        for value in &mut f {
            let bytes: [u8; 8] = body.get(offset..offset + 8)?.try_into().ok()?;
            *value = f64::from_le_bytes(bytes);
            offset += 8;
        }
        let mut cov = [0.0; 36];
        cov.copy_from_slice(&f[6..]);
        Some((
            Self {
                stamp_ns: sec * 1_000_000_000 + nanosec,
                linear_mps: [f[0], f[1]],
                planar_covariance: [cov[0], cov[1], cov[6], cov[7]],
            },
            cov,
        ))
    }
}

/// Reads every twist of `topic` back from an MCAP file (used by the tests, and a check a user can run).
pub(crate) fn read_twists(path: &Path, topic: &str) -> anyhow::Result<Vec<Twist>> {
    let bytes = fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut out = Vec::new();
    for message in mcap::MessageStream::new(&bytes)? {
        let message = message?;
        if message.channel.topic == topic {
            let data: Cow<'_, [u8]> = message.data;
            let (twist, _) =
                Twist::decode_cdr(&data).context("malformed TwistWithCovarianceStamped")?;
            out.push(twist);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cdr_layout_matches_the_ros2_message() {
        let t = Twist {
            stamp_ns: 1_500_000_000,
            linear_mps: [0.25, -0.01],
            planar_covariance: [1e-4, 0.0, 0.0, 2e-4],
        };
        let mut buf = Vec::new();
        t.encode_cdr(&mut buf);
        // header 4 + sec 4 + nanosec 4 + len 4 + "radar\0" 6 = 22, padded to 24 (20 after the header, aligned 8)
        // then 42 float64.
        assert_eq!(buf.len(), 4 + 24 + 42 * 8);
        assert_eq!(&buf[4..8], &1i32.to_le_bytes());
        assert_eq!(&buf[8..12], &500_000_000u32.to_le_bytes());
        assert_eq!(&buf[16..22], b"radar\0");
        let (back, cov) = Twist::decode_cdr(&buf).unwrap();
        assert_eq!(back, t);
        assert_eq!(cov[14], UNKNOWN_VARIANCE, "z variance");
        assert_eq!(cov[35], UNKNOWN_VARIANCE, "yaw-rate variance");
    }

    #[test]
    fn an_mcap_file_reads_back_with_the_mcap_crate() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("est.mcap");
        let mut w = McapWriter::create(&path).unwrap();
        for frame in 0..5u64 {
            let e = SpeedEstimate {
                frame,
                timestamp_s: frame as f64 * 0.1,
                phase_speed_mps: Some(0.3),
                phase_sigma_mps: Some(0.001),
                heading_rad: Some(0.0),
                velocity_mps: Some([0.0, 0.31]),
                velocity_covariance: Some([1e-4, 0.0, 0.0, 1e-4]),
                ..SpeedEstimate::default()
            };
            w.write(&e).unwrap();
        }
        assert!(!path.exists(), "only the .partial file exists before finish");
        w.finish().unwrap();
        let phase = read_twists(&path, PHASE_TOPIC).unwrap();
        let doppler = read_twists(&path, DOPPLER_TOPIC).unwrap();
        assert_eq!(phase.len(), 5);
        assert_eq!(doppler.len(), 5);
        assert!((phase[2].linear_mps[0] - 0.3).abs() < 1e-12, "forward is REP-103 x");
        assert!((doppler[4].linear_mps[0] - 0.31).abs() < 1e-12);
        assert_eq!(phase[3].stamp_ns, 300_000_000);
    }
}
