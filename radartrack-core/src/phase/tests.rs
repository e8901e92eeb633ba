//! Tests of the phase estimator against beat signals generated here, independently of the simulator:
//! point reflectors, a platform at constant velocity, the textbook dechirped FMCW sample
//! `exp(j·4π·r(t)·f(t_n)/c)` with `r` half the path from each chirp's TX to the reflector and back
//! to each RX (the IWR1843BOOST's antenna positions), Gaussian noise and int16 quantisation.

use radar_hal::SPEED_OF_LIGHT_MPS;

use super::*;

/// The seed of every pseudo-random draw in this file.
const SEED: u64 = 0x9_4a5e;

/// Deterministic Gaussian noise (xorshift + Box–Muller).
struct Noise(u64);

impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// A scene for the synthetic generator: static reflectors (position at t = 0, amplitude in counts).
struct Synthetic {
    config: RadarConfig,
    reflectors: Vec<([f64; 3], f64)>,
    speed_mps: f64,
    heading_rad: f64,
    noise_counts: f64,
    noise: Noise,
}

impl Synthetic {
    fn new(speed_mps: f64, heading_rad: f64) -> Self {
        let deg = f64::to_radians;
        // Well separated in range (≥ 5 bins), spread in azimuth, some above or below the plane.
        let polar = [
            (1.3, deg(-25.0), 0.1, 300.0),
            (1.9, deg(10.0), 0.0, 250.0),
            (2.4, deg(35.0), -0.2, 200.0),
            (3.1, deg(-5.0), 0.0, 300.0),
            (3.7, deg(-40.0), 0.1, 150.0),
            (4.4, deg(20.0), 0.0, 200.0),
            (5.2, deg(0.0), 0.3, 250.0),
            (6.0, deg(-15.0), 0.0, 150.0),
        ];
        let reflectors = polar
            .iter()
            .map(|&(r, az, z, a)| {
                let h = f64::sqrt(r * r - z * z);
                ([h * f64::sin(az), h * f64::cos(az), z], a)
            })
            .collect();
        Self {
            config: RadarConfig::radartrack(),
            reflectors,
            speed_mps,
            heading_rad,
            noise_counts: 6.0,
            noise: Noise(SEED),
        }
    }

    fn velocity(&self) -> [f64; 3] {
        [self.speed_mps * self.heading_rad.sin(), self.speed_mps * self.heading_rad.cos(), 0.0]
    }

    /// Reflectors relative to the radar at the start of frame `index`.
    fn truth_reflectors(&self, index: u64) -> Vec<StaticReflector> {
        let t = index as f64 * self.config.frame_period_s;
        let v = self.velocity();
        self.reflectors
            .iter()
            .map(|(p, _)| {
                StaticReflector::from_position([p[0] - v[0] * t, p[1] - v[1] * t, p[2] - v[2] * t])
            })
            .collect()
    }

    fn frame(&mut self, index: u64) -> (AdcFrame, FrameMeta) {
        let c = self.config.clone();
        let layout = c.layout();
        let mut frame = AdcFrame::new(layout);
        let v = self.velocity();
        let frame_start = index as f64 * c.frame_period_s;
        let mut acc = vec![Complex::new(0.0f64, 0.0); layout.samples];
        let d = antenna::ELEMENT_SPACING_M;
        let at = |(x, z): (f64, f64)| [x * d, 0.0, z * d];
        for loop_idx in 0..layout.loops {
            for slot in 0..layout.slots {
                let t = frame_start + c.chirp_start_s(loop_idx, slot);
                let tx_m = at(antenna::tx_position_d(c.tx_of_slot[slot]));
                for rx in 0..layout.rx {
                    let rx_m = at(antenna::rx_position_d(c.rx_channels[rx]));
                    acc.fill(Complex::new(0.0, 0.0));
                    for &(p, amplitude) in &self.reflectors {
                        let rel = [p[0] - v[0] * t, p[1] - v[1] * t, p[2] - v[2] * t];
                        // Half the two-way path TX → reflector → RX.
                        let leg = |a: [f64; 3]| norm([rel[0] - a[0], rel[1] - a[1], rel[2] - a[2]]);
                        let r = 0.5 * (leg(tx_m) + leg(rx_m));
                        // exp(j·4π·r·(f0 + S·(t_adc + n/fs))/c), by recurrence over n.
                        let k = 4.0 * PI * r / SPEED_OF_LIGHT_MPS;
                        let phase0 = k * (c.start_freq_hz + c.slope_hz_per_s * c.adc_start_time_s);
                        let step =
                            Complex::from_polar(1.0, k * c.slope_hz_per_s / c.sample_rate_hz);
                        let mut z = Complex::from_polar(amplitude, phase0);
                        for a in &mut acc {
                            *a += z;
                            z *= step;
                        }
                    }
                    for (dst, a) in frame.chirp_mut(loop_idx, slot, rx).iter_mut().zip(&acc) {
                        let re = a.re + self.noise_counts * self.noise.normal();
                        let im = a.im + self.noise_counts * self.noise.normal();
                        *dst = Complex::new(re.round() as i16, im.round() as i16);
                    }
                }
            }
        }
        (frame, FrameMeta { index, timestamp_s: frame_start, zero_filled: Vec::new() })
    }
}

