//! The per-frame pipeline: DSP → Doppler ego-velocity → phase ego-speed, side by side.

use radar_hal::{AdcFrame, FrameMeta, FrameSource, RadarConfig};

use crate::{
    DopplerEgo, DopplerParams, DspError, DspOutput, DspParams, DspPlan, EgoVelocity, NoEstimate,
    PhaseEstimator, PhaseNoEstimate, PhaseOptions, Point, PointClass, Reason, SpeedEstimate,
    StaticReflector, VelocityPrior, iq::IqCorrector,
};

pub mod lossy;
mod range_rate;
mod workers;
mod yaw;

pub use self::workers::{DspWorkers, WorkerStopped};
use self::yaw::{YawRate, YawTracker, at_origin};

/// The fastest yaw the frame-to-frame azimuth match follows, rad/s (a matched reflector's azimuth may
/// change by this times the frame period).
const MAX_YAW_RATE_RAD_PER_S: f64 = 3.0;

/// The IF anti-aliasing filter rolls off in the last tenth of the band: shaped noise, spurs with
/// random Doppler and the IQ images of near reflectors sit there, so points beyond this fraction of
/// the maximum range never join the static set.
pub const IF_EDGE_FRACTION: f64 = 0.9;

/// Which estimators a [`Pipeline`] runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Estimators {
    /// Phase-based only. The Doppler fit still runs, because it supplies the static reflectors and the
    /// heading, but its speed is not reported.
    Phase,
    /// Doppler-based only.
    Doppler,
    /// Both.
    Both,
}

/// Tuning of a [`Pipeline`].
#[derive(Debug, Clone, PartialEq)]
pub struct PipelineOptions {
    /// DSP parameters.
    pub dsp: DspParams,
    /// Doppler fit parameters.
    pub doppler: DopplerParams,
    /// Phase estimator options.
    pub phase: PhaseOptions,
    /// Which speeds to report.
    pub estimators: Estimators,
    /// The temporal prior's acceleration bound, m/s²: a velocity change since the last estimate larger
    /// than this times the elapsed time (plus three σ) is refused as [`Reason::ImplausibleJump`], and a
    /// rival rigid set is resolved by it. Default 10 m/s². Infinite turns the prior off.
    pub max_acceleration_mps2: f64,
    /// The prior is forgotten after this long without an estimate, s (and after a restart: a frame
    /// index or timestamp that goes backwards). Default 1 s.
    pub prior_max_age_s: f64,
    /// The phase speed is refused ([`Reason::MethodsDisagree`]) when it differs from the Doppler speed
    /// of the same frame by more than this many combined σ plus 2 mm/s, or points the other way along
    /// its heading by more than that. Default 5.
    pub max_disagreement_sigmas: f64,
}

impl Default for PipelineOptions {
    fn default() -> Self {
        Self {
            dsp: DspParams::default(),
            doppler: DopplerParams::default(),
            phase: PhaseOptions::default(),
            estimators: Estimators::Both,
            max_acceleration_mps2: 10.0,
            prior_max_age_s: 1.0,
            max_disagreement_sigmas: 5.0,
        }
    }
}

