//! What the pipeline says about each frame.

use serde::Serialize;

/// Why a frame has no estimate from one method: a stable, short, machine-readable reason.
///
/// [`as_str`](Self::as_str) is what the CSV's `phase_reason` / `doppler_reason` columns and the JSON
/// records hold; the strings never change once published (new reasons may be added).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[non_exhaustive]
pub enum Reason {
    /// The frame does not have the configuration's shape.
    LayoutMismatch,
    /// Too much of the frame was zero-filled.
    FrameIncomplete,
    /// No detection in the frame, or none beyond those the gates always drop (the TX→RX leakage, the
    /// IF filter's edge, IQ images).
    NoDetections,
    /// Too few points passed the gates (range, SNR, field of view, leakage, IF edge, images).
    TooFewPoints,
    /// Too few points agree with one ego-velocity.
    TooFewStatic,
    /// The static points are badly spread in azimuth: the lateral velocity is not observable.
    IllConditioned,
    /// The fit's uncertainty is too large to be of use.
    SigmaTooLarge,
    /// Two rigid consensus sets of similar support: which one is the static world is ambiguous.
    RivalConsensus,
    /// The velocity needs a radial speed the configuration cannot hold (beyond ±λ/(4·T_loop)).
    BeyondUnambiguous,
    /// A change of velocity since the last estimate that no platform makes in one frame period.
    ImplausibleJump,
    /// The Doppler stage has no heading for the phase estimate (and none was known before).
    NoHeading,
    /// No static reflector to measure the phase of.
    NoStaticReflector,
    /// Static reflectors exist but none has a usable range peak and phase series.
    NoUsableReflector,
    /// The phase and Doppler estimates of the frame contradict each other.
    MethodsDisagree,
    /// An input value was not finite or out of its domain.
    InvalidInput,
}

impl Reason {
    /// Every reason, in a fixed order (the order of the end-of-run summary).
    pub const ALL: &'static [Self] = &[
        Self::LayoutMismatch,
        Self::FrameIncomplete,
        Self::NoDetections,
        Self::TooFewPoints,
        Self::TooFewStatic,
        Self::IllConditioned,
        Self::SigmaTooLarge,
        Self::RivalConsensus,
        Self::BeyondUnambiguous,
        Self::ImplausibleJump,
        Self::NoHeading,
        Self::NoStaticReflector,
        Self::NoUsableReflector,
        Self::MethodsDisagree,
        Self::InvalidInput,
    ];

    /// The reason's stable identifier (lower-case, underscores).
    pub const fn as_str(self) -> &'static str {
        match self {
            Self::LayoutMismatch => "layout_mismatch",
            Self::FrameIncomplete => "frame_incomplete",
            Self::NoDetections => "no_detections",
            Self::TooFewPoints => "too_few_points",
            Self::TooFewStatic => "too_few_static",
            Self::IllConditioned => "ill_conditioned",
            Self::SigmaTooLarge => "sigma_too_large",
            Self::RivalConsensus => "rival_consensus",
            Self::BeyondUnambiguous => "beyond_unambiguous",
            Self::ImplausibleJump => "implausible_jump",
            Self::NoHeading => "no_heading",
            Self::NoStaticReflector => "no_static_reflector",
            Self::NoUsableReflector => "no_usable_reflector",
            Self::MethodsDisagree => "methods_disagree",
            Self::InvalidInput => "invalid_input",
        }
    }
}

impl std::fmt::Display for Reason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl Serialize for Reason {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.as_str())
    }
}

/// Phase-based and Doppler-based ego-speed of one frame, side by side.
///
/// Speeds are the translational speed (≥ 0) of the radar origin in m/s; the heading is the angle of its
/// velocity from boresight (radar frame: x right, y forward), positive to the right. An absent value comes
/// with the reason in `phase_reason` / `doppler_reason`.
///
/// The integrity contract: an estimate is either right within its σ (which covers model error as well as
/// noise) or absent with a [`Reason`].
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
    pub phase_reason: Option<Reason>,
    /// Platform velocity from the phase estimate in the radar frame (x right, y forward), m/s: the phase
    /// speed along the phase estimate's heading.
    pub phase_velocity_mps: Option<[f64; 2]>,
    /// Covariance of `phase_velocity_mps`, row-major 2×2, m²/s²: the phase σ along the heading, the
    /// heading's uncertainty times the speed across it.
    pub phase_velocity_covariance: Option<[f64; 4]>,
    /// Whether the phase estimator detected a stationary platform (its speed then reads 0).
    pub stationary: bool,
    /// Static reflectors the phase estimate used.
    pub reflectors_used: usize,
    /// Doppler-based speed, m/s.
    pub doppler_speed_mps: Option<f64>,
    /// One-sigma uncertainty of the Doppler-based speed, m/s.
    pub doppler_sigma_mps: Option<f64>,
    /// Why there is no Doppler-based speed.
    pub doppler_reason: Option<Reason>,
    /// Heading from the Doppler fit, rad.
    pub heading_rad: Option<f64>,
    /// Platform velocity from the Doppler fit in the radar frame (x right, y forward), m/s; absent when
    /// the fit is.
    pub velocity_mps: Option<[f64; 2]>,
    /// Covariance of `velocity_mps`, row-major 2×2, m²/s².
    pub velocity_covariance: Option<[f64; 4]>,
    /// Points of the cloud classified static (inliers of the Doppler fit).
    pub static_points: usize,
    /// Points classified moving.
    pub dynamic_points: usize,
    /// Whether every byte of the frame arrived.
    pub complete: bool,
    /// The platform's yaw rate, rad/s, counter-clockwise seen from above (turning left is positive),
    /// from the static reflectors' azimuths frame to frame; absent on a first frame or with fewer than
    /// six reflectors matched. Both velocities are moved with it from the virtual array's phase centre,
    /// where they are measured, to the radar origin.
    pub yaw_rate_rad_per_s: Option<f64>,
    /// One-sigma uncertainty of `yaw_rate_rad_per_s`, rad/s.
    pub yaw_rate_sigma_rad_per_s: Option<f64>,
}