fn run(speed_mps: f64, heading_rad: f64, method: PhaseMethod) -> PhaseSpeed {
    let mut synth = Synthetic::new(speed_mps, heading_rad);
    let options = PhaseOptions { method, ..PhaseOptions::default() };
    let mut estimator = PhaseEstimator::with_options(&synth.config, options);
    let (frame, meta) = synth.frame(0);
    estimator.estimate(&frame, &meta, &synth.truth_reflectors(0), heading_rad).unwrap()
}

#[test]
fn slope_recovers_walking_speed_on_synthetic_beats() {
    let got = run(0.5, 0.0, PhaseMethod::Slope);
    assert!((got.speed_mps - 0.5).abs() < 0.002, "{got:?}");
    assert!(!got.stationary);
    assert!(got.reflectors_used >= 6, "{got:?}");
    assert_eq!(got.antennas_used, 12);
    assert_eq!(got.loops_used, 182);
}

#[test]
fn slope_recovers_fast_oblique_motion() {
    let got = run(1.5, 20f64.to_radians(), PhaseMethod::Slope);
    assert!((got.speed_mps - 1.5).abs() < 0.003, "{got:?}");
}

#[test]
fn heading_error_is_absorbed_by_the_velocity_fit() {
    let truth_heading = 10f64.to_radians();
    let wrong_heading = truth_heading + 4f64.to_radians();
    let mut synth = Synthetic::new(1.2, truth_heading);
    let (frame, meta) = synth.frame(0);
    let reflectors = synth.truth_reflectors(0);
    let mut refining = PhaseEstimator::new(&synth.config);
    let got = refining.estimate(&frame, &meta, &reflectors, wrong_heading).unwrap();
    assert!(got.heading_refined, "{got:?}");
    assert!((got.heading_rad - truth_heading).abs() < 0.2f64.to_radians(), "{got:?}");
    assert!((got.speed_mps - 1.2).abs() < 0.003, "{got:?}");
    // Without the fit the 4° heading error shows in the speed.
    let options = PhaseOptions { refine_heading: false, ..PhaseOptions::default() };
    let fixed = PhaseEstimator::with_options(&synth.config, options)
        .estimate(&frame, &meta, &reflectors, wrong_heading)
        .unwrap();
    assert!(!fixed.heading_refined);
    assert!(
        (fixed.speed_mps - 1.2).abs() > 2.0 * (got.speed_mps - 1.2).abs(),
        "{fixed:?} vs {got:?}"
    );
}

#[test]
fn quartic_recovers_walking_speed_on_synthetic_beats() {
    let got = run(0.5, 0.0, PhaseMethod::Quartic);
    assert_eq!(got.method, PhaseMethod::Quartic);
    assert!((got.speed_mps - 0.5).abs() < 0.002, "{got:?}");
}

#[test]
fn resolves_sub_doppler_creep() {
    // 5 mm/s is a tenth of a Doppler bin (0.048 m/s).
    let got = run(0.005, 0.0, PhaseMethod::Slope);
    assert!((got.speed_mps - 0.005).abs() < 0.00025, "{got:?}");
    assert!(!got.stationary);
}

#[test]
fn slope_beats_quartic_at_sub_doppler_speed() {
    let slope = run(0.005, 0.0, PhaseMethod::Slope);
    let quartic = run(0.005, 0.0, PhaseMethod::Quartic);
    let (es, eq) = ((slope.speed_mps - 0.005).abs(), (quartic.speed_mps - 0.005).abs());
    assert!(slope.sigma_mps < quartic.sigma_mps, "slope {slope:?} quartic {quartic:?}");
    assert!(es <= eq.max(1e-4), "slope error {es}, quartic error {eq}");
}