/// Turns frames into [`SpeedEstimate`]s. Plans and buffers are made once in [`new`](Self::new);
/// [`process`](Self::process) allocates nothing once the point buffers have grown to a frame's size.
///
/// Incomplete frames (zero-filled byte ranges) are handled per estimator, and the estimate says which
/// (`complete: false`):
/// - the **Doppler** speed is absent with the reason [`Reason::FrameIncomplete`]: a zero-filled chirp
///   smears every Doppler bin of its range bins;
/// - the **phase** speed is estimated from the longest run of loops that arrived whole, on the
///   reflectors followed from earlier frames and the last heading (see [`PhaseEstimator::estimate`]).
///
/// Integrity: an estimate is either right within its σ or absent with a [`Reason`]. On a complete frame
/// the phase speed needs this frame's Doppler fit (its static set and heading): when the Doppler stage
/// finds none, or finds the static world ambiguous, the phase speed is absent with the same reason
/// rather than measured on reflectors that may no longer be there. Both speeds pass a temporal prior
/// (bounded acceleration, [`PipelineOptions::max_acceleration_mps2`]) when an earlier estimate is recent,
/// and the phase speed must agree with the Doppler speed within their σ.
///
/// The phase estimator reads its phases from the DSP's range-FFT cube, so the range FFT is done once.
///
/// # Examples
///
/// ```
/// use radar_hal::{AdcFrame, FrameSource, RadarConfig, sim::{Scene, SimRadar}};
/// use radartrack_core::Pipeline;
///
/// let config = RadarConfig::radartrack();
/// let mut sim = SimRadar::new(config.clone(), Scene::builtin("corridor").unwrap(), 1)?;
/// let mut pipeline = Pipeline::new(&config).expect("a valid configuration");
/// let mut frame = AdcFrame::new(config.layout());
/// let meta = sim.read_frame(&mut frame)?;
/// let estimate = pipeline.process(&frame, &meta);
/// let speed = estimate.phase_speed_mps.expect("static walls give a phase speed");
/// assert!((speed - sim.truth(0).speed_mps).abs() < 0.01);
/// # Ok::<(), radar_hal::Error>(())
/// ```
#[derive(Debug)]
pub struct Pipeline {
    options: PipelineOptions,
    dsp: DspPlan,
    out: DspOutput,
    doppler: DopplerEgo,
    ego: EgoVelocity,
    phase: PhaseEstimator,
    reflectors: Vec<StaticReflector>,
    /// When, after the frame start, the points' positions hold, s: the centre of the chirp train. The
    /// range–Doppler map integrates the whole train, so a point sits where its reflector was half way
    /// through it (at 3.5 m/s the platform moves 7 cm by then, more than a range bin).
    points_time_s: f64,
    /// One loop of the chirp train (every slot once), s.
    loop_period_s: f64,
    last_heading_rad: f64,
    doppler_prior: Prior<[f64; 2]>,
    phase_prior: Prior<f64>,
    iq: IqCorrector,
    /// The copy of an incomplete frame that `lossy` repairs (kept to spare an allocation per frame).
    repair: Option<AdcFrame>,
    /// The yaw rate from the static reflectors' azimuths, frame to frame.
    yaw: YawTracker,
    /// The virtual array's phase centre (x right, y forward), m: the point whose velocity both
    /// estimators measure. Its velocity differs from the origin's by `ω × c` while the platform yaws.
    array_centre_m: [f64; 2],
}

/// The centre of the chirp train after the frame start, s: the mean of the chirps' ramp starts, where a
/// range–Doppler map's detection sits in time.
fn chirp_train_centre_s(config: &RadarConfig) -> f64 {
    let layout = config.layout();
    0.5 * layout.loops.saturating_sub(1) as f64 * config.loop_period_s()
        + 0.5 * layout.slots.saturating_sub(1) as f64 * config.chirp_period_s()
}

/// The last accepted estimate of one method, for the temporal prior.
#[derive(Debug, Clone, Copy, Default)]
struct Prior<T> {
    /// Frame index, timestamp (s), value, σ.
    last: Option<(u64, f64, T, f64)>,
    /// Consecutive frames refused as jumps.
    refused: u32,
}

impl<T: Copy> Prior<T> {
    /// The last value, its σ and the time since it, if recent and in the past.
    fn recent(&self, frame: u64, timestamp_s: f64, max_age_s: f64) -> Option<(T, f64, f64)> {
        let (f, t, v, s) = self.last?;
        let dt = timestamp_s - t;
        (frame > f && dt > 0.0 && dt <= max_age_s).then_some((v, s, dt))
    }

    fn accept(&mut self, frame: u64, timestamp_s: f64, value: T, sigma: f64) {
        self.last = Some((frame, timestamp_s, value, sigma));
        self.refused = 0;
    }

