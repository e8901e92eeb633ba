//! From radartrack's estimates, points and capture figures to ROS 2 messages.
//!
//! Axes: radartrack's radar frame is TI's (x right, y forward, z up); ROS messages use REP-103 axes of the
//! same radar frame (x forward, y left, z up), so x' = y, y' = −x, z' = z. Points carry the elevation the
//! elevated TX measures (z = 0 on configurations without it); the platform is taken to move horizontally, so
//! a velocity's z component is not observed.

use radartrack_core::{Point, PointClass, SpeedEstimate, rep103_from_radar};

use crate::msg::{
    DiagnosticArray, DiagnosticStatus, Header, KeyValue, PointCloud2, PointField, Time, Twist,
    TwistWithCovariance, TwistWithCovarianceStamped, Vector3,
};

/// Variance of what is not measured — vz and the whole angular block —, (m/s)² or (rad/s)²: large, as
/// REP-145 and robot_localization expect of an unmeasured quantity (they ignore it when fusing rather than
/// trust a zero), and finite, so a filter's matrix algebra stays defined.
pub const UNKNOWN_VARIANCE: f64 = 1e6;

/// The two twists of one frame: `(phase, doppler)`, each `None` when its method gave no estimate.
///
/// Both carry the radar's own linear velocity (the platform's, if the radar is rigidly mounted) in REP-103
/// axes of the radar frame, with a 6 × 6 row-major covariance of (vx, vy, vz, ωx, ωy, ωz): the planar 2 × 2
/// block is the estimate's, vz, ωx and ωy carry [`UNKNOWN_VARIANCE`], every cross term with them is zero.
/// The yaw rate (`angular.z`, counter-clockwise from above in both conventions) is the estimate's
/// `yaw_rate_rad_per_s` with its σ² where it has one, else 0 with [`UNKNOWN_VARIANCE`]. `header.stamp` is
/// the frame's capture time (`timestamp_s`).
///
/// - Doppler: `velocity_mps` and `velocity_covariance` rotated to REP-103 ([`rep103_from_radar`]).
/// - Phase: the phase method measures the speed along the heading it is given (the Doppler fit's), so the
///   velocity is `phase_speed · (sin α, cos α)` in the radar frame. Along the heading its variance is σ²;
///   across it, the heading's own uncertainty scaled to the phase speed, `(v / |v_D|)² · u⊥ᵀ P u⊥` from the
///   Doppler covariance P, never below σ². Without a heading (or its covariance, or with a Doppler velocity
///   too small to give a direction) the cross-heading variance is [`UNKNOWN_VARIANCE`]: the direction is
///   then not known, only the speed. A stationary phase estimate (speed 0) needs no direction: σ² on both.
pub fn twists(
    e: &SpeedEstimate,
    frame_id: &str,
) -> (Option<TwistWithCovarianceStamped>, Option<TwistWithCovarianceStamped>) {
    let header = Header { stamp: Time::from_seconds(e.timestamp_s), frame_id: frame_id.to_owned() };
    let yaw = e.yaw_rate_rad_per_s.zip(e.yaw_rate_sigma_rad_per_s);
    let phase = e.phase_speed_mps.map(|speed| {
        let (velocity, covariance) = phase_velocity(e, speed);
        let (linear, planar) = rep103_from_radar(velocity, covariance);
        stamped(header.clone(), linear, planar, yaw)
    });
    let doppler = match (e.doppler_speed_mps, e.velocity_mps, e.velocity_covariance) {
        (Some(_), Some(v), Some(p)) => {
            let (linear, planar) = rep103_from_radar(v, p);
            Some(stamped(header, linear, planar, yaw))
        }
        _ => None,
    };
    (phase, doppler)
}

/// Below this Doppler speed, m/s, its heading gives no direction for the phase speed.
const MIN_DIRECTION_SPEED_MPS: f64 = 1e-3;

