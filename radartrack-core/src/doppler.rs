//! Doppler ego-velocity: the classic baseline (REVE / goggles style) on the point cloud.
//!
//! A static reflector in unit direction r̂ = (sin θ, cos θ) (radar frame, x right, y forward, θ from the
//! boresight positive to the right) seen from a radar moving with velocity **v** = (v_x, v_y) reads
//! the radial velocity v_r = −r̂·**v** = −(v_x sin θ + v_y cos θ) = −|v|·cos(θ − α), receding positive,
//! with α = atan2(v_x, v_y) the heading from the boresight. [`DopplerEgo`] gates the points, tests for
//! standstill, finds the static points with RANSAC on that model, fits **v** by least squares on them,
//! and reports the covariance.

mod fit;
mod split;
#[cfg(test)]
mod tests;

use self::fit::{Normal, Rng};
pub use self::split::{PointClass, SplitCounts, split_kde, split_mad};
use crate::cloud::Point;

/// Parameters of [`DopplerEgo`]. Defaults follow REVE's (`reference/doppler-ego-velocity.md` §1.2),
/// tightened where the sub-bin Doppler of this chain allows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DopplerParams {
    /// Points nearer than this are dropped (antenna coupling, near field), m.
    pub min_range_m: f64,
    /// Points farther than this are dropped, m.
    pub max_range_m: f64,
    /// Points weaker than this over the CFAR noise are dropped, dB.
    pub min_snr_db: f64,
    /// Points outside ±this azimuth are dropped (the antenna's field of view), rad.
    pub max_azimuth_rad: f64,
    /// TX→RX leakage sits at near range in the zero-Doppler bin: points nearer than this ...
    pub leakage_range_m: f64,
    /// ... with |v_r| below this are dropped, m/s.
    pub leakage_velocity_mps: f64,
    /// Standstill when this quantile-level of |v_r| (see `zero_velocity_outlier_fraction`) is below
    /// this, m/s.
    pub zero_velocity_threshold_mps: f64,
    /// Fraction of points allowed to move during the standstill test: the (1 − this) quantile of |v_r|
    /// is compared with the threshold.
    pub zero_velocity_outlier_fraction: f64,
    /// Standard deviation reported per axis at standstill, m/s.
    pub zero_velocity_sigma_mps: f64,
    /// Probability that at least one RANSAC draw is outlier-free.
    pub ransac_success_probability: f64,
    /// Assumed fraction of outliers (moving points, ghosts) among the gated points.
    pub ransac_outlier_probability: f64,
    /// A point is an inlier when its radial-velocity residual is below this, m/s.
    pub inlier_threshold_mps: f64,
    /// Draws and fits whose normal matrix has a larger condition number are skipped / rejected.
    pub max_condition: f64,
    /// Fewest inliers for an estimate.
    pub min_inliers: usize,
    /// Estimates whose per-axis σ exceeds this are rejected, m/s.
    pub max_sigma_mps: f64,
    /// Added in quadrature to each axis σ (model error floor), m/s.
    pub sigma_offset_mps: f64,
    /// Seed of the RANSAC draws (reset every frame, so results are reproducible).
    pub seed: u64,
    /// The configuration's unambiguous radial speed `λ/(4·T_loop)`, m/s: a fit faster than this is
    /// refused (its boresight points would alias). Points up to twice as fast are kept: the DSP
    /// unfolds a Doppler that wrapped by one span ([`DspParams::unfold_doppler`](crate::DspParams)),
    /// and a static world seen that fast must give a fit beyond the limit, not a wrong one within it.
    /// [`Pipeline`](crate::Pipeline) sets it from the configuration; infinite by default.
    pub max_radial_velocity_mps: f64,
    /// Range bins of the range FFT (complex baseband: an IQ-imbalance image of bin `k` sits at `N − k`),
    /// for the mirror-pair gate; 0 turns the gate off. [`Pipeline`](crate::Pipeline) sets it.
    pub range_bins: usize,
    /// A point is dropped as the IQ image of another when it mirrors it (range bin `N − k` ± 1, negated
    /// radial velocity within `image_velocity_mps`, mirrored azimuth within `image_azimuth_rad`) and is
    /// at least this much weaker, dB. Default 10 dB (images are 25–35 dB down).
    pub image_weaker_db: f64,
    /// Radial-velocity tolerance of the mirror-pair gate, m/s. Default 0.1.
    pub image_velocity_mps: f64,
    /// Azimuth tolerance of the mirror-pair gate, rad. Default 8°.
    pub image_azimuth_rad: f64,
    /// A point within one range bin of a point at least this much stronger is dropped, dB: a strong
    /// reflector's row of the range–Doppler map carries a skirt along Doppler (LO phase noise, its
    /// migration through the bin) that CFAR's range-axis test passes as many points with random Doppler,
    /// which RANSAC would draw rival sets from. Default 25 dB (`range_bins` must be set).
    pub skirt_db: f64,
    /// A second rigid set among the points the best fit leaves out, with at least this fraction of the
    /// best set's inliers (and `min_inliers`), makes the frame ambiguous unless it is recognised as the
    /// IQ image set, the temporal prior picks one, or one is much wider spread in azimuth
    /// ([`min_spread_ratio`](Self::min_spread_ratio)). Default 0.5.
    pub rival_fraction: f64,
    /// Without a prior to choose between two rigid sets, the one whose lines of sight are spread at
    /// least this many times wider in azimuth is taken for the static world (robust spread:
    /// `1.4826·MAD` of the sets' azimuths). The static world surrounds the radar (walls, pillars,
    /// furniture across the field of view), a group sharing one velocity is compact; a set confined
    /// to a narrow sector also barely constrains the lateral velocity. Default 2; infinite turns the
    /// rule off (such frames stay [`NoEstimate::RivalConsensus`]).
    pub min_spread_ratio: f64,
    /// A compact best set (its lines of sight within 10°, `1.4826·MAD`) needs at least this many
    /// inliers to be taken without a temporal prior that agrees with it. A few points sharing one
    /// velocity within a narrow sector are what a group of people walking together looks like when
    /// the static reflectors left in view are too few to show it (a short-range configuration, a
    /// platform facing the group); the static world surrounds the radar. Default 8 (the fewest
    /// static reflectors in view for which an estimate is required); 0 turns the rule off.
    pub min_compact_inliers: usize,
    /// The velocity is fitted on the core of the static set: the inliers whose residual is within this
    /// many robust standard deviations (`1.4826·median|residual|`) of the fit, re-selected until they
    /// settle. The static gate ([`inlier_threshold_mps`](Self::inlier_threshold_mps)) is two Doppler
    /// bins wide, so it also passes multipath ghosts and range cells that mix a static reflector with a
    /// mover, tens of mm/s off the profile; they count as static support (and are labelled static) but
    /// do not pull the velocity. Default 3.5; infinite fits on the whole static set.
    pub core_gate_sigmas: f64,
    /// The core gate never narrows below this, m/s (noise-free points would otherwise give a zero
    /// spread). Default 0.002.
    pub core_gate_floor_mps: f64,
}