    /// Counts a refusal; after three in a row the prior itself is suspect and is forgotten.
    fn refuse(&mut self) {
        self.refused += 1;
        if self.refused >= 3 {
            *self = Self { last: None, refused: 0 };
        }
    }
}

impl Pipeline {
    /// A pipeline for frames of `config` with default options.
    ///
    /// # Errors
    ///
    /// When the DSP cannot be planned for `config`.
    pub fn new(config: &RadarConfig) -> Result<Self, DspError> {
        Self::with_options(config, PipelineOptions::default())
    }

    /// A pipeline with `options`.
    ///
    /// # Errors
    ///
    /// When the DSP cannot be planned for `config`.
    pub fn with_options(config: &RadarConfig, options: PipelineOptions) -> Result<Self, DspError> {
        let dsp = DspPlan::with_params(config, options.dsp)?;
        let out = DspOutput::new(&dsp);
        let doppler = DopplerParams {
            max_radial_velocity_mps: options
                .doppler
                .max_radial_velocity_mps
                .min(config.max_radial_velocity_mps()),
            range_bins: dsp.range_bins(),
            max_range_m: options.doppler.max_range_m.min(IF_EDGE_FRACTION * config.max_range_m()),
            ..options.doppler
        };
        Ok(Self {
            doppler: DopplerEgo::new(doppler),
            doppler_prior: Prior::default(),
            phase_prior: Prior::default(),
            iq: IqCorrector::new(&AdcFrame::new(config.layout())),
            phase: PhaseEstimator::with_options(config, options.phase.clone()),
            options,
            dsp,
            out,
            ego: EgoVelocity::default(),
            reflectors: Vec::new(),
            points_time_s: chirp_train_centre_s(config),
            loop_period_s: config.loop_period_s(),
            last_heading_rad: 0.0,
            repair: None,
            yaw: YawTracker::new(
                config.frame_period_s,
                1.5 * config.range_resolution_m(),
                MAX_YAW_RATE_RAD_PER_S,
            ),
            array_centre_m: array_centre_m(config),
        })
    }

    /// Estimates both speeds for one frame.
    ///
    /// An incomplete frame (bytes lost and zero-filled) is estimated from its repaired loops when it
    /// lost little enough ([`lossy`]), flagged `complete: false` with widened σ.
    pub fn process(&mut self, frame: &AdcFrame, meta: &FrameMeta) -> SpeedEstimate {
        if !meta.is_complete()
            && frame.layout() == self.dsp.layout()
            && let Some(e) = self.process_incomplete(frame, meta)
        {
            return e;
        }
        let mut e = blank_estimate(meta);
        if frame.layout() != self.dsp.layout() {
            e.phase_reason = Some(Reason::LayoutMismatch);
            e.doppler_reason = e.phase_reason;
            return e;
        }
        let input = self.iq.correct(frame, meta.index);
        self.dsp.process(input, &mut self.out);
        self.estimate_points(meta, e)
    }

    /// Whether `frame` can be estimated from a DSP output made elsewhere ([`prepare`](Self::prepare),
    /// [`process_dsp`](Self::process_dsp)): it is complete and of this pipeline's layout. Any other
    /// frame goes through [`process`](Self::process), after the frames before it.
    pub fn can_process_apart(&self, frame: &AdcFrame, meta: &FrameMeta) -> bool {
        meta.is_complete() && frame.layout() == self.dsp.layout()
    }

    /// The first stage of [`process`](Self::process), for a frame whose DSP runs elsewhere (another
    /// thread's [`DspPlan`], see [`DspWorkers`]): the receiver's IQ imbalance,
    /// estimated from this and the last frames, corrected in `frame` itself. Frames must come here in
    /// their order, and each must then reach [`process_dsp`](Self::process_dsp), before any later
    /// frame does.
    pub fn prepare(&mut self, frame: &mut AdcFrame, meta: &FrameMeta) {
        self.iq.correct_in_place(frame, meta.index);
    }