impl SpeedEstimate {
    /// Heading in degrees.
    pub fn heading_deg(&self) -> Option<f64> {
        self.heading_rad.map(f64::to_degrees)
    }
}

/// Counts of a run's estimates and reasons, for the one-line summary at the end of `estimate` and `run`.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct EstimateSummary {
    /// Frames seen.
    pub frames: u64,
    /// Frames with a phase speed.
    pub phase_estimates: u64,
    /// Frames with a Doppler speed.
    pub doppler_estimates: u64,
    /// Per reason (in [`Reason::ALL`] order): frames without a phase speed, without a Doppler speed.
    counts: Vec<(Reason, u64, u64)>,
}

impl EstimateSummary {
    /// Adds one frame's estimate.
    pub fn add(&mut self, e: &SpeedEstimate) {
        self.frames += 1;
        self.phase_estimates += u64::from(e.phase_speed_mps.is_some());
        self.doppler_estimates += u64::from(e.doppler_speed_mps.is_some());
        for (reason, is_phase) in [(e.phase_reason, true), (e.doppler_reason, false)] {
            let Some(reason) = reason else { continue };
            let slot = match self.counts.iter_mut().find(|c| c.0 == reason) {
                Some(slot) => slot,
                None => {
                    self.counts.push((reason, 0, 0));
                    self.counts.sort_by_key(|c| c.0);
                    let Some(slot) = self.counts.iter_mut().find(|c| c.0 == reason) else {
                        continue;
                    };
                    slot
                }
            };
            if is_phase {
                slot.1 += 1;
            } else {
                slot.2 += 1;
            }
        }
    }

    /// Frames without a phase speed for `reason`, and without a Doppler speed for it.
    pub fn count(&self, reason: Reason) -> (u64, u64) {
        self.counts.iter().find(|c| c.0 == reason).map_or((0, 0), |c| (c.1, c.2))
    }
}

impl std::fmt::Display for EstimateSummary {
    /// `40 frames: phase 38, Doppler 37; phase no_detections 2; doppler no_detections 2, rival_consensus 1`
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} frames: phase {}, Doppler {}",
            self.frames, self.phase_estimates, self.doppler_estimates
        )?;
        for (label, phase) in [("phase", true), ("doppler", false)] {
            let mut first = true;
            for &(reason, p, d) in &self.counts {
                let n = if phase { p } else { d };
                if n == 0 {
                    continue;
                }
                write!(
                    f,
                    "{}{reason} {n}",
                    if first { format!("; {label} ") } else { ", ".into() }
                )?;
                first = false;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reasons_are_distinct_snake_case_strings() {
        let mut seen = std::collections::HashSet::new();
        for r in Reason::ALL {
            let s = r.as_str();
            assert!(s.chars().all(|c| c.is_ascii_lowercase() || c == '_'), "{s}");
            assert!(seen.insert(s), "{s} twice");
        }
    }

    #[test]
    fn summary_counts_estimates_and_reasons() {
        let mut s = EstimateSummary::default();
        s.add(&SpeedEstimate {
            phase_speed_mps: Some(0.3),
            doppler_reason: Some(Reason::RivalConsensus),
            ..SpeedEstimate::default()
        });
        s.add(&SpeedEstimate {
            phase_reason: Some(Reason::NoDetections),
            doppler_reason: Some(Reason::NoDetections),
            ..SpeedEstimate::default()
        });
        assert_eq!(s.count(Reason::NoDetections), (1, 1));
        assert_eq!(s.count(Reason::RivalConsensus), (0, 1));
        assert_eq!(
            s.to_string(),
            "2 frames: phase 1, Doppler 0; phase no_detections 1; doppler no_detections 1, rival_consensus 1"
        );
    }
}