impl Default for DopplerParams {
    /// Range 0.5–100 m (TX→RX leakage, which may carry its own Doppler noise, sits nearer), SNR ≥ 15 dB, ±60°, leakage < 0.5 m and < 0.02 m/s, standstill below
    /// 3 mm/s for 75 % of the points (REVE uses 0.05 m/s for bin-quantised Doppler; the sub-bin Doppler
    /// here resolves a few mm/s, so a crawling platform is not declared stopped), RANSAC p = 0.9999 with 50 % outliers (33 draws), inlier threshold
    /// 0.1 m/s (two Doppler bins of the RadarTrack profile), condition ≤ 1000, ≥ 5 inliers, σ ≤ 0.1 m/s; mirror-pair gate on (once `range_bins` is set), rival sets at half the support.
    fn default() -> Self {
        Self {
            min_range_m: 0.5,
            max_range_m: 100.0,
            min_snr_db: 15.0,
            max_azimuth_rad: 60f64.to_radians(),
            leakage_range_m: 0.5,
            leakage_velocity_mps: 0.02,
            zero_velocity_threshold_mps: 0.003,
            zero_velocity_outlier_fraction: 0.25,
            zero_velocity_sigma_mps: 0.005,
            ransac_success_probability: 0.9999,
            ransac_outlier_probability: 0.5,
            inlier_threshold_mps: 0.1,
            max_condition: 1e3,
            min_inliers: 5,
            max_sigma_mps: 0.1,
            sigma_offset_mps: 0.0,
            seed: 0x5EED_D099,
            max_radial_velocity_mps: f64::INFINITY,
            range_bins: 0,
            image_weaker_db: 10.0,
            image_velocity_mps: 0.1,
            image_azimuth_rad: 8f64.to_radians(),
            rival_fraction: 0.5,
            skirt_db: 25.0,
            min_spread_ratio: 2.0,
            min_compact_inliers: 8,
            core_gate_sigmas: 3.5,
            core_gate_floor_mps: 0.002,
        }
    }
}

impl DopplerParams {
    /// RANSAC draws: ⌈log(1 − p_success) / log(1 − (1 − p_outlier)²)⌉ for minimal sets of 2 points
    /// (33 with the defaults), at least 1, at most 10 000.
    pub fn ransac_iterations(&self) -> usize {
        let good = (1.0 - self.ransac_outlier_probability).clamp(1e-6, 1.0).powi(2);
        if good >= 1.0 {
            return 1;
        }
        let n = (1.0 - self.ransac_success_probability).clamp(1e-12, 1.0).ln() / (1.0 - good).ln();
        if n.is_finite() { (n.ceil() as usize).clamp(1, 10_000) } else { 10_000 }
    }
}

/// Why no ego-velocity was estimated for a frame.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum NoEstimate {
    /// Too few points survived the gates.
    #[error("{gated} point(s) passed the gates, at least {needed} are needed")]
    TooFewPoints {
        /// Points after gating.
        gated: usize,
        /// Points needed.
        needed: usize,
    },
    /// The static points do not span enough directions.
    #[error("the static points' directions are ill-conditioned (condition number {condition:.3e})")]
    IllConditioned {
        /// Condition number of HᵀH.
        condition: f64,
    },
    /// Too few points agree with one velocity.
    #[error("only {inliers} point(s) agree with one ego-velocity, at least {needed} are needed")]
    TooFewInliers {
        /// Inliers of the best model.
        inliers: usize,
        /// Inliers needed.
        needed: usize,
    },
    /// A second rigid set of similar support: the static world is ambiguous.
    #[error(
        "a rival rigid set of {rival} point(s) (velocity {rival_mps:?} m/s) against {best} (velocity {best_mps:?} m/s)"
    )]
    RivalConsensus {
        /// Inliers of the best set.
        best: usize,
        /// Its velocity, m/s.
        best_mps: [f64; 2],
        /// Inliers of the rival set.
        rival: usize,
        /// Its velocity, m/s.
        rival_mps: [f64; 2],
    },
    /// The fitted speed is beyond what the configuration can measure unambiguously.
    #[error(
        "fitted speed {speed_mps:.3} m/s beyond the unambiguous radial speed ±{limit_mps:.3} m/s"
    )]
    BeyondUnambiguous {
        /// The fitted speed, m/s.
        speed_mps: f64,
        /// The limit, m/s.
        limit_mps: f64,
    },
    /// The fit's uncertainty is too large.
    #[error("velocity sigma {sigma_mps:.3} m/s exceeds the bound {max_mps:.3} m/s")]
    SigmaTooLarge {
        /// The larger per-axis σ, m/s.
        sigma_mps: f64,
        /// The bound, m/s.
        max_mps: f64,
    },
}

/// A Doppler ego-velocity estimate in the radar frame (x right, y forward).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EgoVelocity {
    /// Platform velocity (v_x right, v_y forward), m/s.
    pub velocity_mps: [f64; 2],
    /// |v|, m/s.
    pub speed_mps: f64,
    /// Heading α = atan2(v_x, v_y) from the boresight, positive to the right, rad (0 at standstill).
    pub heading_rad: f64,
    /// Covariance of `velocity_mps`, row-major 2 × 2, (m/s)²: the residuals' covariance widened for
    /// the fit's few degrees of freedom (so that 3σ covers as it would with a known noise; five points
    /// are widened 3.07 times in σ, twenty 1.14 times).
    pub covariance: [f64; 4],
    /// The same from the residuals alone, not widened: the pipeline's heading window for the phase
    /// and its test of the two methods against each other use it (widened, a 3σ window on five points
    /// lets nearly any heading through).
    pub fit_covariance: [f64; 4],
    /// RMS radial-velocity residual of the inliers, m/s.
    pub residual_rms_mps: f64,
    /// Whether the standstill test fired (velocity zero, fixed covariance).
    pub zero_velocity: bool,
    /// Indices (into the input points) of the static points: the fit's inliers.
    pub inliers: Vec<usize>,
    /// Indices of the gated points that disagree with the fit: movers, ghosts.
    pub outliers: Vec<usize>,
}