/// The phase velocity and its 2 × 2 covariance in the radar frame (x right, y forward): the estimator's own
/// (`phase_velocity_mps`, `phase_velocity_covariance`) where it gives them, else derived from the phase speed
/// along the Doppler heading as [`twists`] describes.
fn phase_velocity(e: &SpeedEstimate, speed: f64) -> ([f64; 2], [f64; 4]) {
    if let (Some(v), Some(p)) = (e.phase_velocity_mps, e.phase_velocity_covariance) {
        // Symmetric to the bit, as a covariance must be on the wire.
        let off = 0.5 * (p[1] + p[2]);
        return (v, [p[0], off, off, p[3]]);
    }
    let along = e.phase_sigma_mps.map_or(UNKNOWN_VARIANCE, |s| s * s);
    let heading = e.heading_rad.unwrap_or(0.0);
    let (u, n) = ([heading.sin(), heading.cos()], [heading.cos(), -heading.sin()]);
    let across = if speed == 0.0 {
        along
    } else {
        match (e.heading_rad, e.velocity_mps, e.velocity_covariance) {
            (Some(_), Some(v), Some(p)) if v[0].hypot(v[1]) >= MIN_DIRECTION_SPEED_MPS => {
                let perp = n[0] * (p[0] * n[0] + p[1] * n[1]) + n[1] * (p[2] * n[0] + p[3] * n[1]);
                let scale = speed / v[0].hypot(v[1]);
                (scale * scale * perp.max(0.0)).max(along).min(UNKNOWN_VARIANCE)
            }
            _ => UNKNOWN_VARIANCE,
        }
    };
    // P = along·u·uᵀ + across·n·nᵀ, the off-diagonal computed once so that P is exactly symmetric.
    let c = |i: usize, j: usize| along * (u[i] * u[j]) + across * (n[i] * n[j]);
    let off = c(0, 1);
    ([speed * u[0], speed * u[1]], [c(0, 0), off, off, c(1, 1)])
}

/// `yaw`: the yaw rate and its σ, rad/s.
fn stamped(
    header: Header,
    linear: [f64; 2],
    planar: [f64; 4],
    yaw: Option<(f64, f64)>,
) -> TwistWithCovarianceStamped {
    let mut covariance = [0.0; 36];
    for i in 0..6 {
        covariance[i * 6 + i] = UNKNOWN_VARIANCE;
    }
    covariance[0] = planar[0];
    covariance[1] = planar[1];
    covariance[6] = planar[2];
    covariance[7] = planar[3];
    let mut angular = Vector3::default();
    if let Some((rate, sigma)) = yaw {
        angular.z = rate;
        covariance[35] = sigma * sigma;
    }
    TwistWithCovarianceStamped {
        header,
        twist: TwistWithCovariance {
            twist: Twist { linear: Vector3 { x: linear[0], y: linear[1], z: 0.0 }, angular },
            covariance,
        },
    }
}

/// Bytes per point of [`point_cloud`]: six fields, padded to a multiple of 4.
pub const POINT_STEP: u32 = 24;

/// The `label` field of a point: left out of the static/dynamic split by the gates (range, SNR, field of
/// view, leakage), or no fit this frame.
pub const LABEL_UNCLASSIFIED: u8 = 0;
/// The `label` field of a point: consistent with a static world seen from the moving radar.
pub const LABEL_STATIC: u8 = 1;
/// The `label` field of a point: moving (or a ghost).
pub const LABEL_DYNAMIC: u8 = 2;

/// The field layout of [`point_cloud`], little endian, [`POINT_STEP`] bytes a point:
///
/// | offset | name              | type    | meaning                                                  |
/// |-------:|-------------------|---------|----------------------------------------------------------|
/// | 0      | `x`               | float32 | forward, m (REP-103)                                     |
/// | 4      | `y`               | float32 | left, m                                                  |
/// | 8      | `z`               | float32 | up, m (0 on configurations without the elevated TX)      |
/// | 12     | `radial_velocity` | float32 | m/s along the line of sight, receding positive            |
/// | 16     | `snr`             | float32 | dB over the CFAR noise estimate                          |
/// | 20     | `label`           | uint8   | 0 unclassified, 1 static, 2 dynamic                       |
/// | 21–23  | (padding)         |         | zero                                                     |
pub fn point_fields() -> Vec<PointField> {
    let f32_field = |name: &str, offset| PointField {
        name: name.to_owned(),
        offset,
        datatype: PointField::FLOAT32,
        count: 1,
    };
    vec![
        f32_field("x", 0),
        f32_field("y", 4),
        f32_field("z", 8),
        f32_field("radial_velocity", 12),
        f32_field("snr", 16),
        PointField { name: "label".into(), offset: 20, datatype: PointField::UINT8, count: 1 },
    ]
}