#[test]
fn stationary_platform_reads_exactly_zero() {
    for method in [PhaseMethod::Slope, PhaseMethod::Quartic] {
        let got = run(0.0, 0.0, method);
        assert!(got.stationary, "{got:?}");
        assert_eq!(got.speed_mps.to_bits(), 0f64.to_bits(), "{got:?}");
    }
}

#[test]
fn follows_reflectors_through_frames_without_new_reports() {
    let mut synth = Synthetic::new(1.0, 0.0);
    let mut estimator = PhaseEstimator::new(&synth.config);
    let (frame, meta) = synth.frame(0);
    estimator.estimate(&frame, &meta, &synth.truth_reflectors(0), 0.0).unwrap();
    // Two frames later the reflectors have moved 0.2 m (4.7 bins) closer; none is reported.
    for index in 1..=2 {
        let (frame, meta) = synth.frame(index);
        let got = estimator.estimate(&frame, &meta, &[], 0.0).unwrap();
        assert!((got.speed_mps - 1.0).abs() < 0.003, "frame {index}: {got:?}");
        assert!(got.reflectors_used >= 6, "frame {index}: {got:?}");
    }
}

#[test]
fn speed_at_the_unambiguous_limit_is_refused() {
    let mut synth = Synthetic::new(0.0, 0.0);
    let limit = synth.config.max_radial_velocity_mps();
    synth.speed_mps = 0.9 * limit;
    // Reflectors straight ahead so the radial speed is the platform speed.
    synth.reflectors = vec![([0.0, 2.0, 0.0], 300.0), ([0.05, 3.5, 0.0], 300.0)];
    let mut estimator = PhaseEstimator::new(&synth.config);
    let (frame, meta) = synth.frame(0);
    let err = estimator.estimate(&frame, &meta, &synth.truth_reflectors(0), 0.0).unwrap_err();
    assert_eq!(err, PhaseNoEstimate::BeyondUnambiguous { limit_mps: limit });
}

#[test]
fn no_reflector_is_reported_as_such() {
    let mut synth = Synthetic::new(0.3, 0.0);
    let mut estimator = PhaseEstimator::new(&synth.config);
    let (frame, meta) = synth.frame(0);
    assert_eq!(
        estimator.estimate(&frame, &meta, &[], 0.0),
        Err(PhaseNoEstimate::NoStaticReflector)
    );
}

#[test]
fn reflector_without_a_peak_is_not_usable() {
    let mut synth = Synthetic::new(0.3, 0.0);
    let mut estimator = PhaseEstimator::new(&synth.config);
    let (frame, meta) = synth.frame(0);
    // Nothing reflects at 8 m in this scene.
    let err =
        estimator.estimate(&frame, &meta, &[StaticReflector::new(8.0, 0.0)], 0.0).unwrap_err();
    assert_eq!(err, PhaseNoEstimate::NoUsableReflector { reflectors: 1 });
}

#[test]
fn incomplete_frame_uses_its_longest_complete_run_of_loops() {
    let mut synth = Synthetic::new(0.3, 0.0);
    let mut estimator = PhaseEstimator::new(&synth.config);
    let (frame, mut meta) = synth.frame(0);
    let loop_bytes = synth.config.frame_bytes() / synth.config.loops_per_frame;
    // Loops 40 and 41 lost: the longest complete run is loops 42..182 (140 loops).
    meta.zero_filled =
        vec![40 * loop_bytes + 100..40 * loop_bytes + 1556, 41 * loop_bytes..41 * loop_bytes + 8];
    let got = estimator.estimate(&frame, &meta, &synth.truth_reflectors(0), 0.0).unwrap();
    assert_eq!(got.loops_used, 140);
    assert!((got.speed_mps - 0.3).abs() < 0.002, "{got:?}");
}