impl EgoVelocity {
    /// The larger per-axis standard deviation, m/s.
    pub fn sigma_mps(&self) -> f64 {
        larger_axis_sigma(&self.covariance)
    }

    /// The same of [`fit_covariance`](Self::fit_covariance), m/s.
    pub fn fit_sigma_mps(&self) -> f64 {
        larger_axis_sigma(&self.fit_covariance)
    }

    /// Velocity and covariance in REP-103 axes (x forward, y left); see [`rep103_from_radar`].
    pub fn to_rep103(&self) -> ([f64; 2], [f64; 4]) {
        rep103_from_radar(self.velocity_mps, self.covariance)
    }

    fn clear(&mut self) {
        self.velocity_mps = [0.0; 2];
        self.speed_mps = 0.0;
        self.heading_rad = 0.0;
        self.covariance = [0.0; 4];
        self.fit_covariance = [0.0; 4];
        self.residual_rms_mps = 0.0;
        self.zero_velocity = false;
        self.inliers.clear();
        self.outliers.clear();
    }
}

/// Rotates a velocity and its row-major 2 × 2 covariance from the radar frame (TI: x right, y forward)
/// to REP-103 (x forward, y left): x' = y, y' = −x, P' = R·P·Rᵀ with R = [[0, 1], [−1, 0]].
pub fn rep103_from_radar(velocity_mps: [f64; 2], covariance: [f64; 4]) -> ([f64; 2], [f64; 4]) {
    let [vx, vy] = velocity_mps;
    let [p00, p01, p10, p11] = covariance;
    ([vy, -vx], [p11, -p10, -p01, p00])
}

/// A velocity the platform is believed to have now (from the last estimates and a bounded
/// acceleration), to choose between rival rigid sets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelocityPrior {
    /// Predicted velocity (x right, y forward), m/s.
    pub velocity_mps: [f64; 2],
    /// How far the velocity can be from it, m/s (acceleration bound × elapsed time + uncertainties).
    pub tolerance_mps: f64,
}

/// The core gate's buffers, reused from frame to frame.
#[derive(Debug, Clone, Default)]
struct CoreScratch {
    /// The static set: indices into the points, in pool order.
    set: Vec<usize>,
    /// |residual| of each member against the core's fit.
    residuals: Vec<f64>,
}

/// One least-squares fit on a set of points.
#[derive(Debug, Clone, Copy)]
struct Fit {
    v: [f64; 2],
    /// Inliers of the static gate: the set's support.
    count: usize,
    /// Points of the core the velocity is fitted on (at most `count`); `sse` and `inv` are theirs.
    core: usize,
    sse: f64,
    inv: [f64; 4],
    /// Mean SNR of the inliers, dB.
    snr_db: f64,
}

/// The Doppler ego-velocity estimator. Keep one and call [`estimate_into`](Self::estimate_into) every
/// frame: it reuses its buffers and those of the output.
#[derive(Debug, Clone)]
pub struct DopplerEgo {
    params: DopplerParams,
    iterations: usize,
    gated: Vec<usize>,
    /// Points that pass every gate but the azimuth one, within [`WIDE_AZIMUTH_RAD`]: their angles
    /// are too coarse to fit on, their radial velocities still say what the world beside the radar does.
    wide: Vec<usize>,
    pool: Vec<usize>,
    abs_velocity: Vec<f64>,
    /// Scratch of the core gate.
    core: CoreScratch,
    labels: Vec<PointClass>,
    /// Scratch of [`own_spread`](Self::own_spread).
    own: Vec<usize>,
}

impl DopplerEgo {
    /// An estimator with `params`.
    pub fn new(params: DopplerParams) -> Self {
        Self {
            iterations: params.ransac_iterations(),
            params,
            gated: Vec::new(),
            wide: Vec::new(),
            pool: Vec::new(),
            abs_velocity: Vec::new(),
            core: CoreScratch::default(),
            labels: Vec::new(),
            own: Vec::new(),
        }
    }

    /// The parameters.
    pub fn params(&self) -> &DopplerParams {
        &self.params
    }

    /// The class of each point of the last call (gated out, static, moving).
    pub fn labels(&self) -> &[PointClass] {
        &self.labels
    }

    /// Estimates the ego-velocity from one frame's points.
    ///
    /// # Errors
    ///
    /// A [`NoEstimate`] saying why there is none.
    pub fn estimate(&mut self, points: &[Point]) -> Result<EgoVelocity, NoEstimate> {
        let mut out = EgoVelocity::default();
        self.estimate_into(points, &mut out).map(|()| out)
    }

    /// As [`estimate`](Self::estimate), writing into `out` so that no allocation happens once its
    /// buffers have grown to the frame's point count. On error `out` is left cleared (zero velocity, no
    /// inliers) and every gated point is labelled [`PointClass::Moving`].
    ///
    /// # Errors
    ///
    /// A [`NoEstimate`] saying why there is none.
    pub fn estimate_into(
        &mut self,
        points: &[Point],
        out: &mut EgoVelocity,
    ) -> Result<(), NoEstimate> {
        self.estimate_with_prior(points, None, out)
    }

    /// As [`estimate_into`](Self::estimate_into), with a temporal prior that chooses between two rigid
    /// sets of similar support when exactly one of them agrees with it (a group of people walking
    /// together, a passing vehicle). Without a prior (a first frame, a restart) such a frame has no
    /// estimate ([`NoEstimate::RivalConsensus`]), unless the weaker set is the IQ image of the other
    /// or one set's lines of sight are spread much wider than the other's
    /// ([`DopplerParams::min_spread_ratio`]: the static world surrounds the radar, a group is compact).
    ///
    /// # Errors
    ///
    /// A [`NoEstimate`] saying why there is none.
    pub fn estimate_with_prior(
        &mut self,
        points: &[Point],
        prior: Option<VelocityPrior>,
        out: &mut EgoVelocity,
    ) -> Result<(), NoEstimate> {
        out.clear();
        self.gate(points);
        let needed = self.params.min_inliers.max(3);
        if self.gated.len() < needed {
            return Err(NoEstimate::TooFewPoints { gated: self.gated.len(), needed });
        }
        if self.standstill(points, out) {
            return Ok(());
        }
        let result = self.consensus(points, prior).and_then(|fit| self.commit(points, &fit, out));
        if result.is_err() {
            // No fit: nothing is known to be static.
            out.clear();
            for &i in &self.gated {
                self.labels[i] = PointClass::Moving;
            }
        }
        result
    }