/// The frame's point cloud as an unordered `PointCloud2` (height 1), in the layout of [`point_fields`].
/// `labels[i]` classifies `points[i]`; a point without a label is unclassified.
pub fn point_cloud(
    stamp_s: f64,
    frame_id: &str,
    points: &[Point],
    labels: &[PointClass],
) -> PointCloud2 {
    let mut data = Vec::with_capacity(points.len() * POINT_STEP as usize);
    for (i, p) in points.iter().enumerate() {
        let label = match labels.get(i) {
            Some(PointClass::Static) => LABEL_STATIC,
            Some(PointClass::Moving) => LABEL_DYNAMIC,
            Some(PointClass::Gated) | None => LABEL_UNCLASSIFIED,
        };
        // float32, as every ROS point-cloud consumer expects.
        let values = [
            p.y_m() as f32,
            -p.x_m() as f32,
            p.z_m() as f32,
            p.radial_velocity_mps as f32,
            p.snr_db as f32,
        ];
        for v in values {
            data.extend_from_slice(&v.to_le_bytes());
        }
        data.extend_from_slice(&[label, 0, 0, 0]);
    }
    let width = u32::try_from(points.len()).unwrap_or(u32::MAX);
    PointCloud2 {
        header: Header { stamp: Time::from_seconds(stamp_s), frame_id: frame_id.to_owned() },
        height: 1,
        width,
        fields: point_fields(),
        is_bigendian: false,
        point_step: POINT_STEP,
        row_step: POINT_STEP.saturating_mul(width),
        data,
        is_dense: points.iter().all(|p| p.range_m.is_finite() && p.azimuth_rad.is_finite()),
    }
}

/// What the capture has seen so far, totals since the start.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CaptureHealth {
    /// Frames processed.
    pub frames: u64,
    /// Frames with zero-filled bytes (packets lost).
    pub incomplete_frames: u64,
    /// Gaps in the card's byte stream (lost packets).
    pub packet_gaps: u64,
    /// Frames the capture dropped because processing fell behind.
    pub frames_dropped: u64,
    /// Frames with a phase estimate.
    pub phase_estimates: u64,
    /// Frames with a Doppler estimate.
    pub doppler_estimates: u64,
    /// Latency of the last frame from its last byte to its estimate, ms.
    pub latency_ms: f64,
    /// Largest latency so far, ms.
    pub max_latency_ms: f64,
    /// Messages the ROS 2 publisher dropped because the network did not keep up.
    pub messages_dropped: u64,
}

impl CaptureHealth {
    /// Counts one more frame with its estimate and latency (for sources without capture statistics).
    pub fn record(&mut self, e: &SpeedEstimate, latency_ms: f64) {
        self.frames += 1;
        self.incomplete_frames += u64::from(!e.complete);
        self.phase_estimates += u64::from(e.phase_speed_mps.is_some());
        self.doppler_estimates += u64::from(e.doppler_speed_mps.is_some());
        self.latency_ms = latency_ms;
        self.max_latency_ms = self.max_latency_ms.max(latency_ms);
    }
}

