//! A simulated IWR1843 (feature `sim`): physically correct dechirped beat signals for scenes of point
//! reflectors seen from a moving platform.
//!
//! For every chirp, RX channel and reflector the simulator computes the exact two-way path from the TX
//! antenna of that chirp slot to the reflector and back to the RX antenna (near-field, no far-field
//! approximation), at the time the chirp is transmitted, with the platform and the reflector moved to
//! that instant. The dechirped signal of an FMCW ramp `f(t) = f₀ + S·t` delayed by τ is
//! `exp(j·2π·(f₀·τ + S·τ·t − S·τ²/2))`, sampled at `t = t_adc + n/f_s` from the ramp start; the motion
//! during one chirp enters through τ's rate of change. So range, angle, Doppler, range migration inside a
//! frame and range–Doppler coupling all come out of the same equation, and nothing here knows how an
//! estimator works.
//!
//! Also modelled: the antenna field of view (a cosine pattern, nothing behind the antenna plane), the
//! amplitude falling as 1/r² (radar equation, in ADC counts), the IF filter's cut-off at 90 % of the
//! maximum range, TX→RX leakage at 4 cm, complex Gaussian receiver noise and int16 quantisation with
//! saturation. The phase sign is the TI convention: a receding reflector's phase increases.
//!
//! ```
//! use radar_hal::{AdcFrame, FrameSource, RadarConfig, sim::{Scene, SimRadar}};
//!
//! let mut sim = SimRadar::new(RadarConfig::radartrack(), Scene::builtin("crawl").unwrap(), 7)?
//!     .with_frame_limit(1);
//! let mut frame = AdcFrame::new(sim.layout());
//! let meta = sim.read_frame(&mut frame)?;
//! assert!(meta.is_complete());
//! println!("truth: {:.4} m/s", sim.truth(meta.index).speed_mps);
//! # Ok::<(), radar_hal::Error>(())
//! ```

mod faulty;
mod rng;
mod scene;

use num_complex::Complex;

use self::rng::Rng;
pub use self::{
    faulty::{FaultCounts, FaultPlan, Faulty},
    scene::{BUILTIN_SCENES, DEFAULT_NOISE_STD_COUNTS, Knot, Scene, SimTarget, Trajectory},
};
use crate::{
    AdcFrame, Error, FrameLayout, FrameMeta, FrameSource, RadarConfig, RadarControl,
    SPEED_OF_LIGHT_MPS,
    antenna::{ELEMENT_SPACING_M, rx_position_d, tx_position_d},
};

/// Amplitude in ADC counts of a 0 dBsm reflector at 1 m on boresight.
pub const REFERENCE_AMPLITUDE_COUNTS: f64 = 2500.0;
/// Range of the TX→RX leakage path, m.
pub const LEAKAGE_RANGE_M: f64 = 0.04;
/// Amplitude of the TX→RX leakage, ADC counts.
pub const LEAKAGE_AMPLITUDE_COUNTS: f64 = 1200.0;
/// Fraction of the maximum range passed by the IF filter.
pub const IF_PASSBAND_FRACTION: f64 = 0.9;

/// Ground truth for one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Truth {
    /// Frame index.
    pub frame: u64,
    /// Frame start, s since the first frame.
    pub timestamp_s: f64,
    /// Platform speed at the middle of the frame's chirp train, m/s.
    pub speed_mps: f64,
    /// Heading from boresight at the middle of the chirp train, rad (positive to the right).
    pub heading_rad: f64,
    /// Platform velocity in the radar frame (x right, y forward) at the middle of the chirp train, m/s.
    pub velocity_mps: [f64; 2],
    /// Platform position in the world frame at the frame start (first chirp's ramp start), m.
    pub position_m: [f64; 3],
}

/// The simulated radar; implements [`FrameSource`] and [`RadarControl`].
#[derive(Debug, Clone)]
pub struct SimRadar {
    config: RadarConfig,
    scene: Scene,
    rng: Rng,
    next_frame: u64,
    frame_limit: Option<u64>,
    running: bool,
    /// Threads that share the synthesis of one frame.
    threads: usize,
    /// The frame's noise, drawn before the paths are summed.
    noise: Vec<f64>,
}

