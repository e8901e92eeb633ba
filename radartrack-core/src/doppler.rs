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
}

impl Default for DopplerParams {
    /// Range 0.3–100 m, SNR ≥ 15 dB, ±60°, leakage < 0.5 m and < 0.02 m/s, standstill below
    /// 3 mm/s for 75 % of the points (REVE uses 0.05 m/s for bin-quantised Doppler; the sub-bin Doppler
    /// here resolves a few mm/s, so a crawling platform is not declared stopped), RANSAC p = 0.9999 with 50 % outliers (33 draws), inlier threshold
    /// 0.1 m/s (two Doppler bins of the RadarTrack profile), condition ≤ 1000, ≥ 5 inliers, σ ≤ 0.1 m/s.
    fn default() -> Self {
        Self {
            min_range_m: 0.3,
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
    /// Covariance of `velocity_mps`, row-major 2 × 2, (m/s)².
    pub covariance: [f64; 4],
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
        self.covariance[0].max(self.covariance[3]).max(0.0).sqrt()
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

/// The Doppler ego-velocity estimator. Keep one and call [`estimate_into`](Self::estimate_into) every
/// frame: it reuses its buffers and those of the output.
#[derive(Debug, Clone)]
pub struct DopplerEgo {
    params: DopplerParams,
    iterations: usize,
    gated: Vec<usize>,
    abs_velocity: Vec<f64>,
    labels: Vec<PointClass>,
}

impl DopplerEgo {
    /// An estimator with `params`.
    pub fn new(params: DopplerParams) -> Self {
        Self {
            iterations: params.ransac_iterations(),
            params,
            gated: Vec::new(),
            abs_velocity: Vec::new(),
            labels: Vec::new(),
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
        out.clear();
        self.gate(points);
        let needed = self.params.min_inliers.max(3);
        if self.gated.len() < needed {
            return Err(NoEstimate::TooFewPoints { gated: self.gated.len(), needed });
        }
        if self.standstill(points, out) {
            return Ok(());
        }
        let result = self.ransac(points).and_then(|best| self.refine(points, best, out));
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
        for (i, pt) in points.iter().enumerate() {
            let keep = pt.range_m >= p.min_range_m
                && pt.range_m <= p.max_range_m
                && pt.snr_db >= p.min_snr_db
                && pt.azimuth_rad.abs() <= p.max_azimuth_rad
                && pt.radial_velocity_mps.is_finite()
                && !(pt.range_m < p.leakage_range_m
                    && pt.radial_velocity_mps.abs() < p.leakage_velocity_mps);
            self.labels.push(if keep { PointClass::Moving } else { PointClass::Gated });
            if keep {
                self.gated.push(i);
            }
        }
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

    /// MSAC over minimal sets of two points: each draw's velocity is scored by Σ min(e², τ²).
    fn ransac(&self, points: &[Point]) -> Result<[f64; 2], NoEstimate> {
        let thr2 = self.params.inlier_threshold_mps.powi(2);
        let n = self.gated.len();
        let mut rng = Rng::new(self.params.seed);
        let mut best: Option<([f64; 2], f64)> = None;
        for _ in 0..self.iterations {
            let a = rng.below(n);
            let b = (a + 1 + rng.below(n - 1)) % n;
            let mut normal = Normal::default();
            normal.add(&points[self.gated[a]]);
            normal.add(&points[self.gated[b]]);
            let Some(v) = normal.solve(self.params.max_condition) else { continue };
            let cost: f64 =
                self.gated.iter().map(|&i| fit::residual(&points[i], v).powi(2).min(thr2)).sum();
            if best.is_none_or(|(_, c)| cost < c) {
                best = Some((v, cost));
            }
        }
        best.map(|(v, _)| v).ok_or_else(|| {
            let mut all = Normal::default();
            self.gated.iter().for_each(|&i| all.add(&points[i]));
            NoEstimate::IllConditioned { condition: all.condition() }
        })
    }

    /// Least squares on the inliers of `v`, re-selecting the inliers until they settle (at most 4
    /// rounds), then the covariance and the σ gate.
    fn refine(
        &mut self,
        points: &[Point],
        mut v: [f64; 2],
        out: &mut EgoVelocity,
    ) -> Result<(), NoEstimate> {
        let p = self.params;
        let needed = p.min_inliers.max(3);
        let mut previous = usize::MAX;
        for _ in 0..4 {
            let mut normal = Normal::default();
            for &i in &self.gated {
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
        let mut sse = 0.0;
        for &i in &self.gated {
            let e = fit::residual(&points[i], v);
            if e.abs() < p.inlier_threshold_mps {
                sse += e * e;
                self.labels[i] = PointClass::Static;
                out.inliers.push(i);
            } else {
                out.outliers.push(i);
            }
        }
        let n = out.inliers.len();
        if n < needed {
            return Err(NoEstimate::TooFewInliers { inliers: n, needed });
        }
        let mut inlier_normal = Normal::default();
        out.inliers.iter().for_each(|&i| inlier_normal.add(&points[i]));
        let inv = inlier_normal
            .inverse()
            .ok_or(NoEstimate::IllConditioned { condition: inlier_normal.condition() })?;
        let var = sse / (n - 2) as f64;
        let offset = p.sigma_offset_mps.powi(2);
        out.covariance = [var * inv[0] + offset, var * inv[1], var * inv[2], var * inv[3] + offset];
        out.velocity_mps = v;
        out.speed_mps = v[0].hypot(v[1]);
        out.heading_rad = v[0].atan2(v[1]);
        out.residual_rms_mps = (sse / n as f64).sqrt();
        let sigma = out.sigma_mps();
        if sigma > p.max_sigma_mps {
            return Err(NoEstimate::SigmaTooLarge { sigma_mps: sigma, max_mps: p.max_sigma_mps });
        }
        Ok(())
    }
}