    fn gate(&mut self, points: &[Point]) {
        let p = &self.params;
        self.labels.clear();
        self.gated.clear();
        self.wide.clear();
        for (i, pt) in points.iter().enumerate() {
            let passes_but_azimuth = pt.range_m >= p.min_range_m
                && pt.range_m <= p.max_range_m
                && pt.snr_db >= p.min_snr_db
                && pt.azimuth_rad.abs() <= WIDE_AZIMUTH_RAD
                && pt.radial_velocity_mps.is_finite()
                && pt.radial_velocity_mps.abs() <= 2.0 * p.max_radial_velocity_mps
                && !(pt.range_m < p.leakage_range_m
                    && pt.radial_velocity_mps.abs() < p.leakage_velocity_mps)
                && !self.is_image(points, pt)
                && !self.is_skirt(points, pt);
            let keep = passes_but_azimuth && pt.azimuth_rad.abs() <= p.max_azimuth_rad;
            self.labels.push(if keep { PointClass::Moving } else { PointClass::Gated });
            if keep {
                self.gated.push(i);
            } else if passes_but_azimuth {
                self.wide.push(i);
            }
        }
    }

    /// Whether `pt` is the IQ-imbalance image of a stronger point: range bin `N − k` (± 1), negated
    /// radial velocity, mirrored azimuth, and at least `image_weaker_db` weaker.
    fn is_image(&self, points: &[Point], pt: &Point) -> bool {
        let p = &self.params;
        let n = p.range_bins;
        if n == 0 || pt.range_bin == 0 {
            return false;
        }
        let mirror = n - pt.range_bin.min(n);
        points.iter().any(|q| {
            q.range_bin.abs_diff(mirror) <= 1
                && (q.radial_velocity_mps + pt.radial_velocity_mps).abs() <= p.image_velocity_mps
                && (q.azimuth_rad + pt.azimuth_rad).abs() <= p.image_azimuth_rad
                && q.snr_db - pt.snr_db >= p.image_weaker_db
        })
    }

    /// Whether `pt` sits on the Doppler skirt of a much stronger point in its range bin (± 1).
    fn is_skirt(&self, points: &[Point], pt: &Point) -> bool {
        let p = &self.params;
        p.range_bins > 0
            && points.iter().any(|q| {
                q.range_bin.abs_diff(pt.range_bin) <= 1 && q.snr_db - pt.snr_db >= p.skirt_db
            })
    }

    /// REVE's zero-velocity test: the (1 − outlier fraction) quantile of |v_r| under the threshold.
    fn standstill(&mut self, points: &[Point], out: &mut EgoVelocity) -> bool {
        let p = &self.params;
        self.abs_velocity.clear();
        self.abs_velocity.extend(self.gated.iter().map(|&i| points[i].radial_velocity_mps.abs()));
        let n = self.abs_velocity.len();
        let q = (((1.0 - p.zero_velocity_outlier_fraction).clamp(0.0, 1.0) * n as f64).ceil()
            as usize)
            .clamp(1, n);
        let (_, &mut quantile, _) = self.abs_velocity.select_nth_unstable_by(q - 1, f64::total_cmp);
        if quantile >= p.zero_velocity_threshold_mps {
            return false;
        }
        let var = p.zero_velocity_sigma_mps.powi(2);
        out.covariance = [var, 0.0, 0.0, var];
        out.fit_covariance = out.covariance;
        out.zero_velocity = true;
        for &i in &self.gated {
            if points[i].radial_velocity_mps.abs() < p.zero_velocity_threshold_mps {
                self.labels[i] = PointClass::Static;
                out.inliers.push(i);
            } else {
                out.outliers.push(i);
            }
        }
        true
    }