    /// The rest of [`process`](Self::process) on `out`, the DSP output of a frame [`prepare`]d here
    /// (made by a [`DspPlan`] with this pipeline's DSP parameters): the same estimate `process` gives.
    /// `out` is swapped with the pipeline's own output, so it comes back holding an earlier frame's,
    /// for reuse.
    ///
    /// [`prepare`]: Self::prepare
    ///
    /// # Panics
    ///
    /// If `out` was made for another layout.
    pub fn process_dsp(&mut self, meta: &FrameMeta, out: &mut DspOutput) -> SpeedEstimate {
        assert_eq!(out.layout(), self.dsp.layout(), "DspOutput was made for another plan");
        std::mem::swap(&mut self.out, out);
        self.estimate_points(meta, blank_estimate(meta))
    }

    /// The DSP parameters (for a [`DspPlan`] whose output goes to [`process_dsp`](Self::process_dsp)).
    pub fn dsp_params(&self) -> &crate::DspParams {
        self.dsp.params()
    }

    /// Everything after the DSP: the Doppler fit, the phase speed and their checks, on `self.out`.
    fn estimate_points(&mut self, meta: &FrameMeta, mut e: SpeedEstimate) -> SpeedEstimate {
        self.reflectors.clear();
        let doppler_fit = if !meta.is_complete() {
            e.doppler_reason = Some(Reason::FrameIncomplete);
            None
        } else if self.out.points().is_empty() {
            e.doppler_reason = Some(Reason::NoDetections);
            Some(Reason::NoDetections)
        } else {
            self.fit_doppler(meta, &mut e).err()
        };
        // Only a fit of this frame has inliers among this frame's points (an incomplete frame beyond
        // repair keeps the last frame's fit, whose indices may be past this frame's points).
        let fitted = doppler_fit.is_none() && meta.is_complete();
        if fitted && !self.ego.zero_velocity && self.range_rates_contradict() {
            // The fit's radial velocities are whole spans off the static reflectors' range rates: the
            // Doppler folded (by two spans or more, which two TDM slots cannot reveal).
            self.withdraw_doppler(&mut e);
            e.phase_reason = Some(Reason::BeyondUnambiguous);
            self.phase.reset();
            return e;
        }
        let yaw = if doppler_fit.is_none() {
            self.yaw.update(meta.index, self.ego.velocity_mps, &self.reflectors)
        } else {
            self.yaw.reset();
            None
        };
        if self.options.estimators == Estimators::Doppler {
            self.correct_for_yaw(yaw, &mut e);
            return e;
        }
        // On a complete frame the phase needs this frame's static set: without one it would measure
        // reflectors that may have gone (or the wrong rigid set).
        if let Some(reason) = doppler_fit {
            e.phase_reason = Some(reason);
            self.phase.reset();
            return e;
        }
        let hint =
            (e.velocity_mps.is_some() && !self.ego.zero_velocity).then_some(self.ego.velocity_mps);
        self.phase.set_velocity_hint(hint);
        self.phase
            .set_heading_sigma(hint.and_then(|v| heading_sigma_rad(v, &self.ego.fit_covariance)));
        self.phase
            .set_heading_cost_sigma(hint.and_then(|v| heading_sigma_rad(v, &self.ego.covariance)));
        let cube = self.out.range_cube();
        match self.phase.estimate_range_fft(
            cube.as_slice(),
            meta,
            &self.reflectors,
            self.last_heading_rad,
        ) {
            Ok(p) => self.accept_phase(meta, &p, &mut e),
            Err(why) => {
                e.phase_reason = Some(phase_reason(&why));
                if matches!(why, PhaseNoEstimate::BeyondUnambiguous { .. }) {
                    // The static set's own phases advance by about half a turn per loop: the platform
                    // is at or beyond the span, and the Doppler fit that chose them fitted a world whose
                    // boresight points had folded.
                    self.withdraw_doppler(&mut e);
                    return e;
                }
            }
        }
        self.correct_for_yaw(yaw, &mut e);
        e
    }