#[test]
fn frame_missing_its_middle_is_refused() {
    let mut synth = Synthetic::new(0.3, 0.0);
    let mut estimator = PhaseEstimator::new(&synth.config);
    let (frame, mut meta) = synth.frame(0);
    let loop_bytes = synth.config.frame_bytes() / synth.config.loops_per_frame;
    meta.zero_filled =
        vec![60 * loop_bytes..100 * loop_bytes, 120 * loop_bytes..120 * loop_bytes + 1456];
    let err = estimator.estimate(&frame, &meta, &synth.truth_reflectors(0), 0.0).unwrap_err();
    let lost = 40 * loop_bytes + 1456;
    assert_eq!(err, PhaseNoEstimate::FrameIncomplete { zero_filled_bytes: lost });
    assert!(err.to_string().contains(&format!("{lost} bytes")), "{err}");
}

#[test]
fn wrong_layout_and_bad_inputs_are_refused() {
    let config = RadarConfig::radartrack();
    let mut estimator = PhaseEstimator::new(&config);
    let small = FrameLayout { loops: 4, ..config.layout() };
    let frame = AdcFrame::new(small);
    let meta = FrameMeta::default();
    let err = estimator.estimate(&frame, &meta, &[], 0.0).unwrap_err();
    assert!(matches!(err, PhaseNoEstimate::LayoutMismatch { .. }), "{err}");
    let frame = AdcFrame::new(config.layout());
    let err = estimator.estimate(&frame, &meta, &[], f64::NAN).unwrap_err();
    assert!(matches!(err, PhaseNoEstimate::InvalidHeading { .. }), "{err}");
    let err =
        estimator.estimate(&frame, &meta, &[StaticReflector::new(-1.0, 0.0)], 0.0).unwrap_err();
    assert!(matches!(err, PhaseNoEstimate::InvalidReflector { index: 0, .. }), "{err}");
}

#[test]
fn buffers_are_not_reallocated_across_frames() {
    let mut synth = Synthetic::new(0.8, 0.1);
    let mut estimator = PhaseEstimator::new(&synth.config);
    let before = estimator.buffer_fingerprint();
    for index in 0..3 {
        let (frame, meta) = synth.frame(index);
        estimator.estimate(&frame, &meta, &synth.truth_reflectors(index), 0.1).unwrap();
        assert_eq!(estimator.buffer_fingerprint(), before, "frame {index}");
    }
}

#[test]
fn reflector_round_trips_through_position() {
    let r = StaticReflector { range_m: 3.0, azimuth_rad: -0.4, elevation_rad: 0.1 };
    let back = StaticReflector::from_position(r.position_m());
    assert!((back.range_m - 3.0).abs() < 1e-12);
    assert!((back.azimuth_rad + 0.4).abs() < 1e-12);
    assert!((back.elevation_rad - 0.1).abs() < 1e-12);
}

/// The same estimate from a range-FFT cube computed outside (here: a plain symmetric-Hann FFT).
#[test]
fn range_fft_input_matches_adc_input() {
    let mut synth = Synthetic::new(0.7, 0.15);
    let (frame, meta) = synth.frame(0);
    let reflectors = synth.truth_reflectors(0);
    let layout = synth.config.layout();
    let n = layout.samples;
    let fft = rustfft::FftPlanner::<f32>::new().plan_fft_forward(n);
    let cube: Vec<Complex<f32>> = frame
        .samples()
        .chunks_exact(n)
        .flat_map(|chirp| {
            let mut buf: Vec<Complex<f32>> = chirp
                .iter()
                .enumerate()
                .map(|(i, x)| {
                    let w = (0.5 - 0.5 * (std::f64::consts::TAU * i as f64 / (n - 1) as f64).cos())
                        as f32;
                    Complex::new(f32::from(x.re) * w, f32::from(x.im) * w)
                })
                .collect();
            fft.process(&mut buf);
            buf
        })
        .collect();
    let from_adc =
        PhaseEstimator::new(&synth.config).estimate(&frame, &meta, &reflectors, 0.15).unwrap();
    let mut estimator = PhaseEstimator::new(&synth.config);
    let from_cube = estimator.estimate_range_fft(&cube, &meta, &reflectors, 0.15).unwrap();
    assert!(
        (from_adc.speed_mps - from_cube.speed_mps).abs() < 1e-6,
        "{from_adc:?} vs {from_cube:?}"
    );
    assert!((from_cube.speed_mps - 0.7).abs() < 0.002, "{from_cube:?}");
    let err = estimator.estimate_range_fft(&cube[1..], &meta, &reflectors, 0.15).unwrap_err();
    assert!(matches!(err, PhaseNoEstimate::RangeFftLength { .. }), "{err}");
}