    /// The best rigid set of the gated points, checked against a rival set among the rest.
    fn consensus(
        &mut self,
        points: &[Point],
        prior: Option<VelocityPrior>,
    ) -> Result<Fit, NoEstimate> {
        let p = self.params;
        let needed = p.min_inliers.max(3);
        let v = self.ransac(points, &self.gated)?;
        let best = self.fit_gated(points, v)?;
        // A set must beat chance: a velocity drawn through two points is met within the gate by each
        // of the other points whose radial velocities spread over the unambiguous span with probability
        // 2τ/(2·v_max); the set needs more than the best of the RANSAC's draws would collect by chance
        // (a binomial tail, 1 % over all the draws). The few points the DSP unfolded beyond the span do
        // not add to the density within it.
        let span = 2.0 * p.max_radial_velocity_mps;
        let within = self
            .gated
            .iter()
            .filter(|&&i| points[i].radial_velocity_mps.abs() <= p.max_radial_velocity_mps)
            .count();
        // A set tighter than the gate is judged at its own tightness too: at τ/2, τ/4 and τ/8 a chance
        // set is rarer still, and each of those three gates is a test of its own (the draws counted
        // three times over, so the four tests together stay below 2 %).
        let (beyond_chance, tight) = if span.is_finite() && span > 0.0 {
            let pairs = within * within.saturating_sub(1) / 2;
            let draws = pairs.min(16 * self.iterations).max(1);
            let others = within.saturating_sub(2);
            let chance =
                |gate: f64, draws: usize| 2 + chance_inliers(others, 2.0 * gate / span, draws);
            let beyond_chance = chance(p.inlier_threshold_mps, draws);
            let tight = best.count >= beyond_chance
                || (1..=TIGHT_GATES).any(|halvings| {
                    let gate = p.inlier_threshold_mps / f64::from(1_u32 << halvings);
                    let count = self
                        .gated
                        .iter()
                        .filter(|&&i| {
                            points[i].radial_velocity_mps.abs() <= p.max_radial_velocity_mps
                                && fit::residual(&points[i], best.v).abs() < gate
                        })
                        .count();
                    count >= needed && count >= chance(gate, TIGHT_GATES as usize * draws)
                });
            (beyond_chance, tight)
        } else {
            (0, true)
        };
        if best.count < needed || !tight {
            return Err(NoEstimate::TooFewInliers {
                inliers: best.count,
                needed: needed.max(beyond_chance),
            });
        }
        // A rival must beat chance at the full gate: a tight set is taken, not a loose one made a rival.
        let needed = needed.max(beyond_chance);
        // The points the best set leaves out, and the best rigid set among them.
        let mut pool = std::mem::take(&mut self.pool);
        pool.clear();
        pool.extend(
            self.gated
                .iter()
                .copied()
                .filter(|&i| fit::residual(&points[i], best.v).abs() >= p.inlier_threshold_mps),
        );
        // The rival is searched for down to the veto's size (below): a set too small to be taken can
        // still say that the best one is not the world.
        let rival = self.smallest_set(points, &pool);
        self.pool = pool;
        // The rival needs a share of the best set's own support (see `own_support`).
        let own = self.own_support(points, &best, rival.as_ref());
        let min_rival = needed.max((p.rival_fraction * own as f64).ceil() as usize);
        let distinct = |r: &Fit| distinct_sets(r, &best, p.inlier_threshold_mps);
        let agrees_with_prior = |f: &Fit| {
            prior
                .is_some_and(|prior| separation_mps(f.v, prior.velocity_mps) <= prior.tolerance_mps)
        };
        // A set below the rival's support that stayed with the prior while the best set jumped from
        // it makes the frame ambiguous: the platform did not change its velocity by the jump in one
        // frame period just as a group came into view.
        if let Some(veto) = rival.as_ref().filter(|r| r.count < min_rival && distinct(r))
            && stayed_with_prior(&best, veto, prior, 2.0 * p.inlier_threshold_mps)
        {
            return Err(ambiguous(&best, veto));
        }
        let is_rival = |r: &Fit| r.count >= min_rival && distinct(r);
        if let Some(prior) = prior.filter(|_| !rival.as_ref().is_some_and(is_rival))
            && let Some(why) = self.stayed_points(points, &best, prior)
        {
            return Err(why);
        }
        if !agrees_with_prior(&best)
            && let Some(why) = self.veto(points, &best, rival.as_ref(), min_rival)
        {
            return Err(why);
        }
        let Some(rival) = rival.filter(is_rival) else {
            // No rival to compare with: a compact set of a few points is not enough to take for
            // the world unless the prior vouches for it.
            if best.count < p.min_compact_inliers
                && !agrees_with_prior(&best)
                && self.azimuth_spread(points, best.v) <= COMPACT_SPREAD_RAD
            {
                return Err(NoEstimate::TooFewInliers {
                    inliers: best.count,
                    needed: p.min_compact_inliers,
                });
            }
            return Ok(best);
        };
        // The IQ image set: the forward part reversed, (v_x, −v_y), and much weaker.
        let mirrors = |a: &Fit, b: &Fit| {
            (a.v[0] - b.v[0]).abs() <= 2.0 * p.inlier_threshold_mps
                && (a.v[1] + b.v[1]).abs() <= 2.0 * p.inlier_threshold_mps
        };
        if mirrors(&best, &rival) {
            if best.snr_db - rival.snr_db >= p.image_weaker_db {
                return Ok(best);
            }
            if rival.snr_db - best.snr_db >= p.image_weaker_db {
                return self.fit_gated(points, rival.v);
            }
        }
        let agree = (agrees_with_prior(&best), agrees_with_prior(&rival));
        self.choose(points, best, &rival, agree)
    }

    /// The best set's inliers that `rival`'s velocity does not explain too. The points both explain
    /// lie where the two fits' radial speeds cross (a wall at one angle) and vouch for neither: a
    /// group walking away beside a wall at 55° took the wall's seven points into a 15-point best set,
    /// against a world of 13 whose rival count left the seven out (random-67, RadarTrack profile).
    fn own_support(&self, points: &[Point], best: &Fit, rival: Option<&Fit>) -> usize {
        let tau = self.params.inlier_threshold_mps;
        let shared = rival.map_or(0, |r| {
            self.gated
                .iter()
                .filter(|&&i| {
                    fit::residual(&points[i], best.v).abs() < tau
                        && fit::residual(&points[i], r.v).abs() < tau
                })
                .count()
        });
        best.count.saturating_sub(shared)
    }

    /// With no rival to choose by: whether points that stayed with the prior, while the best set is
    /// more than two gates and three of its σ from it, make the frame ambiguous, when they are too few or too close
    /// together in azimuth for a fit of their own (the set rule of `stayed_with_prior`). At least
    /// three of them, within the gate or beyond it (where the world goes as the platform passes
    /// it), that the prior's velocity explains and the best set's does not; more than chance puts
    /// near one velocity among the points left over; and more than twice those near the velocity as
    /// far from the best set's on the other side (the clutter about the static profile: ghosts,
    /// cells mixing a reflector with a mover, the skirts of strong reflectors). A platform at
    /// 2.5 m/s whose world had shrunk to a wall at 50–54°, five walkers wider than the wall taken at
    /// 2.13 m/s (random-185, RadarTrack profile).
    fn stayed_points(
        &self,
        points: &[Point],
        best: &Fit,
        prior: VelocityPrior,
    ) -> Option<NoEstimate> {
        let p = &self.params;
        let tau = p.inlier_threshold_mps;
        let from = prior.velocity_mps;
        // Beyond two gates and three of the best fit's σ (a loosely held fit wanders that far).
        let var = best.sse / best.core.saturating_sub(2).max(1) as f64;
        let sigma = (var * best.inv[0].max(best.inv[3])).sqrt();
        if separation_mps(best.v, from) <= 2.0 * tau + 3.0 * sigma {
            return None;
        }
        let mirror = [2.0 * best.v[0] - from[0], 2.0 * best.v[1] - from[1]];
        let (mut candidates, mut stayed, mut beside) = (0, 0, 0);
        for &i in self.pool.iter().chain(&self.wide) {
            if fit::residual(&points[i], best.v).abs() >= tau {
                candidates += 1;
                stayed += usize::from(fit::residual(&points[i], from).abs() < tau);
                beside += usize::from(fit::residual(&points[i], mirror).abs() < tau);
            }
        }
        // The prior's velocity is one hypothesis, not drawn from the points.
        let span = 2.0 * p.max_radial_velocity_mps;
        let by_chance =
            if span.is_finite() { chance_inliers(candidates, 2.0 * tau / span, 1) } else { 0 };
        (stayed >= MIN_VETO.max(by_chance).max(2 * beside + 1)).then_some(
            NoEstimate::RivalConsensus {
                best: best.count,
                best_mps: best.v,
                rival: stayed,
                rival_mps: from,
            },
        )
    }