    /// Whether the static reflectors' range rates over the frame differ from the Doppler fit's radial
    /// velocities by more than the unambiguous speed (a fold by one span makes it twice that).
    fn range_rates_contradict(&self) -> bool {
        let limit = self.doppler.params().max_radial_velocity_mps;
        range_rate::range_rate_mismatch_mps(
            self.out.range_cube().as_slice(),
            self.dsp.layout(),
            self.loop_period_s,
            self.dsp.range_bin_m(),
            self.out.points(),
            &self.ego.inliers,
            self.ego.velocity_mps,
        )
        .is_some_and(|m| m.abs() > limit)
    }

    /// Takes back this frame's Doppler estimate (and the yaw rate measured with it) as beyond the
    /// unambiguous span, and forgets the Doppler prior it set.
    fn withdraw_doppler(&mut self, e: &mut SpeedEstimate) {
        e.doppler_speed_mps = None;
        e.doppler_sigma_mps = None;
        e.velocity_mps = None;
        e.velocity_covariance = None;
        e.heading_rad = None;
        e.doppler_reason = Some(Reason::BeyondUnambiguous);
        self.doppler_prior = Prior::default();
        self.yaw.reset();
    }

    /// Moves both velocities from the array centre, where they were measured, to the radar origin
    /// (`v − ω × c`), widens their σ by the yaw rate's (`σ_ω·|c|`), and reports the yaw rate. Nothing
    /// changes without a yaw rate or for a stationary platform (whose speed reads exactly 0).
    fn correct_for_yaw(&self, yaw: Option<YawRate>, e: &mut SpeedEstimate) {
        let Some(yaw) = yaw else { return };
        e.yaw_rate_rad_per_s = Some(yaw.rad_per_s);
        e.yaw_rate_sigma_rad_per_s = Some(yaw.sigma_rad_per_s);
        let c = self.array_centre_m;
        let extra = (yaw.sigma_rad_per_s * c[0].hypot(c[1])).powi(2);
        // One method's velocity, its covariance, its speed (when reported) and its σ, moved.
        let move_to_origin = |velocity: &mut Option<[f64; 2]>,
                              covariance: &mut Option<[f64; 4]>,
                              speed: &mut Option<f64>,
                              sigma: &mut Option<f64>| {
            let Some(v) = velocity.as_mut() else { return };
            *v = at_origin(*v, c, yaw.rad_per_s);
            if let Some(cov) = covariance.as_mut() {
                cov[0] += extra;
                cov[3] += extra;
            }
            if speed.is_some() {
                *speed = Some(v[0].hypot(v[1]));
                *sigma = sigma.map(|s| (s * s + extra).sqrt());
            }
        };
        if !self.ego.zero_velocity {
            move_to_origin(
                &mut e.velocity_mps,
                &mut e.velocity_covariance,
                &mut e.doppler_speed_mps,
                &mut e.doppler_sigma_mps,
            );
        }
        if !e.stationary {
            move_to_origin(
                &mut e.phase_velocity_mps,
                &mut e.phase_velocity_covariance,
                &mut e.phase_speed_mps,
                &mut e.phase_sigma_mps,
            );
        }
    }