/// Reflectors far off the heading turn an angle error δθ into a speed error `tan(θ − α)·δθ`; when
/// enough reflectors lie within [`PhaseOptions::preferred_off_heading_rad`] the far ones are left
/// out. Here the six far ones (46°–58° off) are reported 0.4° further out than they are (0.6–1.1 % of the speed each, inside the modal bin).
#[test]
fn reflectors_near_the_heading_are_preferred_over_far_ones_with_angle_errors() {
    let deg = f64::to_radians;
    let mut synth = Synthetic::new(3.0, 0.0);
    let near = [(1.6, -30.0), (2.3, -12.0), (2.9, 5.0), (3.6, 18.0), (4.3, 33.0), (5.1, -22.0)];
    let far = [(1.9, 46.0), (2.6, -50.0), (3.3, 53.0), (4.0, -55.0), (4.7, 58.0), (5.5, -48.0)];
    synth.reflectors = near
        .iter()
        .chain(&far)
        .map(|&(r, a): &(f64, f64)| ([r * deg(a).sin(), r * deg(a).cos(), 0.0], 250.0))
        .collect();
    let (frame, meta) = synth.frame(0);
    let reported: Vec<StaticReflector> = near
        .iter()
        .map(|&(r, a)| StaticReflector::new(r, deg(a)))
        .chain(
            far.iter()
                .map(|&(r, a): &(f64, f64)| StaticReflector::new(r, deg(a + 0.4 * a.signum()))),
        )
        .collect();
    let preferring =
        PhaseEstimator::new(&synth.config).estimate(&frame, &meta, &reported, 0.0).unwrap();
    let options = PhaseOptions { min_preferred_reflectors: usize::MAX, ..PhaseOptions::default() };
    let all = PhaseEstimator::with_options(&synth.config, options)
        .estimate(&frame, &meta, &reported, 0.0)
        .unwrap();
    let (e_preferring, e_all) = ((preferring.speed_mps - 3.0).abs(), (all.speed_mps - 3.0).abs());
    assert!(preferring.reflectors_used <= near.len(), "{preferring:?}");
    assert!(e_preferring < 0.003, "{preferring:?}");
    // With the generator's antenna aperture the heading fit and the mode already keep most of the far
    // reflectors' error out (0.44 mm/s against 0.32); without it, the far reflectors' series were also
    // inconsistent across the array and the gap looked twice as wide.
    assert!(e_all > e_preferring, "{all:?} vs {preferring:?}");
}

/// A multipath ghost: a reflector whose range rate follows one line of sight (its echo's path) while
/// its reported position is at another, wide angle. Least squares over it tilted the heading by 10°
/// and the mode then settled on a wrong speed with a σ of 3 mm/s (the fixture configuration
/// `xwr_raw_ros_1843_doppler_v0`, scene `multipath`, 0.56 m/s for 0.50).
#[test]
fn a_ghost_at_a_wide_angle_does_not_tilt_the_heading() {
    let deg = f64::to_radians;
    let mut synth = Synthetic::new(0.5, 0.0);
    let good = [(2.1, -2.0), (4.5, 9.0), (4.2, 10.0), (2.5, 28.0), (3.1, 29.0), (5.6, -12.0)];
    // Its echo's range rate is that of a reflector at −29°; it is reported at −50°.
    let (ghost_range, ghost_true_az, ghost_reported_az) = (3.7, -29.0, -50.0);
    synth.reflectors = good
        .iter()
        .chain(&[(ghost_range, ghost_true_az)])
        .map(|&(r, a): &(f64, f64)| ([r * deg(a).sin(), r * deg(a).cos(), 0.0], 250.0))
        .collect();
    let (frame, meta) = synth.frame(0);
    let reported: Vec<StaticReflector> = good
        .iter()
        .chain(&[(ghost_range, ghost_reported_az)])
        .map(|&(r, a)| StaticReflector::new(r, deg(a)))
        .collect();
    // The Doppler stage's heading is off by the same ghost.
    let got =
        PhaseEstimator::new(&synth.config).estimate(&frame, &meta, &reported, deg(-10.0)).unwrap();
    assert!(got.heading_refined, "{got:?}");
    assert!(got.heading_rad.abs() < deg(1.0), "{got:?}");
    let error = (got.speed_mps - 0.5).abs();
    assert!(error < 0.003 && error <= 3.0 * got.sigma_mps + 0.001, "{got:?}");
}