impl SimRadar {
    /// A simulated radar running `config` over `scene`, its noise drawn from `seed`.
    ///
    /// # Errors
    ///
    /// When `config` fails [`RadarConfig::check`] or uses a TX or RX the IWR1843 does not have.
    pub fn new(config: RadarConfig, scene: Scene, seed: u64) -> Result<Self, Error> {
        check_antennas(&config)?;
        config.check()?;
        let threads = std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get);
        Ok(Self {
            config,
            scene,
            rng: Rng::new(seed),
            next_frame: 0,
            frame_limit: None,
            running: true,
            threads,
            noise: Vec::new(),
        })
    }

    /// Ends the stream (with [`ErrorKind::EndOfStream`](crate::ErrorKind::EndOfStream)) after `frames` frames.
    #[must_use]
    pub fn with_frame_limit(mut self, frames: u64) -> Self {
        self.frame_limit = Some(frames);
        self
    }

    /// Shares the synthesis of each frame among `threads` threads (at least 1; by default as many as the
    /// machine has cores). The frames are the same whatever the number.
    #[must_use]
    pub fn with_threads(mut self, threads: usize) -> Self {
        self.threads = threads.max(1);
        self
    }

    /// The configuration in use.
    pub fn config(&self) -> &RadarConfig {
        &self.config
    }

    /// The scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Ground truth for frame `frame`.
    pub fn truth(&self, frame: u64) -> Truth {
        let start = self.frame_start_s(frame);
        let mid = start + self.config.idle_time_s + 0.5 * self.config.active_frame_time_s();
        let (speed_mps, heading_rad) = self.scene.trajectory.state_at(mid);
        let v = self.scene.trajectory.velocity_at(mid);
        Truth {
            frame,
            timestamp_s: start,
            speed_mps,
            heading_rad,
            velocity_mps: [v[0], v[1]],
            position_m: self.scene.trajectory.position_at(start + self.config.idle_time_s),
        }
    }

    /// Synthesises frame `frame` into `out` without advancing the stream.
    ///
    /// # Panics
    ///
    /// If `out`'s layout is not this configuration's.
    pub fn synthesize(&mut self, frame: u64, out: &mut AdcFrame) {
        let layout = self.config.layout();
        assert_eq!(out.layout(), layout, "frame buffer does not match the simulated configuration");
        // The noise is drawn first, in sample order from the one generator, so the frame does not depend on
        // how many threads share the paths below.
        let sigma = self.scene.noise_std_counts;
        self.noise.clear();
        self.noise.extend((0..2 * layout.sample_count()).map(|_| sigma * self.rng.normal()));
        let loop_samples = layout.slots * layout.rx * layout.samples;
        let threads = self.threads.clamp(1, layout.loops.max(1));
        let loops_per_thread = layout.loops.div_ceil(threads);
        let (this, frame_start) = (&*self, self.frame_start_s(frame));
        let work = out
            .samples_mut()
            .chunks_mut(loops_per_thread * loop_samples)
            .zip(this.noise.chunks(2 * loops_per_thread * loop_samples))
            .enumerate();
        std::thread::scope(|scope| {
            let mut work = work.map(|(i, (samples, noise))| {
                move || this.synthesize_loops(frame_start, i * loops_per_thread, samples, noise)
            });
            // The first share runs on the calling thread.
            let first = work.next();
            for job in work {
                scope.spawn(job);
            }
            if let Some(mut job) = first {
                job();
            }
        });
    }

    /// Synthesises the loops from `first_loop` on into `out` (whole loops, in frame order), adding `noise`
    /// (two values per sample).
    fn synthesize_loops(
        &self,
        frame_start: f64,
        first_loop: usize,
        out: &mut [Complex<i16>],
        noise: &[f64],
    ) {
        let c = &self.config;
        let layout = c.layout();
        let max_range = IF_PASSBAND_FRACTION * c.max_range_m();
        let mut acc = Accumulator::new(c.samples_per_chirp);
        let mut chirps =
            out.chunks_exact_mut(layout.samples).zip(noise.chunks_exact(2 * layout.samples));
        for loop_idx in first_loop..layout.loops {
            for slot in 0..layout.slots {
                let ramp_start = frame_start + c.chirp_start_s(loop_idx, slot) + c.idle_time_s;
                let radar_p = self.scene.trajectory.position_at(ramp_start);
                let radar_v = self.scene.trajectory.velocity_at(ramp_start);
                let tx = antenna_m(tx_position_d(c.tx_of_slot[slot]));
                for &rx_id in &c.rx_channels {
                    let Some((chirp, chirp_noise)) = chirps.next() else { return };
                    let rx = antenna_m(rx_position_d(rx_id));
                    acc.clear();
                    for target in &self.scene.targets {
                        let w = target.position_at(ramp_start);
                        let rel = [w[0] - radar_p[0], w[1] - radar_p[1], w[2] - radar_p[2]];
                        let range = norm(rel);
                        if rel[1] <= 0.0 || range > max_range || range < 1e-3 {
                            continue; // behind the antenna plane, beyond the IF filter, or inside the radar
                        }
                        let u = target.velocity_mps;
                        let rel_v = [u[0] - radar_v[0], u[1] - radar_v[1], u[2] - radar_v[2]];
                        let amplitude = REFERENCE_AMPLITUDE_COUNTS
                            * 10f64.powf(target.rcs_dbsm / 20.0)
                            / (range * range)
                            * pattern(rel, range);
                        add_path(&mut acc, c, amplitude, rel, rel_v, tx, rx);
                    }
                    if self.scene.leakage {
                        let path = [0.0, LEAKAGE_RANGE_M, 0.0];
                        add_path(&mut acc, c, LEAKAGE_AMPLITUDE_COUNTS, path, [0.0; 3], tx, rx);
                    }
                    let values = acc.re.iter().zip(&acc.im).zip(chirp_noise.chunks_exact(2));
                    for (dst, ((&acc_re, &acc_im), n)) in chirp.iter_mut().zip(values) {
                        let re = f64::from(acc_re) + n[0];
                        let im = f64::from(acc_im) + n[1];
                        *dst = Complex::new(quantize(re), quantize(im));
                    }
                }
            }
        }
    }

    fn frame_start_s(&self, frame: u64) -> f64 {
        frame as f64 * self.config.frame_period_s
    }
}