    /// The world of two distinct rigid sets neither of which is the other's IQ image, by the prior
    /// (`agree`: whether each agrees with it) and their spreads in azimuth.
    fn choose(
        &mut self,
        points: &[Point],
        best: Fit,
        rival: &Fit,
        agree: (bool, bool),
    ) -> Result<Fit, NoEstimate> {
        let ratio = self.params.min_spread_ratio;
        // Each set's spread over its own points: those both velocities explain lie where their
        // radial speeds cross and say nothing of which set surrounds the radar.
        let best_spread = self.own_spread(points, best.v, rival.v);
        let rival_spread = self.own_spread(points, rival.v, best.v);
        let ambiguous = ambiguous(&best, rival);
        // The prior picks the set it agrees with, unless the other is much the wider: then the two
        // say different things (a group the estimate has been following, the world around it), and a
        // prior once taken from a group would hold it for as long as the group stays in view.
        match agree {
            (true, false) if rival_spread >= ratio * best_spread => return Err(ambiguous),
            (true, false) => return Ok(best),
            (false, true) if best_spread >= ratio * rival_spread => return Err(ambiguous),
            (false, true) => return self.fit_gated(points, rival.v),
            _ => {}
        }
        // Neither the image relation nor the prior tells them apart: the wider set is the world.
        if best_spread >= ratio * rival_spread {
            return Ok(best);
        }
        if rival_spread >= ratio * best_spread {
            return self.fit_gated(points, rival.v);
        }
        Err(ambiguous)
    }

    /// Whether a set that is not the best set's rival (below its support, or found only with the
    /// points beyond the azimuth gate) makes the frame ambiguous; called when the prior does not
    /// vouch for the best set.
    fn veto(
        &mut self,
        points: &[Point],
        best: &Fit,
        rival: Option<&Fit>,
        min_rival: usize,
    ) -> Option<NoEstimate> {
        let p = self.params;
        let distinct = |r: &Fit| distinct_sets(r, best, p.inlier_threshold_mps);
        let best_spread = self.azimuth_spread(points, best.v);
        // A set below the rival's support (too few points, or not beyond chance) still vetoes a
        // compact best set (within COMPACT_SPREAD_RAD) whose lines of sight it surrounds: the static
        // world surrounds the radar, a group walking as one is compact. Say a group of walkers ahead
        // and the few static reflectors left in the field of view (a narrow-range configuration, a
        // platform faster than the span, whose unfolded points the chance test does not count):
        // taking the group would be confidently wrong; the frame is ambiguous unless the temporal
        // prior vouches for the best set.
        if let Some(veto) = rival.filter(|r| r.count < min_rival && distinct(r)) {
            let veto_spread = self.azimuth_spread(points, veto.v);
            if best_spread <= COMPACT_SPREAD_RAD && veto_spread >= p.min_spread_ratio * best_spread
            {
                return Some(ambiguous(best, veto));
            }
        }
        // The points beside the radar, beyond the azimuth gate, join what the best set leaves in the
        // gate: walls along a narrow room seen on a short-range configuration, the group ahead the
        // largest set within ±60°. Their angles are too coarse to fit on, so a set they complete is
        // never taken; it only makes the frame ambiguous, by the rules above: as a rival when it has
        // the rival's support and the best set is not much the wider, as a veto of a compact best set
        // when it has not.
        if rival.is_some_and(|r| r.count >= min_rival && distinct(r)) || self.wide.is_empty() {
            return None;
        }
        let (wide, wide_spread) = self.wide_rival(points, best)?;
        let vetoes = if wide.count >= min_rival {
            best_spread < p.min_spread_ratio * wide_spread
        } else {
            best_spread <= COMPACT_SPREAD_RAD && wide_spread >= p.min_spread_ratio * best_spread
        };
        vetoes.then(|| ambiguous(best, &wide))
    }

    /// The best rigid set of at least three points, distinct from `best`, among the points `best`
    /// leaves out of the gate and those beyond the azimuth gate ([`WIDE_AZIMUTH_RAD`]), with its
    /// robust azimuth spread.
    fn wide_rival(&mut self, points: &[Point], best: &Fit) -> Option<(Fit, f64)> {
        let p = self.params;
        let mut pool = std::mem::take(&mut self.pool);
        pool.clear();
        pool.extend(
            self.gated
                .iter()
                .chain(&self.wide)
                .copied()
                .filter(|&i| fit::residual(&points[i], best.v).abs() >= p.inlier_threshold_mps),
        );
        let veto = self
            .smallest_set(points, &pool)
            .filter(|r| distinct_sets(r, best, p.inlier_threshold_mps))
            .map(|r| {
                let spread = Self::spread_of(
                    &mut self.abs_velocity,
                    points,
                    &pool,
                    r.v,
                    p.inlier_threshold_mps,
                );
                (r, spread)
            });
        self.pool = pool;
        veto
    }

    /// The best rigid set among `pool` down to three points, the fewest that test a two-component
    /// velocity at all (the sets that may veto the best one, [`veto`](Self::veto)).
    fn smallest_set(&mut self, points: &[Point], pool: &[usize]) -> Option<Fit> {
        if pool.len() < MIN_VETO {
            return None;
        }
        let params = DopplerParams { min_inliers: MIN_VETO, ..self.params };
        let v = self.ransac(points, pool).ok()?;
        Self::fit_set(&params, &mut self.core, points, pool, v).ok()
    }

    /// As [`azimuth_spread`](Self::azimuth_spread), leaving out the points `other` explains too.
    fn own_spread(&mut self, points: &[Point], v: [f64; 2], other: [f64; 2]) -> f64 {
        let tau = self.params.inlier_threshold_mps;
        let mut own = std::mem::take(&mut self.own);
        own.clear();
        own.extend(
            self.gated.iter().copied().filter(|&i| fit::residual(&points[i], other).abs() >= tau),
        );
        let spread = Self::spread_of(&mut self.abs_velocity, points, &own, v, tau);
        self.own = own;
        spread
    }

    /// Robust azimuth spread (`1.4826·MAD`, rad) of the gated points that are inliers of velocity `v`;
    /// 0 for fewer than 3 of them.
    fn azimuth_spread(&mut self, points: &[Point], v: [f64; 2]) -> f64 {
        let tau = self.params.inlier_threshold_mps;
        Self::spread_of(&mut self.abs_velocity, points, &self.gated, v, tau)
    }

    /// Robust azimuth spread (`1.4826·MAD`, rad) of the points of `set` within `tau` of velocity `v`;
    /// 0 for fewer than 3 of them.
    fn spread_of(
        scratch: &mut Vec<f64>,
        points: &[Point],
        set: &[usize],
        v: [f64; 2],
        tau: f64,
    ) -> f64 {
        scratch.clear();
        scratch.extend(
            set.iter()
                .filter(|&&i| fit::residual(&points[i], v).abs() < tau)
                .map(|&i| points[i].azimuth_rad),
        );
        if scratch.len() < 3 {
            return 0.0;
        }
        let median = |x: &mut [f64]| {
            let mid = x.len() / 2;
            *x.select_nth_unstable_by(mid, f64::total_cmp).1
        };
        let centre = median(scratch);
        for a in scratch.iter_mut() {
            *a = (*a - centre).abs();
        }
        1.4826 * median(scratch)
    }