/// One `DiagnosticArray` with a status named `radartrack: capture`: `OK` when no frame since `previous`
/// was incomplete or dropped and no packet was lost, `WARN` otherwise; `STALE` when no frame came since
/// `previous`. The values are the totals, with their units in the key.
pub fn diagnostics(
    stamp_s: f64,
    hardware_id: &str,
    now: &CaptureHealth,
    previous: &CaptureHealth,
) -> DiagnosticArray {
    let new_frames = now.frames.saturating_sub(previous.frames);
    let new_losses = (now.incomplete_frames.saturating_sub(previous.incomplete_frames))
        + now.frames_dropped.saturating_sub(previous.frames_dropped)
        + now.packet_gaps.saturating_sub(previous.packet_gaps);
    let (level, message) = if new_frames == 0 {
        (DiagnosticStatus::STALE, "no frame since the last report".to_owned())
    } else if new_losses > 0 {
        (
            DiagnosticStatus::WARN,
            format!(
                "{new_frames} frames, data lost since the last report: {new_losses} incomplete, dropped or gaps"
            ),
        )
    } else {
        (DiagnosticStatus::OK, format!("{new_frames} frames since the last report, none lost"))
    };
    let kv = |key: &str, value: String| KeyValue { key: key.to_owned(), value };
    let values = vec![
        kv("frames", now.frames.to_string()),
        kv("incomplete_frames", now.incomplete_frames.to_string()),
        kv("packet_gaps", now.packet_gaps.to_string()),
        kv("frames_dropped", now.frames_dropped.to_string()),
        kv("phase_estimates", now.phase_estimates.to_string()),
        kv("doppler_estimates", now.doppler_estimates.to_string()),
        kv("latency_ms", format!("{:.3}", now.latency_ms)),
        kv("max_latency_ms", format!("{:.3}", now.max_latency_ms)),
        kv("ros2_messages_dropped", now.messages_dropped.to_string()),
    ];
    DiagnosticArray {
        header: Header { stamp: Time::from_seconds(stamp_s), frame_id: String::new() },
        status: vec![DiagnosticStatus {
            level,
            name: "radartrack: capture".into(),
            message,
            hardware_id: hardware_id.to_owned(),
            values,
        }],
    }
}

#[cfg(test)]
#[allow(
    clippy::float_cmp,
    reason = "the mapping only permutes, negates and casts: exact values on both sides"
)]
mod tests {
    use super::*;

    fn estimate() -> SpeedEstimate {
        SpeedEstimate {
            frame: 4,
            timestamp_s: 10.25,
            phase_speed_mps: Some(0.5),
            phase_sigma_mps: Some(0.01),
            doppler_speed_mps: Some(0.5),
            doppler_sigma_mps: Some(0.02),
            heading_rad: Some(0.0),
            velocity_mps: Some([0.0, 0.5]),
            velocity_covariance: Some([4e-4, 0.0, 0.0, 1e-4]),
            ..SpeedEstimate::default()
        }
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * (1.0 + a.abs().max(b.abs()))
    }

    #[test]
    fn forward_motion_is_rep103_x_with_the_unmeasured_terms_large() {
        let (phase, doppler) = twists(&estimate(), "radar");
        let d = doppler.unwrap();
        assert_eq!(d.header.frame_id, "radar");
        assert_eq!(d.header.stamp, Time { sec: 10, nanosec: 250_000_000 });
        assert_eq!(d.twist.twist.linear, Vector3 { x: 0.5, y: 0.0, z: 0.0 });
        let c = d.twist.covariance;
        // Radar x (right) variance 4e-4 becomes REP-103 y (left), radar y (forward) 1e-4 becomes x.
        assert!(close(c[0], 1e-4) && close(c[7], 4e-4), "{c:?}");
        for i in 2..6 {
            assert_eq!(c[i * 6 + i].to_bits(), UNKNOWN_VARIANCE.to_bits(), "diagonal {i}");
        }
        for (k, v) in c.iter().enumerate() {
            let (i, j) = (k / 6, k % 6);
            if i != j {
                assert_eq!(*v, 0.0, "off-diagonal ({i},{j})");
            }
        }
        let p = phase.unwrap();
        assert_eq!(p.twist.twist.linear, Vector3 { x: 0.5, y: 0.0, z: 0.0 });
        let c = p.twist.covariance;
        assert!(close(c[0], 1e-4), "along the heading: the phase sigma squared, {}", c[0]);
        // Across: (0.5/0.5)² · 4e-4 from the Doppler heading's uncertainty.
        assert!(close(c[7], 4e-4), "across the heading, {}", c[7]);
    }