/// Adds the dechirped return of one propagation path to `acc`.
///
/// `rel` and `rel_v` are the reflector's position and velocity relative to the radar at the ramp start;
/// `tx` and `rx` the antenna positions in the radar frame.
fn add_path(
    acc: &mut Accumulator,
    c: &RadarConfig,
    amplitude: f64,
    rel: [f64; 3],
    rel_v: [f64; 3],
    tx: [f64; 3],
    rx: [f64; 3],
) {
    let to_tx = [rel[0] - tx[0], rel[1] - tx[1], rel[2] - tx[2]];
    let to_rx = [rel[0] - rx[0], rel[1] - rx[1], rel[2] - rx[2]];
    let (d_tx, d_rx) = (norm(to_tx), norm(to_rx));
    let tau = (d_tx + d_rx) / SPEED_OF_LIGHT_MPS;
    let tau_rate = (dot(to_tx, rel_v) / d_tx + dot(to_rx, rel_v) / d_rx) / SPEED_OF_LIGHT_MPS;
    let (f0, slope, fs) = (c.start_freq_hz, c.slope_hz_per_s, c.sample_rate_hz);
    // Phase of exp(j2π(f0·τ(t) + S·τ(t)·t − S·τ(t)²/2)) at t = ramp time of a sample, τ(t) = τ + τ̇·t.
    let phase = |t: f64| {
        let tau_t = tau + tau_rate * t;
        std::f64::consts::TAU * (f0 * tau_t + slope * tau_t * t - 0.5 * slope * tau_t * tau_t)
    };
    let t0 = c.adc_start_time_s;
    let n = acc.re.len();
    let t_mid = t0 + 0.5 * (n as f64 - 1.0) / fs;
    // The phase is quadratic in t only through S·τ̇·t² (a few millicycles over a chirp); take the exact
    // phase at the first sample and the exact slope at the window centre, and rotate sample by sample.
    let dphase_dt = std::f64::consts::TAU
        * (f0 * tau_rate + slope * (tau + 2.0 * tau_rate * t_mid)
            - slope * (tau + tau_rate * t_mid) * tau_rate);
    // Eight independent lanes z·stepᵏ in f32 (structure of arrays, so the compiler vectorises); the
    // recurrence advances by step⁸ in f64 and is renormalised, so rounding never accumulates. f32 keeps
    // the sum of all paths to within 0.01 ADC counts, far below the quantisation step.
    let step = Complex::from_polar(1.0, dphase_dt / fs);
    let mut lanes = [Complex::new(1.0, 0.0); LANES];
    for k in 1..LANES {
        lanes[k] = lanes[k - 1] * step;
    }
    let lane_re: [f32; LANES] = lanes.map(|l| l.re as f32);
    let lane_im: [f32; LANES] = lanes.map(|l| l.im as f32);
    let step8 = lanes[LANES - 1] * step;
    let mut z = Complex::from_polar(amplitude, phase(t0));
    let (re_chunks, re_rest) = acc.re.as_chunks_mut::<LANES>();
    let (im_chunks, im_rest) = acc.im.as_chunks_mut::<LANES>();
    for (re, im) in re_chunks.iter_mut().zip(im_chunks.iter_mut()) {
        let (zr, zi) = (z.re as f32, z.im as f32);
        for k in 0..LANES {
            re[k] += zr * lane_re[k] - zi * lane_im[k];
            im[k] += zr * lane_im[k] + zi * lane_re[k];
        }
        z *= step8;
    }
    let (zr, zi) = (z.re as f32, z.im as f32);
    for (k, (re, im)) in re_rest.iter_mut().zip(im_rest).enumerate() {
        *re += zr * lane_re[k] - zi * lane_im[k];
        *im += zr * lane_im[k] + zi * lane_re[k];
    }
}