/// Two azimuth TX (the real still capture's configuration) cannot measure elevation, so reflectors
/// above or below the radar are reported at elevation 0 and each reads `cos e` of its radial speed:
/// every speed is low by the same sign, which the reflectors' spread does not show. The σ carries it.
#[test]
fn unknown_elevations_on_an_azimuth_only_array_are_in_the_sigma() {
    let deg = f64::to_radians;
    let mut synth = Synthetic::new(1.0, 0.0);
    synth.config = radar_hal::sim::still_capture_config();
    // 5.7° above or below the radar (0.18–0.48 m at 1.8–4.8 m), so every reflector reads the same
    // cos e and their spread cannot show it; 0.6 m (2.7 range bins of this configuration) apart, so that
    // no two share a range window's main lobe.
    let polar = [
        (1.8, -25.0, 0.18),
        (2.4, 10.0, -0.24),
        (3.0, 35.0, 0.3),
        (3.6, -5.0, 0.36),
        (4.2, -40.0, -0.42),
        (4.8, 20.0, 0.48),
    ];
    synth.reflectors = polar
        .iter()
        .map(|&(r, a, z): &(f64, f64, f64)| {
            let h = (r * r - z * z).sqrt();
            ([h * deg(a).sin(), h * deg(a).cos(), z], 250.0)
        })
        .collect();
    let (frame, meta) = synth.frame(0);
    let reported: Vec<StaticReflector> =
        polar.iter().map(|&(r, a, _)| StaticReflector::new(r, deg(a))).collect();
    let got = PhaseEstimator::new(&synth.config).estimate(&frame, &meta, &reported, 0.0).unwrap();
    let error = (got.speed_mps - 1.0).abs();
    assert!(got.speed_mps < 1.0 && error <= 3.0 * got.sigma_mps + 0.001, "{got:?}");
    // Without the allowance the same speed claims far more than it has.
    let options = PhaseOptions { unknown_elevation_height_m: 0.0, ..PhaseOptions::default() };
    let blind = PhaseEstimator::with_options(&synth.config, options.clone())
        .estimate(&frame, &meta, &reported, 0.0)
        .unwrap();
    assert!((blind.speed_mps - got.speed_mps).abs() < 1e-12, "{blind:?} vs {got:?}");
    assert!(error > 3.0 * blind.sigma_mps + 0.001, "{blind:?}");
    // An array that measures elevation (the RadarTrack profile's) gets no allowance.
    let mut with_elevation = Synthetic::new(1.0, 0.0);
    with_elevation.reflectors = synth.reflectors.clone();
    let (frame, meta) = with_elevation.frame(0);
    let reflectors = with_elevation.truth_reflectors(0);
    let a = PhaseEstimator::new(&with_elevation.config).estimate(&frame, &meta, &reflectors, 0.0);
    let b = PhaseEstimator::with_options(&with_elevation.config, options).estimate(
        &frame,
        &meta,
        &reflectors,
        0.0,
    );
    let (a, b) = (a.unwrap(), b.unwrap());
    assert!((a.sigma_mps - b.sigma_mps).abs() < 1e-15, "{a:?} vs {b:?}");
}

/// Without a fitted heading the speed is along the given one, and a heading error spreads the
/// reflectors' speeds by `tan(θ − α)·δα`; the modal window holds those that happen to agree. With no
/// σ for the given heading, the spread of every reflector within the window's ±30 % is what the σ has.
#[test]
fn an_unrefined_speed_along_a_wrong_heading_has_the_reflectors_spread_in_its_sigma() {
    let truth_heading = 10f64.to_radians();
    let mut synth = Synthetic::new(1.2, truth_heading);
    let (frame, meta) = synth.frame(0);
    let reflectors = synth.truth_reflectors(0);
    let options = PhaseOptions { refine_heading: false, ..PhaseOptions::default() };
    let fixed = PhaseEstimator::with_options(&synth.config, options)
        .estimate(&frame, &meta, &reflectors, truth_heading + 4f64.to_radians())
        .unwrap();
    let error = (fixed.speed_mps - 1.2).abs();
    assert!(error > 0.003, "the heading error shows: {fixed:?}");
    assert!(error <= 3.0 * fixed.sigma_mps + 0.001, "{fixed:?}");
}