    #[test]
    fn the_yaw_rate_is_angular_z_with_its_variance() {
        let turning = SpeedEstimate {
            yaw_rate_rad_per_s: Some(0.6),
            yaw_rate_sigma_rad_per_s: Some(0.003),
            ..estimate()
        };
        let (phase, doppler) = twists(&turning, "radar");
        for t in [phase.unwrap(), doppler.unwrap()] {
            assert_eq!(t.twist.twist.angular, Vector3 { x: 0.0, y: 0.0, z: 0.6 });
            assert!(close(t.twist.covariance[35], 9e-6), "{}", t.twist.covariance[35]);
            assert_eq!(t.twist.covariance[28].to_bits(), UNKNOWN_VARIANCE.to_bits(), "ωy");
        }
        let (phase, _) = twists(&estimate(), "radar");
        let p = phase.unwrap();
        assert_eq!(p.twist.twist.angular.z, 0.0);
        assert_eq!(p.twist.covariance[35].to_bits(), UNKNOWN_VARIANCE.to_bits(), "no yaw rate");
    }

    #[test]
    fn a_rightward_velocity_points_to_negative_y() {
        let e = SpeedEstimate {
            velocity_mps: Some([0.3, 0.4]),
            velocity_covariance: Some([1e-4, 2e-5, 2e-5, 3e-4]),
            heading_rad: Some(0.3f64.atan2(0.4)),
            phase_speed_mps: Some(0.5),
            ..estimate()
        };
        let (phase, doppler) = twists(&e, "radar");
        let d = doppler.unwrap();
        assert!(close(d.twist.twist.linear.x, 0.4) && close(d.twist.twist.linear.y, -0.3));
        let c = d.twist.covariance;
        // R = [[0, 1], [-1, 0]]: P' = [[p11, -p10], [-p01, p00]].
        assert!(close(c[0], 3e-4) && close(c[1], -2e-5) && close(c[6], -2e-5) && close(c[7], 1e-4));
        let p = phase.unwrap().twist;
        assert!(close(p.twist.linear.x, 0.4) && close(p.twist.linear.y, -0.3), "{p:?}");
        assert!(close(p.twist.linear.x.hypot(p.twist.linear.y), 0.5));
        // Along the heading (REP-103 direction (0.8, -0.6)) the variance is the phase sigma squared.
        let u = [0.8, -0.6];
        let c = p.covariance;
        let along = u[0] * (c[0] * u[0] + c[1] * u[1]) + u[1] * (c[6] * u[0] + c[7] * u[1]);
        assert!(close(along, 1e-4), "{along}");
        assert_eq!(c[1].to_bits(), c[6].to_bits(), "exactly symmetric");
    }

    #[test]
    fn the_estimators_phase_velocity_and_covariance_are_published_as_given() {
        let e = SpeedEstimate {
            phase_velocity_mps: Some([0.1, 0.4]),
            phase_velocity_covariance: Some([9e-6, 2e-6, 2e-6, 1e-6]),
            ..estimate()
        };
        let p = twists(&e, "radar").0.unwrap().twist;
        // Radar (right 0.1, forward 0.4) is REP-103 (x 0.4, y -0.1); the covariance turns with it.
        assert!(close(p.twist.linear.x, 0.4) && close(p.twist.linear.y, -0.1), "{p:?}");
        let c = p.covariance;
        assert!(close(c[0], 1e-6) && close(c[7], 9e-6), "{c:?}");
        assert!(close(c[1], -2e-6) && c[1].to_bits() == c[6].to_bits(), "{c:?}");
    }

    #[test]
    fn no_message_without_an_estimate() {
        let e = SpeedEstimate {
            phase_speed_mps: None,
            doppler_speed_mps: None,
            phase_reason: Some(radartrack_core::Reason::TooFewStatic),
            doppler_reason: Some(radartrack_core::Reason::TooFewPoints),
            ..estimate()
        };
        assert_eq!(twists(&e, "radar"), (None, None));
        // Phase-only runs keep the Doppler fit's velocity for the heading but publish no Doppler twist.
        let phase_only = SpeedEstimate { doppler_speed_mps: None, ..estimate() };
        let (phase, doppler) = twists(&phase_only, "radar");
        assert!(phase.is_some() && doppler.is_none());
    }