    /// Checks the phase speed against the Doppler speed and the temporal prior, and fills `e`.
    fn accept_phase(&mut self, meta: &FrameMeta, p: &crate::PhaseSpeed, e: &mut SpeedEstimate) {
        let speed = p.speed_mps.abs();
        let sigma = p.sigma_mps;
        if p.within_frame_mps > 0.0 && e.velocity_mps.is_some() {
            // The Doppler peak is a window-weighted mean velocity too: the within-frame motion the
            // phases saw is its model error (1.5 times it: the Hann weights are narrower than the
            // linear slope's).
            let extra = (1.5 * p.within_frame_mps).powi(2);
            for c in [&mut self.ego.covariance, &mut self.ego.fit_covariance] {
                c[0] += extra;
                c[3] += extra;
            }
            e.velocity_covariance = Some(self.ego.covariance);
            if e.doppler_sigma_mps.is_some() {
                e.doppler_sigma_mps = Some(self.ego.sigma_mps());
            }
        }
        if let (Some(v), true) = (e.velocity_mps, meta.is_complete()) {
            let doppler_speed = v[0].hypot(v[1]);
            let doppler_sigma = self.ego.fit_sigma_mps();
            let allowed = self.options.max_disagreement_sigmas * doppler_sigma.hypot(sigma) + 0.002;
            // The phase speed is signed along its heading: a set of static reflectors read backwards
            // (one reflector's IQ image, a mover taken for static) gives the Doppler's speed with the
            // opposite sign, which the magnitudes alone do not tell.
            let (sh, ch) = p.heading_rad.sin_cos();
            let doppler_along = v[0] * sh + v[1] * ch;
            let opposed = p.speed_mps * doppler_along < 0.0
                && p.speed_mps.abs().min(doppler_along.abs()) > allowed;
            if (speed - doppler_speed).abs() > allowed || opposed {
                e.phase_reason = Some(Reason::MethodsDisagree);
                return;
            }
        }
        if let Some((last, last_sigma, dt)) =
            self.phase_prior.recent(meta.index, meta.timestamp_s, self.options.prior_max_age_s)
        {
            let allowed = self.options.max_acceleration_mps2 * dt + 3.0 * last_sigma.hypot(sigma);
            if (speed - last).abs() > allowed {
                self.phase_prior.refuse();
                e.phase_reason = Some(Reason::ImplausibleJump);
                return;
            }
        }
        self.phase_prior.accept(meta.index, meta.timestamp_s, speed, sigma);
        e.phase_speed_mps = Some(speed);
        e.phase_sigma_mps = Some(sigma);
        e.stationary = p.stationary;
        e.reflectors_used = p.reflectors_used;
        let (sh, ch) = p.heading_rad.sin_cos();
        let signed = p.speed_mps;
        e.phase_velocity_mps = Some([signed * sh, signed * ch]);
        // Along the heading the phase σ; across it the Doppler fit's cross-track variance (the heading's
        // uncertainty times the speed), or the phase σ at standstill.
        let across = if p.stationary {
            sigma * sigma
        } else {
            let c = &self.ego.covariance;
            let (ux, uy) = (ch, -sh);
            (ux * ux * c[0] + ux * uy * (c[1] + c[2]) + uy * uy * c[3]).max(sigma * sigma)
        };
        let along = sigma * sigma;
        // R·diag(along, across)·Rᵀ with the heading unit (sh, ch) and its normal (ch, −sh).
        e.phase_velocity_covariance = Some([
            along * sh * sh + across * ch * ch,
            (along - across) * sh * ch,
            (along - across) * sh * ch,
            along * ch * ch + across * sh * sh,
        ]);
    }

    /// Fits the Doppler ego-velocity to the last DSP output and collects its static reflectors; the
    /// reason when there is no fit.
    fn fit_doppler(&mut self, meta: &FrameMeta, e: &mut SpeedEstimate) -> Result<(), Reason> {
        let recent =
            self.doppler_prior.recent(meta.index, meta.timestamp_s, self.options.prior_max_age_s);
        let prior = recent.map(|(v, s, dt)| VelocityPrior {
            velocity_mps: v,
            tolerance_mps: self.options.max_acceleration_mps2 * dt + 3.0 * s,
        });
        if let Err(why) = self.doppler.estimate_with_prior(self.out.points(), prior, &mut self.ego)
        {
            let reason = doppler_reason(why);
            e.doppler_reason = Some(reason);
            e.dynamic_points =
                self.doppler.labels().iter().filter(|l| **l == PointClass::Moving).count();
            return Err(reason);
        }
        self.widen_for_unknown_elevations();
        let sigma = self.ego.sigma_mps();
        if let Some((v, s, dt)) = recent {
            let jump = (self.ego.velocity_mps[0] - v[0]).hypot(self.ego.velocity_mps[1] - v[1]);
            if jump > self.options.max_acceleration_mps2 * dt + 3.0 * s.hypot(sigma) {
                self.doppler_prior.refuse();
                e.doppler_reason = Some(Reason::ImplausibleJump);
                return Err(Reason::ImplausibleJump);
            }
        }
        self.doppler_prior.accept(meta.index, meta.timestamp_s, self.ego.velocity_mps, sigma);
        e.static_points = self.ego.inliers.len();
        e.dynamic_points = self.ego.outliers.len();
        if !self.ego.zero_velocity {
            self.last_heading_rad = self.ego.heading_rad;
        }
        e.heading_rad = Some(self.last_heading_rad);
        e.velocity_mps = Some(self.ego.velocity_mps);
        e.velocity_covariance = Some(self.ego.covariance);
        if self.options.estimators != Estimators::Phase {
            e.doppler_speed_mps = Some(self.ego.speed_mps);
            e.doppler_sigma_mps = Some(sigma);
        } else {
            e.doppler_reason = None;
        }
        // The phase estimator wants each reflector where it was at the frame start; the points are
        // where it was at the chirp train's centre, and a static reflector's position relative to the
        // radar moves by −v·t.
        let points = self.out.points();
        let [vx, vy] = self.ego.velocity_mps;
        let t = self.points_time_s;
        self.reflectors.extend(self.ego.inliers.iter().map(|&i| {
            let p = &points[i];
            StaticReflector::from_position([p.x_m() + vx * t, p.y_m() + vy * t, p.z_m()])
        }));
        Ok(())
    }