#[test]
fn a_fit_far_from_an_uncertain_given_heading_is_taken() {
    // A crawl: the Doppler fit's heading is −48° with σ 28.5° (its cross-track σ over 10 mm/s);
    // the phases fit the true 0°. The fixed 15° limit alone would keep the speed along −48°.
    let mut synth = Synthetic::new(0.01, 0.0);
    let (frame, meta) = synth.frame(0);
    let reflectors = synth.truth_reflectors(0);
    let given = (-48f64).to_radians();
    let mut estimator = PhaseEstimator::new(&synth.config);
    estimator.set_heading_sigma(Some(28.5f64.to_radians()));
    let refined = estimator.estimate(&frame, &meta, &reflectors, given).unwrap();
    assert!(refined.heading_refined, "{refined:?}");
    assert!(refined.heading_rad.abs() < 3f64.to_radians(), "{refined:?}");
    assert!((refined.speed_mps - 0.01).abs() < 2e-4, "{refined:?}");
    // Without the σ the limit holds: a fit 48° away is not trusted.
    let mut strict = PhaseEstimator::new(&synth.config);
    let (frame, meta) = synth.frame(0);
    let kept = strict.estimate(&frame, &meta, &reflectors, given).unwrap();
    assert!(!kept.heading_refined, "{kept:?}");
}

#[test]
fn a_heading_fit_on_two_reflectors_keeps_its_correction_in_the_sigma() {
    // Two reflectors fix a horizontal velocity exactly, so the fit's residuals say nothing of its
    // error: its σ must hold at least how far it moved the speed from the one along the given heading.
    let truth_heading = 0.0;
    let mut synth = Synthetic::new(0.8, truth_heading);
    let (frame, meta) = synth.frame(0);
    let two = &synth.truth_reflectors(0)[..2];
    let given = truth_heading + 6f64.to_radians();
    let refined = PhaseEstimator::new(&synth.config).estimate(&frame, &meta, two, given).unwrap();
    assert!(refined.heading_refined, "{refined:?}");
    let options = PhaseOptions { refine_heading: false, ..PhaseOptions::default() };
    let fixed = PhaseEstimator::with_options(&synth.config, options)
        .estimate(&frame, &meta, two, given)
        .unwrap();
    let moved = (refined.speed_mps - fixed.speed_mps).abs();
    assert!(moved > 0.002, "the given heading's error shows: {fixed:?} vs {refined:?}");
    assert!(refined.sigma_mps >= moved * (1.0 - 1e-9), "σ {} < {moved}", refined.sigma_mps);
}

/// The pipeline's two heading σs: the Doppler fit's own windows and weighs the heading, the one widened
/// for the fit's few degrees of freedom is what the speed's σ carries. The speed stays the same; its σ
/// grows with the cost σ alone and covers the given heading's 4° error.
#[test]
fn the_given_headings_cost_sigma_widens_the_speed_sigma_and_nothing_else() {
    let truth_heading = 10f64.to_radians();
    let mut synth = Synthetic::new(1.2, truth_heading);
    let (frame, meta) = synth.frame(0);
    let reflectors = synth.truth_reflectors(0);
    let options = PhaseOptions { refine_heading: false, ..PhaseOptions::default() };
    let given = truth_heading + 4f64.to_radians();
    let run = |cost: Option<f64>| {
        let mut estimator = PhaseEstimator::with_options(&synth.config, options.clone());
        estimator.set_heading_sigma(Some(0.2f64.to_radians()));
        estimator.set_heading_cost_sigma(cost);
        estimator.estimate(&frame, &meta, &reflectors, given).unwrap()
    };
    let narrow = run(None);
    let widened = run(Some(4f64.to_radians()));
    assert_eq!(narrow.speed_mps.to_bits(), widened.speed_mps.to_bits());
    assert_eq!(narrow.heading_rad.to_bits(), widened.heading_rad.to_bits());
    // The cost σ adds its own term in quadrature: a 4° σ of the heading is worth about what the 4°
    // error does to the speed (the between-reflector σ already holds part of that error, as the
    // reflectors' speeds along the wrong heading disagree).
    let added = (widened.sigma_mps.powi(2) - narrow.sigma_mps.powi(2)).max(0.0).sqrt();
    let error = (widened.speed_mps - 1.2).abs();
    assert!(added > 0.5 * error, "added {added} for an error {error}: {narrow:?} vs {widened:?}");
    assert!(error <= 3.0 * widened.sigma_mps, "{widened:?}");
}

