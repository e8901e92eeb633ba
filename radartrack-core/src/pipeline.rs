//! The per-frame pipeline: DSP → Doppler ego-velocity → phase ego-speed, side by side.

use radar_hal::{AdcFrame, FrameMeta, FrameSource, RadarConfig};

use crate::{
    DopplerEgo, DopplerParams, DspError, DspOutput, DspParams, DspPlan, EgoVelocity, NoEstimate,
    PhaseEstimator, PhaseNoEstimate, PhaseOptions, Point, PointClass, SpeedEstimate,
    StaticReflector,
};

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
}

impl Default for PipelineOptions {
    fn default() -> Self {
        Self {
            dsp: DspParams::default(),
            doppler: DopplerParams::default(),
            phase: PhaseOptions::default(),
            estimators: Estimators::Both,
        }
    }
}

/// Turns frames into [`SpeedEstimate`]s. Plans and buffers are made once in [`new`](Self::new);
/// [`process`](Self::process) allocates nothing once the point buffers have grown to a frame's size.
///
/// Incomplete frames (zero-filled byte ranges) are handled per estimator, and the estimate says which
/// (`complete: false`):
/// - the **Doppler** speed is absent with the reason `"frame incomplete"`: a zero-filled chirp smears
///   every Doppler bin of its range bins;
/// - the **phase** speed is estimated from the longest run of loops that arrived whole, on the
///   reflectors followed from earlier frames and the last heading (see [`PhaseEstimator::estimate`]).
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
    last_heading_rad: f64,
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
        Ok(Self {
            doppler: DopplerEgo::new(options.doppler),
            phase: PhaseEstimator::with_options(config, options.phase.clone()),
            options,
            dsp,
            out,
            ego: EgoVelocity::default(),
            reflectors: Vec::new(),
            last_heading_rad: 0.0,
        })
    }

    /// Estimates both speeds for one frame.
    pub fn process(&mut self, frame: &AdcFrame, meta: &FrameMeta) -> SpeedEstimate {
        let mut e = SpeedEstimate {
            frame: meta.index,
            timestamp_s: meta.timestamp_s,
            complete: meta.is_complete(),
            ..SpeedEstimate::default()
        };
        if frame.layout() != self.dsp.layout() {
            e.phase_absent = Some("frame layout does not match the configuration");
            e.doppler_absent = e.phase_absent;
            return e;
        }
        self.dsp.process(frame, &mut self.out);
        self.reflectors.clear();
        if meta.is_complete() {
            self.fit_doppler(&mut e);
        } else {
            e.doppler_absent = Some("frame incomplete");
        }
        if self.options.estimators == Estimators::Doppler {
            return e;
        }
        let cube = self.out.range_cube();
        match self.phase.estimate_range_fft(
            cube.as_slice(),
            meta,
            &self.reflectors,
            self.last_heading_rad,
        ) {
            Ok(p) => {
                e.phase_speed_mps = Some(p.speed_mps.abs());
                e.phase_sigma_mps = Some(p.sigma_mps);
                e.stationary = p.stationary;
                e.reflectors_used = p.reflectors_used;
            }
            Err(why) => e.phase_absent = Some(phase_reason(&why)),
        }
        e
    }

    /// Fits the Doppler ego-velocity to the last DSP output and collects its static reflectors.
    fn fit_doppler(&mut self, e: &mut SpeedEstimate) {
        match self.doppler.estimate_into(self.out.points(), &mut self.ego) {
            Ok(()) => {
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
                    e.doppler_sigma_mps = Some(self.ego.sigma_mps());
                }
                let points = self.out.points();
                self.reflectors.extend(
                    self.ego
                        .inliers
                        .iter()
                        .map(|&i| StaticReflector::new(points[i].range_m, points[i].azimuth_rad)),
                );
            }
            Err(why) => e.doppler_absent = Some(doppler_reason(why)),
        }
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

fn doppler_reason(why: NoEstimate) -> &'static str {
    match why {
        NoEstimate::TooFewPoints { .. } => "too few points",
        NoEstimate::IllConditioned { .. } => "static points ill-conditioned",
        NoEstimate::TooFewInliers { .. } => "too few static points",
        NoEstimate::SigmaTooLarge { .. } => "sigma too large",
    }
}

fn phase_reason(why: &PhaseNoEstimate) -> &'static str {
    match why {
        PhaseNoEstimate::LayoutMismatch { .. } | PhaseNoEstimate::RangeFftLength { .. } => {
            "frame layout does not match the configuration"
        }
        PhaseNoEstimate::FrameIncomplete { .. } => "frame incomplete",
        PhaseNoEstimate::InvalidHeading { .. } => "no heading",
        PhaseNoEstimate::InvalidReflector { .. } => "invalid static reflector",
        PhaseNoEstimate::NoStaticReflector => "no static reflector",
        PhaseNoEstimate::NoUsableReflector { .. } => "no usable static reflector",
        PhaseNoEstimate::BeyondUnambiguous { .. } => "speed beyond the unambiguous limit",
    }
}