    /// On an array that cannot measure elevation, every static point's radial speed reads low: at
    /// elevation `e` and azimuth `θ` the fit's line of sight, from the measured `cos e·sin θ`, makes it
    /// `1 − e²/(2·cos²θ)` of the truth. With `e` anywhere within `±e_max(r)`,
    /// `e_max = min(atan(h/r), 20°)` (`h` the phase options' `unknown_elevation_height_m`, the
    /// antennas' ±20° beam), that is `e_max²/(6·cos²θ)` on average; its mean over the inliers, times
    /// the speed, is added along the heading to the covariance the estimate reports (not to the fit's
    /// own, which the phase is tested against: the phase carries the same bias). The residuals do not
    /// show it: the bias is common to the points.
    fn widen_for_unknown_elevations(&mut self) {
        let h = self.options.phase.unknown_elevation_height_m;
        let speed = self.ego.speed_mps;
        if !self.phase.elevation_unknown()
            || self.ego.zero_velocity
            || self.ego.inliers.is_empty()
            || h.is_nan()
            || h <= 0.0
            || speed.is_nan()
            || speed <= 0.0
        {
            return;
        }
        let points = self.out.points();
        let mean = self
            .ego
            .inliers
            .iter()
            .map(|&i| {
                let p = &points[i];
                let e = crate::phase::unknown_elevation_max_rad(h, p.range_m);
                let c = p.azimuth_rad.cos().max(0.5);
                e * e / (6.0 * c * c)
            })
            .sum::<f64>()
            / self.ego.inliers.len() as f64;
        let bias = speed * mean;
        let [vx, vy] = self.ego.velocity_mps;
        let (ux, uy) = (vx / speed, vy / speed);
        let b2 = bias * bias;
        let c = &mut self.ego.covariance;
        c[0] += b2 * ux * ux;
        c[1] += b2 * ux * uy;
        c[2] += b2 * ux * uy;
        c[3] += b2 * uy * uy;
    }