    /// MSAC over minimal sets of two points of `pool`: each draw's velocity is scored by Σ min(e², τ²).
    fn ransac(&self, points: &[Point], pool: &[usize]) -> Result<[f64; 2], NoEstimate> {
        let thr2 = self.params.inlier_threshold_mps.powi(2);
        let n = pool.len();
        let mut rng = Rng::new(self.params.seed);
        let mut best: Option<([f64; 2], f64)> = None;
        if n >= 2 {
            // At least the draws the assumed outlier share needs; more while the best set so far holds
            // a smaller share of the points than assumed (strong reflectors' Doppler skirts and
            // range-migration sidelobes can outnumber the static points), up to 16 times as many.
            let log_miss = (1.0 - self.params.ransac_success_probability).clamp(1e-12, 1.0).ln();
            let (mut needed, cap) = (self.iterations, 16 * self.iterations);
            let mut draw = 0;
            while draw < needed.min(cap) {
                draw += 1;
                let a = rng.below(n);
                let b = (a + 1 + rng.below(n - 1)) % n;
                let mut normal = Normal::default();
                normal.add(&points[pool[a]]);
                normal.add(&points[pool[b]]);
                let Some(v) = normal.solve(self.params.max_condition) else { continue };
                let (mut cost, mut inliers) = (0.0, 0usize);
                for &i in pool {
                    let r2 = fit::residual(&points[i], v).powi(2);
                    cost += r2.min(thr2);
                    inliers += usize::from(r2 < thr2);
                }
                if best.is_none_or(|(_, c)| cost < c) {
                    best = Some((v, cost));
                    let good = (inliers as f64 / n as f64).powi(2);
                    let adaptive =
                        if good >= 1.0 { 1.0 } else { (log_miss / (1.0 - good).ln()).ceil() };
                    let adaptive = if adaptive.is_finite() { adaptive as usize } else { cap };
                    needed = self.iterations.max(adaptive.min(cap));
                }
            }
        }
        best.map(|(v, _)| v).ok_or_else(|| {
            let mut all = Normal::default();
            pool.iter().for_each(|&i| all.add(&points[i]));
            NoEstimate::IllConditioned { condition: all.condition() }
        })
    }

    /// [`fit_set`](Self::fit_set) on every gated point, from `v`.
    fn fit_gated(&mut self, points: &[Point], v: [f64; 2]) -> Result<Fit, NoEstimate> {
        Self::fit_set(&self.params, &mut self.core, points, &self.gated, v)
    }

    /// Least squares on the inliers of `v` among `pool`, re-selecting the inliers until they settle (at
    /// most 4 rounds); then the velocity is refitted on the set's core
    /// ([`core_gate_sigmas`](DopplerParams::core_gate_sigmas)), the support staying the whole set.
    fn fit_set(
        p: &DopplerParams,
        scratch: &mut CoreScratch,
        points: &[Point],
        pool: &[usize],
        mut v: [f64; 2],
    ) -> Result<Fit, NoEstimate> {
        let needed = p.min_inliers.max(3);
        let mut previous = usize::MAX;
        for _ in 0..4 {
            let mut normal = Normal::default();
            for &i in pool {
                if fit::residual(&points[i], v).abs() < p.inlier_threshold_mps {
                    normal.add(&points[i]);
                }
            }
            if normal.count < needed {
                return Err(NoEstimate::TooFewInliers { inliers: normal.count, needed });
            }
            v = normal
                .solve(p.max_condition)
                .ok_or(NoEstimate::IllConditioned { condition: normal.condition() })?;
            if normal.count == previous {
                break;
            }
            previous = normal.count;
        }
        // The set is fixed by the static gate at the whole-set fit; its core is re-selected around
        // the core's own fit, from the residuals' robust spread.
        let CoreScratch { set, residuals } = scratch;
        set.clear();
        set.extend(
            pool.iter()
                .copied()
                .filter(|&i| fit::residual(&points[i], v).abs() < p.inlier_threshold_mps),
        );
        let count = set.len();
        if count < needed {
            return Err(NoEstimate::TooFewInliers { inliers: count, needed });
        }
        let snr_sum: f64 = set.iter().map(|&i| points[i].snr_db).sum();
        let mut gate = p.inlier_threshold_mps;
        let mut previous = count;
        let rounds = if p.core_gate_sigmas.is_finite() { 4 } else { 0 };
        for _ in 0..rounds {
            residuals.clear();
            residuals.extend(set.iter().map(|&i| fit::residual(&points[i], v).abs()));
            let mid = residuals.len() / 2;
            let spread = 1.4826 * *residuals.select_nth_unstable_by(mid, f64::total_cmp).1;
            let next = (p.core_gate_sigmas * spread).max(p.core_gate_floor_mps);
            if next.partial_cmp(&gate) != Some(std::cmp::Ordering::Less) {
                break;
            }
            let mut normal = Normal::default();
            for &i in set.iter() {
                if fit::residual(&points[i], v).abs() < next {
                    normal.add(&points[i]);
                }
            }
            let Some(core_v) =
                (normal.count >= needed).then(|| normal.solve(p.max_condition)).flatten()
            else {
                break;
            };
            (v, gate) = (core_v, next);
            if normal.count == previous {
                break;
            }
            previous = normal.count;
        }
        let mut normal = Normal::default();
        let mut sse = 0.0;
        for &i in set.iter() {
            let e = fit::residual(&points[i], v);
            if e.abs() < gate {
                sse += e * e;
                normal.add(&points[i]);
            }
        }
        if normal.count < needed {
            return Err(NoEstimate::TooFewInliers { inliers: normal.count, needed });
        }
        let inv =
            normal.inverse().ok_or(NoEstimate::IllConditioned { condition: normal.condition() })?;
        Ok(Fit { v, count, core: normal.count, sse, inv, snr_db: snr_sum / count as f64 })
    }