/// Reflector pairs that share a range bin at different angles: each bin's series on an antenna is the
/// sum of two reflectors with two range rates, and the speed it gives is neither's. Told apart by their
/// directions, every pair gives its two reflectors' speeds.
#[test]
fn reflectors_sharing_a_range_bin_at_different_angles_are_told_apart() {
    let deg = f64::to_radians;
    let mut synth = Synthetic::new(0.5, 0.0);
    // Four bins, each with two reflectors 0.01 m apart in range (a bin is 0.04 m) and 45–60° apart
    // in azimuth, of similar strength.
    let pairs = [(1.7, -35.0, 20.0), (2.6, 30.0, -25.0), (3.5, -10.0, 40.0), (4.4, 15.0, -40.0)];
    let polar: Vec<(f64, f64, f64)> =
        pairs.iter().flat_map(|&(r, a, b)| [(r, a, 250.0), (r + 0.01, b, 200.0)]).collect();
    synth.reflectors =
        polar.iter().map(|&(r, a, amp)| ([r * deg(a).sin(), r * deg(a).cos(), 0.0], amp)).collect();
    let (frame, meta) = synth.frame(0);
    let reported: Vec<StaticReflector> =
        polar.iter().map(|&(r, a, _)| StaticReflector::new(r, deg(a))).collect();
    let estimate = |separate_neighbours| {
        let options = PhaseOptions { separate_neighbours, ..PhaseOptions::default() };
        PhaseEstimator::with_options(&synth.config, options)
            .estimate(&frame, &meta, &reported, 0.0)
            .unwrap()
    };
    let apart = estimate(true);
    let error = (apart.speed_mps - 0.5).abs();
    assert!(error < 0.002 && error <= 3.0 * apart.sigma_mps + 0.001, "{apart:?}");
    assert!(apart.reflectors_used >= 3, "{apart:?}");
    let mixed = estimate(false);
    assert!((mixed.speed_mps - 0.5).abs() > 3.0 * error.max(0.001), "{mixed:?} vs {apart:?}");
}

/// Followed reflectors whose bins now hold reflectors in other directions (the tracker kept them
/// after the platform turned, or matched them to a neighbour's peak) read those reflectors' phases
/// with their own geometry. A bin whose follower's direction does not explain it gives no speed, so
/// such followers give no estimate rather than a wrong one, and the right ones an unchanged one.
#[test]
fn followers_whose_bins_hold_reflectors_in_other_directions_give_no_speed() {
    let deg = f64::to_radians;
    let mut synth = Synthetic::new(0.5, 0.0);
    let truth = [(1.6, -30.0), (2.3, -12.0), (2.9, 5.0), (3.6, 18.0), (4.3, 33.0)];
    synth.reflectors =
        truth.iter().map(|&(r, a)| ([r * deg(a).sin(), r * deg(a).cos(), 0.0], 250.0)).collect();
    let (frame, meta) = synth.frame(0);
    let at = |turn: f64| -> Vec<StaticReflector> {
        truth.iter().map(|&(r, a)| StaticReflector::new(r, deg(a + turn))).collect()
    };
    let blind_options = PhaseOptions { separate_neighbours: false, ..PhaseOptions::default() };
    let estimate = |options: PhaseOptions, reported: &[StaticReflector]| {
        PhaseEstimator::with_options(&synth.config, options).estimate(&frame, &meta, reported, 0.0)
    };
    // 25° off: the positions say the bins hold reflectors they do not.
    let checked = estimate(PhaseOptions::default(), &at(25.0));
    assert!(matches!(checked, Err(PhaseNoEstimate::NoUsableReflector { .. })), "{checked:?}");
    let blind = estimate(blind_options.clone(), &at(25.0)).unwrap();
    assert!((blind.speed_mps - 0.5).abs() > 0.01, "{blind:?}");
    // Where they are: the check changes nothing.
    let right = estimate(PhaseOptions::default(), &at(0.0)).unwrap();
    let right_blind = estimate(blind_options, &at(0.0)).unwrap();
    assert_eq!(right.reflectors_used, 5, "{right:?}");
    assert!((right.speed_mps - right_blind.speed_mps).abs() < 1e-9, "{right:?} vs {right_blind:?}");
}
