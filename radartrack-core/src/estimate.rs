//! What the pipeline says about each frame.

use serde::Serialize;

/// Phase-based and Doppler-based ego-speed of one frame, side by side.
///
/// Speeds are the platform's translational speed (≥ 0) in m/s; the heading is the angle of its velocity
/// from boresight (radar frame: x right, y forward), positive to the right. An absent value comes with the
/// reason in `phase_absent` / `doppler_absent`.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct SpeedEstimate {
    /// Frame index.
    pub frame: u64,
    /// Frame timestamp, s (the source's clock).
    pub timestamp_s: f64,
    /// Phase-based speed, m/s.
    pub phase_speed_mps: Option<f64>,
    /// One-sigma uncertainty of the phase-based speed, m/s.
    pub phase_sigma_mps: Option<f64>,
    /// Why there is no phase-based speed.
    pub phase_absent: Option<&'static str>,
    /// Whether the phase estimator detected a stationary platform (its speed then reads 0).
    pub stationary: bool,
    /// Static reflectors the phase estimate used.
    pub reflectors_used: usize,
    /// Doppler-based speed, m/s.
    pub doppler_speed_mps: Option<f64>,
    /// One-sigma uncertainty of the Doppler-based speed, m/s.
    pub doppler_sigma_mps: Option<f64>,
    /// Why there is no Doppler-based speed.
    pub doppler_absent: Option<&'static str>,
    /// Heading from the Doppler fit, rad.
    pub heading_rad: Option<f64>,
    /// Platform velocity from the Doppler fit in the radar frame (x right, y forward), m/s.
    pub velocity_mps: Option<[f64; 2]>,
    /// Covariance of `velocity_mps`, row-major 2×2, m²/s².
    pub velocity_covariance: Option<[f64; 4]>,
    /// Points of the cloud classified static (inliers of the Doppler fit).
    pub static_points: usize,
    /// Points classified moving.
    pub dynamic_points: usize,
    /// Whether every byte of the frame arrived.
    pub complete: bool,
}

impl SpeedEstimate {
    /// Heading in degrees.
    pub fn heading_deg(&self) -> Option<f64> {
        self.heading_rad.map(f64::to_degrees)
    }
}

/// Converts a velocity in the radar frame (TI: x right, y forward) to ROS REP-103 body axes (x forward,
/// y left), as `geometry_msgs/Twist` expects.
pub fn radar_to_rep103(velocity_mps: [f64; 2]) -> [f64; 2] {
    [velocity_mps[1], -velocity_mps[0]]
}

/// Converts a row-major 2×2 covariance from the radar frame to REP-103 axes.
pub fn radar_to_rep103_covariance(c: [f64; 4]) -> [f64; 4] {
    // R = [[0, 1], [-1, 0]]; R·C·Rᵀ.
    [c[3], -c[2], -c[1], c[0]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rep103_forward_is_radar_y_and_left_is_minus_x() {
        assert_eq!(radar_to_rep103([0.2, 1.0]), [1.0, -0.2]);
        // Variance along radar y becomes variance along REP-103 x.
        assert_eq!(radar_to_rep103_covariance([4.0, 0.5, 0.5, 1.0]), [1.0, -0.5, -0.5, 4.0]);
    }
}