    /// Labels the points by `fit`, fills `out`, and applies the σ and unambiguous-speed gates.
    fn commit(
        &mut self,
        points: &[Point],
        fit: &Fit,
        out: &mut EgoVelocity,
    ) -> Result<(), NoEstimate> {
        let p = self.params;
        let v = fit.v;
        for &i in &self.gated {
            if fit::residual(&points[i], v).abs() < p.inlier_threshold_mps {
                self.labels[i] = PointClass::Static;
                out.inliers.push(i);
            } else {
                out.outliers.push(i);
            }
        }
        let n = fit.core;
        let dof = (n - 2).max(1);
        let var = fit.sse / dof as f64;
        let inv = fit.inv;
        let offset = p.sigma_offset_mps.powi(2);
        let covariance =
            |var: f64| [var * inv[0] + offset, var * inv[1], var * inv[2], var * inv[3] + offset];
        out.fit_covariance = covariance(var);
        out.covariance = covariance(var * small_sample_variance_factor(dof));
        out.velocity_mps = v;
        out.speed_mps = v[0].hypot(v[1]);
        out.heading_rad = v[0].atan2(v[1]);
        out.residual_rms_mps = (fit.sse / n as f64).sqrt();
        if out.speed_mps > p.max_radial_velocity_mps {
            return Err(NoEstimate::BeyondUnambiguous {
                speed_mps: out.speed_mps,
                limit_mps: p.max_radial_velocity_mps,
            });
        }
        let sigma = out.sigma_mps();
        if sigma > p.max_sigma_mps {
            return Err(NoEstimate::SigmaTooLarge { sigma_mps: sigma, max_mps: p.max_sigma_mps });
        }
        Ok(())
    }
}

/// The larger per-axis standard deviation of a row-major 2 × 2 covariance.
fn larger_axis_sigma(c: &[f64; 4]) -> f64 {
    c[0].max(c[3]).max(0.0).sqrt()
}

/// How much wider a variance estimated from `dof` residual degrees of freedom must be for its 3σ to
/// cover as often as a known variance's: (t / 3)², t the Student quantile at the normal's 3σ level
/// (one-sided 0.99865). A fit of five points (3 degrees of freedom) has t = 9.22, so its residual σ is
/// widened 3.07 times; twenty points, 1.14 times. Exact to four digits (tabled to 20 degrees of freedom,
/// then the Cornish–Fisher series to ν⁻³).
fn small_sample_variance_factor(dof: usize) -> f64 {
    const T: [f64; 20] = [
        235.8015, 19.2067, 9.2189, 6.6202, 5.5071, 4.9041, 4.5300, 4.2766, 4.0943, 3.9569, 3.8499,
        3.7643, 3.6942, 3.6358, 3.5864, 3.5441, 3.5075, 3.4755, 3.4472, 3.4222,
    ];
    let t = match dof {
        0 => f64::INFINITY,
        1..=20 => T[dof - 1],
        _ => {
            let (z, nu) = (3.0_f64, dof as f64);
            let z2 = z * z;
            z + z * (z2 + 1.0) / (4.0 * nu)
                + z * ((5.0 * z2 + 16.0) * z2 + 3.0) / (96.0 * nu * nu)
                + z * (((3.0 * z2 + 19.0) * z2 + 17.0) * z2 - 15.0) / (384.0 * nu * nu * nu)
        }
    };
    (t / 3.0).powi(2)
}

/// The probability, over all of a RANSAC's draws, that some draw's velocity collects by chance as many
/// points it was not drawn through as a set has: below this the set is taken as real.
const CHANCE_FALSE_ALARM: f64 = 0.01;

/// A best rigid set whose lines of sight spread (`1.4826·MAD` of their azimuths) no wider than this,
/// 10°, is compact: a group walking together looks so, and so does a corridor seen far ahead. Such a
/// set can be vetoed by a wider one too small to be a rival ([`DopplerEgo::estimate_with_prior`]); a
/// wider set cannot (a static world across the view is not vetoed by three movers around it).
const COMPACT_SPREAD_RAD: f64 = 10.0 * std::f64::consts::PI / 180.0;

/// Points beyond the azimuth gate up to this, 85°, still vote against a best set the prior does not
/// vouch for ([`DopplerEgo::estimate_with_prior`]); nearer ±90° the arcsine of the phase difference
/// saturates.
const WIDE_AZIMUTH_RAD: f64 = 85.0 * std::f64::consts::PI / 180.0;

/// The fewest points that test a two-component velocity at all: the smallest set that may say the
/// best one is not the world.
const MIN_VETO: usize = 3;

/// The narrower gates (τ/2, τ/4, … τ/2^this) at which a static set is also tested against chance.
const TIGHT_GATES: u32 = 3;

/// Whether `set` agrees with the prior and `best` is farther from it than `set` by more than
/// `margin` (within the prior's tolerance or not).
fn stayed_with_prior(best: &Fit, set: &Fit, prior: Option<VelocityPrior>, margin: f64) -> bool {
    prior.is_some_and(|prior| {
        let from = |f: &Fit| separation_mps(f.v, prior.velocity_mps);
        from(set) <= prior.tolerance_mps && from(best) > from(set) + margin
    })
}

/// The distance between two velocities, m/s.
fn separation_mps(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Whether two rigid sets are two velocities, not one: farther apart than two static gates `tau`.
fn distinct_sets(a: &Fit, b: &Fit, tau: f64) -> bool {
    separation_mps(a.v, b.v) > 2.0 * tau
}

/// The frame is ambiguous between the best set and `other`.
fn ambiguous(best: &Fit, other: &Fit) -> NoEstimate {
    NoEstimate::RivalConsensus {
        best: best.count,
        best_mps: best.v,
        rival: other.count,
        rival_mps: other.v,
    }
}

/// The fewest points `k` such that `draws` velocity hypotheses, each meeting each of `others` points with
/// probability `p`, have together less than [`CHANCE_FALSE_ALARM`] of collecting `k` or more of them
/// (a union bound on the binomial tail `P(X ≥ k)`); `others + 1` when no count is that unlikely.
fn chance_inliers(others: usize, p: f64, draws: usize) -> usize {
    if others == 0 || p.is_nan() || p <= 0.0 {
        return 0;
    }
    if p >= 1.0 {
        return others + 1;
    }
    let (mut below, mut pmf) = (0.0, (1.0 - p).powi(others.min(i32::MAX as usize) as i32));
    for k in 0..=others {
        // `below` is P(X < k).
        if draws as f64 * (1.0 - below) < CHANCE_FALSE_ALARM {
            return k;
        }
        below += pmf;
        pmf *= (others - k) as f64 / (k + 1) as f64 * p / (1.0 - p);
    }
    others + 1
}