    /// The last frame's estimated IQ image ratio `|ν/μ*|` per RX (see [`MIN_IMAGE_RATIO`](crate::MIN_IMAGE_RATIO): frames
    /// above it are corrected before the DSP).
    pub fn iq_image_ratios(&self) -> impl Iterator<Item = f64> + '_ {
        self.iq.ratios().iter().map(|w| w.norm())
    }

    /// The last frame's point cloud.
    pub fn points(&self) -> &[Point] {
        self.out.points()
    }

    /// The class of each point of the last frame (gated out, static, moving).
    pub fn labels(&self) -> &[PointClass] {
        self.doppler.labels()
    }

    /// The last frame's range profile (see [`DspOutput::range_profile`]).
    pub fn range_profile(&self) -> &[f32] {
        self.out.range_profile()
    }

    /// Width of one range bin, m.
    pub fn range_bin_m(&self) -> f64 {
        self.out.range_bin_m()
    }

    /// Runs the pipeline over every frame of `source`, calling `each` with every estimate, until the
    /// source ends.
    ///
    /// # Errors
    ///
    /// The first error of the source other than the end of the stream, or the first error of `each`.
    pub fn run<S, E>(&mut self, source: &mut S, mut each: E) -> Result<u64, radar_hal::Error>
    where
        S: FrameSource + ?Sized,
        E: FnMut(&SpeedEstimate) -> Result<(), radar_hal::Error>,
    {
        let mut frame = AdcFrame::new(source.layout());
        let mut frames = 0;
        loop {
            match source.read_frame(&mut frame) {
                Ok(meta) => {
                    let estimate = self.process(&frame, &meta);
                    each(&estimate)?;
                    frames += 1;
                }
                Err(e) if e.kind() == radar_hal::ErrorKind::EndOfStream => return Ok(frames),
                Err(e) => return Err(e),
            }
        }
    }
}

/// The estimate of the frame `meta` describes before any stage has filled it.
fn blank_estimate(meta: &FrameMeta) -> SpeedEstimate {
    SpeedEstimate {
        frame: meta.index,
        timestamp_s: meta.timestamp_s,
        complete: meta.is_complete(),
        ..SpeedEstimate::default()
    }
}

/// The mean of the virtual antennas' phase centres (x, y), m.
fn array_centre_m(config: &RadarConfig) -> [f64; 2] {
    let centres = crate::phase::antenna_phase_centres_m(config);
    let n = centres.len().max(1) as f64;
    let sum = centres.iter().fold([0.0, 0.0], |s, c| [s[0] + c[0], s[1] + c[1]]);
    [sum[0] / n, sum[1] / n]
}

/// The heading σ of a velocity `v` with covariance `c` (row-major 2×2): its cross-track σ over its
/// speed, rad.
fn heading_sigma_rad(v: [f64; 2], c: &[f64; 4]) -> Option<f64> {
    let speed = v[0].hypot(v[1]);
    if speed.is_nan() || speed <= 0.0 {
        return None;
    }
    let (ux, uy) = (v[1] / speed, -v[0] / speed);
    let var = ux * ux * c[0] + ux * uy * (c[1] + c[2]) + uy * uy * c[3];
    (var > 0.0).then(|| var.sqrt() / speed)
}

fn doppler_reason(why: NoEstimate) -> Reason {
    match why {
        NoEstimate::TooFewPoints { gated: 0, .. } => Reason::NoDetections,
        NoEstimate::TooFewPoints { .. } => Reason::TooFewPoints,
        NoEstimate::IllConditioned { .. } => Reason::IllConditioned,
        NoEstimate::TooFewInliers { .. } => Reason::TooFewStatic,
        NoEstimate::SigmaTooLarge { .. } => Reason::SigmaTooLarge,
        NoEstimate::RivalConsensus { .. } => Reason::RivalConsensus,
        NoEstimate::BeyondUnambiguous { .. } => Reason::BeyondUnambiguous,
    }
}

fn phase_reason(why: &PhaseNoEstimate) -> Reason {
    match why {
        PhaseNoEstimate::LayoutMismatch { .. } | PhaseNoEstimate::RangeFftLength { .. } => {
            Reason::LayoutMismatch
        }
        PhaseNoEstimate::FrameIncomplete { .. } => Reason::FrameIncomplete,
        PhaseNoEstimate::InvalidHeading { .. } | PhaseNoEstimate::InvalidReflector { .. } => {
            Reason::InvalidInput
        }
        PhaseNoEstimate::NoStaticReflector => Reason::NoStaticReflector,
        PhaseNoEstimate::NoUsableReflector { .. } => Reason::NoUsableReflector,
        PhaseNoEstimate::BeyondUnambiguous { .. } => Reason::BeyondUnambiguous,
    }
}