/// Lanes of the vectorised rotation in [`add_path`].
const LANES: usize = 8;

/// The sum of all paths for one chirp on one RX channel, as separate real and imaginary parts.
#[derive(Debug, Clone)]
struct Accumulator {
    re: Vec<f32>,
    im: Vec<f32>,
}

impl Accumulator {
    fn new(samples: usize) -> Self {
        Self { re: vec![0.0; samples], im: vec![0.0; samples] }
    }

    fn clear(&mut self) {
        self.re.fill(0.0);
        self.im.fill(0.0);
    }
}

/// One-way amplitude pattern of the patch antennas: cos θ in azimuth and in elevation.
fn pattern(rel: [f64; 3], range: f64) -> f64 {
    let horizontal = (rel[0] * rel[0] + rel[1] * rel[1]).sqrt();
    let cos_az = rel[1] / horizontal.max(1e-12);
    let cos_el = horizontal / range;
    (cos_az * cos_el).max(0.0)
}

fn antenna_m((x, z): (f64, f64)) -> [f64; 3] {
    [x * ELEMENT_SPACING_M, 0.0, z * ELEMENT_SPACING_M]
}

fn quantize(x: f64) -> i16 {
    x.round().clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16
}

fn norm(v: [f64; 3]) -> f64 {
    dot(v, v).sqrt()
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn check_antennas(config: &RadarConfig) -> Result<(), Error> {
    if let Some(tx) = config.tx_of_slot.iter().find(|&&tx| tx > 2) {
        return Err(Error::new(
            crate::ErrorKind::InvalidConfig,
            format!("the IWR1843 has TX 0 to 2, not {tx}"),
        ));
    }
    if let Some(rx) = config.rx_channels.iter().find(|&&rx| rx > 3) {
        return Err(Error::new(
            crate::ErrorKind::InvalidConfig,
            format!("the IWR1843 has RX 0 to 3, not {rx}"),
        ));
    }
    Ok(())
}

impl FrameSource for SimRadar {
    fn layout(&self) -> FrameLayout {
        self.config.layout()
    }

    fn read_frame(&mut self, frame: &mut AdcFrame) -> Result<FrameMeta, Error> {
        if self.frame_limit.is_some_and(|limit| self.next_frame >= limit) {
            return Err(Error::end_of_stream());
        }
        if !self.running {
            return Err(Error::new(crate::ErrorKind::Timeout, "the simulated radar is stopped"));
        }
        if frame.layout() != self.config.layout() {
            frame.reshape(self.config.layout());
        }
        let index = self.next_frame;
        self.synthesize(index, frame);
        self.next_frame += 1;
        Ok(FrameMeta { index, timestamp_s: self.frame_start_s(index), zero_filled: Vec::new() })
    }
}

impl RadarControl for SimRadar {
    fn configure(&mut self, config: &RadarConfig) -> Result<FrameLayout, Error> {
        check_antennas(config)?;
        config.check()?;
        self.config = config.clone();
        self.next_frame = 0;
        Ok(config.layout())
    }

    fn start(&mut self) -> Result<(), Error> {
        self.running = true;
        Ok(())
    }

    fn stop(&mut self) -> Result<(), Error> {
        self.running = false;
        Ok(())
    }
}

#[cfg(test)]
mod tests;