    #[test]
    fn a_phase_speed_without_a_heading_has_an_unknown_direction() {
        let e = SpeedEstimate {
            heading_rad: None,
            velocity_mps: None,
            velocity_covariance: None,
            doppler_speed_mps: None,
            ..estimate()
        };
        let p = twists(&e, "radar").0.unwrap().twist;
        assert!(close(p.covariance[0], 1e-4));
        assert_eq!(p.covariance[7].to_bits(), UNKNOWN_VARIANCE.to_bits());
        let still = SpeedEstimate { phase_speed_mps: Some(0.0), ..e };
        let p = twists(&still, "radar").0.unwrap().twist;
        assert!(close(p.covariance[0], 1e-4) && close(p.covariance[7], 1e-4), "{:?}", p.covariance);
    }

    #[test]
    fn points_are_rep103_with_the_documented_layout() {
        let points = [
            Point {
                range_m: 2.0,
                azimuth_rad: std::f64::consts::FRAC_PI_6,
                elevation_rad: 0.1,
                radial_velocity_mps: -0.25,
                snr_db: 17.5,
                power: 1.0,
                range_bin: 10,
                doppler_bin: 30,
            },
            Point {
                range_m: 1.0,
                azimuth_rad: 0.0,
                radial_velocity_mps: 0.5,
                snr_db: 9.0,
                ..Point::default()
            },
            Point { range_m: 3.0, ..Point::default() },
        ];
        let cloud = point_cloud(1.5, "radar", &points, &[PointClass::Static, PointClass::Moving]);
        assert_eq!((cloud.height, cloud.width, cloud.point_step, cloud.row_step), (1, 3, 24, 72));
        assert_eq!(cloud.data.len(), 72);
        assert!(!cloud.is_bigendian && cloud.is_dense);
        let f = |p: usize, offset: usize| {
            let b = &cloud.data[p * 24 + offset..p * 24 + offset + 4];
            f32::from_le_bytes([b[0], b[1], b[2], b[3]])
        };
        // 30° right of boresight and 0.1 rad up at 2 m: 1.723 m forward, 0.995 m right = −0.995 m
        // left, 0.200 m up.
        let horizontal = 2.0 * 0.1f64.cos();
        assert_eq!(f(0, 0), (horizontal * std::f64::consts::FRAC_PI_6.cos()) as f32);
        assert_eq!(f(0, 4), -(horizontal * std::f64::consts::FRAC_PI_6.sin()) as f32);
        assert_eq!(f(0, 8), (2.0 * 0.1f64.sin()) as f32);
        assert_eq!(f(0, 12), -0.25);
        assert_eq!(f(0, 16), 17.5);
        assert_eq!(&cloud.data[20..24], &[LABEL_STATIC, 0, 0, 0]);
        assert_eq!((f(1, 0), f(1, 4), f(1, 12), f(1, 16)), (1.0, 0.0, 0.5, 9.0));
        assert_eq!(cloud.data[24 + 20], LABEL_DYNAMIC);
        assert_eq!(cloud.data[48 + 20], LABEL_UNCLASSIFIED, "a point without a label");
        let names: Vec<&str> = cloud.fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["x", "y", "z", "radial_velocity", "snr", "label"]);
        assert!(cloud.fields.iter().all(|f| f.offset + 4 <= POINT_STEP && f.count == 1));
    }

    #[test]
    fn diagnostics_warn_on_new_losses_and_go_stale_without_frames() {
        let before = CaptureHealth { frames: 10, ..CaptureHealth::default() };
        let fine = CaptureHealth { frames: 20, latency_ms: 12.5, ..before.clone() };
        let d = diagnostics(3.0, "sim", &fine, &before);
        let s = &d.status[0];
        assert_eq!(
            (s.level, s.name.as_str(), s.hardware_id.as_str()),
            (DiagnosticStatus::OK, "radartrack: capture", "sim")
        );
        let value = |s: &DiagnosticStatus, k: &str| {
            s.values.iter().find(|v| v.key == k).map(|v| v.value.clone()).unwrap()
        };
        assert_eq!(value(s, "frames"), "20");
        assert_eq!(value(s, "latency_ms"), "12.500");
        let lossy = CaptureHealth { frames: 30, packet_gaps: 2, ..fine.clone() };
        assert_eq!(diagnostics(4.0, "sim", &lossy, &fine).status[0].level, DiagnosticStatus::WARN);
        assert_eq!(
            diagnostics(5.0, "sim", &lossy, &lossy).status[0].level,
            DiagnosticStatus::STALE
        );
    }
}
