//! Physics tests of the receiver impairments, the moving platform's truth and the catalogue.

use std::f64::consts::PI;

use super::*;

/// One seed for every test here.
const SEED: u64 = 0x1a9;

/// A noise-free scene of `targets` with only `impairments`.
fn quiet(targets: Vec<SimTarget>, impairments: Impairments) -> Scene {
    Scene { targets, noise_std_counts: 0.0, impairments, ..Scene::new("test") }
}

fn frame_of(config: &RadarConfig, scene: Scene, index: u64) -> AdcFrame {
    let mut sim = SimRadar::new(config.clone(), scene, SEED).unwrap();
    let mut frame = AdcFrame::new(config.layout());
    sim.synthesize(index, &mut frame);
    frame
}

/// Direct DFT of one chirp at (fractional) bin `k`.
fn dft_at(samples: &[Complex<i16>], k: f64) -> Complex<f64> {
    let n = samples.len() as f64;
    samples
        .iter()
        .enumerate()
        .map(|(i, s)| {
            Complex::new(f64::from(s.re), f64::from(s.im))
                * Complex::from_polar(1.0, -2.0 * PI * k * i as f64 / n)
        })
        .sum()
}

/// Direct DFT at bin `k` under a Hann window, so a strong tone's sidelobes do not reach a weak one far
/// away (its image).
fn dft_hann(samples: &[Complex<i16>], k: f64) -> Complex<f64> {
    let n = samples.len() as f64;
    samples
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let w = 0.5 - 0.5 * (2.0 * PI * i as f64 / n).cos();
            Complex::new(f64::from(s.re), f64::from(s.im))
                * Complex::from_polar(w, -2.0 * PI * k * i as f64 / n)
        })
        .sum()
}

/// The bin of largest magnitude among `bins`.
fn strongest(
    samples: &[Complex<i16>],
    bins: std::ops::RangeInclusive<usize>,
) -> (usize, Complex<f64>) {
    bins.map(|b| (b, dft_at(samples, b as f64)))
        .max_by(|a, b| a.1.norm().total_cmp(&b.1.norm()))
        .unwrap()
}

fn strongest_hann(
    samples: &[Complex<i16>],
    bins: std::ops::RangeInclusive<usize>,
) -> (usize, Complex<f64>) {
    bins.map(|b| (b, dft_hann(samples, b as f64)))
        .max_by(|a, b| a.1.norm().total_cmp(&b.1.norm()))
        .unwrap()
}

#[test]
fn iq_image_sits_at_n_minus_k_with_the_rejection_ratio_negated_doppler_and_mirrored_azimuth() {
    let config = RadarConfig::radartrack();
    let n = config.samples_per_chirp;
    let k = 40;
    let iq = IqImbalance::uniform(1.02, 2f64.to_radians());
    let v_r = 0.6;
    let theta = 20f64.to_radians();
    let target = SimTarget::radial(k as f64 * config.range_resolution_m(), theta, v_r, 0.0);
    let imp = Impairments { iq_imbalance: Some(iq), ..Impairments::default() };
    let frame = frame_of(&config, quiet(vec![target], imp), 0);
    let (real_bin, real) = strongest_hann(frame.chirp(10, 0, 0), k - 2..=k + 2);
    let (image_bin, image) = strongest_hann(frame.chirp(10, 0, 0), n - k - 2..=n - k + 2);
    assert_eq!(image_bin, n - real_bin, "the image sits at the mirrored bin");
    let ratio_db = 20.0 * (real.norm() / image.norm()).log10();
    let expected_db = iq.image_rejection_db(0);
    assert!((ratio_db - expected_db).abs() < 0.5, "{ratio_db} dB vs {expected_db} dB");
    // Doppler: the real return's phase advances by 4π·v_r·T/λ per loop, the image's by the opposite.
    let expected = 4.0 * PI * v_r * config.loop_period_s() / config.wavelength_m();
    let per_loop = |bin: usize| {
        let a = dft_hann(frame.chirp(10, 0, 0), bin as f64);
        let b = dft_hann(frame.chirp(11, 0, 0), bin as f64);
        (b * a.conj()).arg()
    };
    assert!((per_loop(real_bin) - expected).abs() < 0.02, "{}", per_loop(real_bin));
    assert!((per_loop(image_bin) + expected).abs() < 0.02, "{}", per_loop(image_bin));
    // Azimuth: the RX-to-RX phase step is negated too.
    let across = |bin: usize| {
        let a = dft_hann(frame.chirp(10, 0, 0), bin as f64);
        let b = dft_hann(frame.chirp(10, 0, 1), bin as f64);
        (b * a.conj()).arg()
    };
    let expected_rx = -2.0 * PI * ELEMENT_SPACING_M * theta.sin() / config.wavelength_m();
    assert!((across(real_bin) - expected_rx).abs() < 0.05, "{}", across(real_bin));
    assert!((across(image_bin) + expected_rx).abs() < 0.05, "{}", across(image_bin));
}

#[test]
fn each_rx_has_its_own_imbalance() {
    let config = RadarConfig::radartrack();
    let mut iq = IqImbalance::uniform(1.0, 0.0);
    iq.gain[2] = 1.05;
    iq.phase_rad[2] = 4f64.to_radians();
    let target = SimTarget::at(50.0 * config.range_resolution_m(), 0.0, 0.0);
    let imp = Impairments { iq_imbalance: Some(iq), ..Impairments::default() };
    let frame = frame_of(&config, quiet(vec![target], imp), 0);
    let n = config.samples_per_chirp;
    let image_power = |rx: usize| strongest_hann(frame.chirp(0, 0, rx), n - 52..=n - 48).1.norm();
    let real_power = strongest_hann(frame.chirp(0, 0, 2), 48..=52).1.norm();
    assert!(image_power(0) < 1e-3 * real_power, "RX 0 is balanced");
    let ratio_db = 20.0 * (real_power / image_power(2)).log10();
    assert!((ratio_db - iq.image_rejection_db(2)).abs() < 0.5, "{ratio_db}");
}

#[test]
fn dc_offset_is_a_spike_at_bin_zero_per_rx_and_path() {
    let config = RadarConfig::radartrack();
    let mut dc = DcOffset { counts: [[0.0; 2]; 4] };
    dc.counts[1] = [12.0, -7.0];
    dc.counts[3] = [-30.0, 25.0];
    let imp = Impairments { dc_offset: Some(dc), ..Impairments::default() };
    let frame = frame_of(&config, quiet(Vec::new(), imp), 0);
    let n = config.samples_per_chirp as f64;
    for rx in 0..4 {
        let chirp = frame.chirp(7, 1, rx);
        let bin0 = dft_at(chirp, 0.0);
        assert!((bin0.re - n * dc.counts[rx][0]).abs() < 1e-6, "rx {rx}: {bin0}");
        assert!((bin0.im - n * dc.counts[rx][1]).abs() < 1e-6, "rx {rx}: {bin0}");
        assert!(dft_at(chirp, 5.0).norm() < 1e-6, "a constant has nothing elsewhere");
    }
}

#[test]
fn leakage_peaks_at_zero_doppler_whatever_the_platform_does() {
    let config = RadarConfig::radartrack();
    let imp = Impairments { leakage: Some(Leakage::typical()), ..Impairments::default() };
    let mut scene = quiet(Vec::new(), imp);
    scene.trajectory = Trajectory::constant(2.5, 0.3)
        .with_yaw_rate(&[(0.0, 0.8)])
        .with_lever_arm([0.0, 0.3])
        .with_vibration(Vibration { frequency_hz: 12.0, amplitude_m: 1e-3, phase_rad: 0.0 });
    let frame = frame_of(&config, scene, 4);
    let (bin, _) = strongest(frame.chirp(0, 0, 0), 0..=10);
    assert!(bin <= 1, "leakage at bin {bin}");
    // The slow-time spectrum at that bin: all the energy at zero Doppler.
    let series: Vec<Complex<f64>> =
        (0..config.loops_per_frame).map(|l| dft_at(frame.chirp(l, 0, 0), bin as f64)).collect();
    let m = series.len() as f64;
    let doppler = |d: f64| -> f64 {
        series
            .iter()
            .enumerate()
            .map(|(l, x)| x * Complex::from_polar(1.0, -2.0 * PI * d * l as f64 / m))
            .sum::<Complex<f64>>()
            .norm()
    };
    let zero = doppler(0.0);
    for d in [1.0, 2.0, 5.0, 20.0, 90.0] {
        assert!(doppler(d) < 0.05 * zero, "Doppler bin {d}: {} vs {zero}", doppler(d));
    }
}

#[test]
fn lo_phase_noise_is_common_to_every_rx_with_the_set_rms() {
    let config = RadarConfig::radartrack();
    let rms = 0.01;
    let imp = Impairments { phase_noise_rms_rad: rms, ..Impairments::default() };
    let target = SimTarget::at(60.0 * config.range_resolution_m(), 0.2, 10.0);
    let frame = frame_of(&config, quiet(vec![target], imp), 2);
    let loops = config.loops_per_frame;
    let phase = |l: usize, rx: usize| dft_at(frame.chirp(l, 0, rx), 60.0).arg();
    let steps: Vec<f64> = (0..loops - 1)
        .map(|l| {
            let d = phase(l + 1, 0) - phase(l, 0);
            (d + PI).rem_euclid(2.0 * PI) - PI
        })
        .collect();
    let sd = (steps.iter().map(|d| d * d).sum::<f64>() / steps.len() as f64).sqrt();
    // Loop-to-loop differences of independent phases: √2 × rms.
    assert!((sd - 2f64.sqrt() * rms).abs() < 0.25 * 2f64.sqrt() * rms, "{sd}");
    // Common: the RX-to-RX phase difference does not move from loop to loop.
    for l in [0, 50, 120] {
        let d0 = phase(l, 1) - phase(l, 0);
        let d1 = phase(l + 1, 1) - phase(l + 1, 0);
        let diff = (d1 - d0 + PI).rem_euclid(2.0 * PI) - PI;
        assert!(diff.abs() < 1e-3, "loop {l}: {diff}");
    }
}

#[test]
fn if_edge_spurs_and_noise_stay_in_the_last_bins_with_random_doppler() {
    let config = RadarConfig::radartrack();
    let edge = IfEdge::typical();
    let imp = Impairments { if_edge: Some(edge), ..Impairments::default() };
    let frame = frame_of(&config, quiet(Vec::new(), imp.clone()), 0);
    let n = config.samples_per_chirp;
    let from = (edge.from_fraction * n as f64) as usize;
    let chirp = frame.chirp(3, 0, 0);
    let inside: f64 = (from..n).map(|b| dft_at(chirp, b as f64).norm_sqr()).sum();
    let outside: f64 = (0..from - 3).map(|b| dft_at(chirp, b as f64).norm_sqr()).sum();
    assert!(inside > 0.0 && outside < 0.02 * inside, "{outside} vs {inside}");
    // The spurs move in slow time: another frame draws other Doppler, so its loop-to-loop phase
    // differs at the strongest edge bin.
    let (bin, _) = strongest(chirp, from..=n - 1);
    let series = |f: &AdcFrame| -> Vec<Complex<f64>> {
        (0..20).map(|l| dft_at(f.chirp(l, 0, 0), bin as f64)).collect()
    };
    let other = frame_of(&config, quiet(Vec::new(), imp), 1);
    assert_ne!(series(&frame), series(&other), "each frame draws its own spurs");
}

#[test]
fn multipath_adds_a_ghost_beyond_the_wall_with_mixed_range() {
    let config = RadarConfig::radartrack();
    let dr = config.range_resolution_m();
    // A reflector 3 m ahead, a mirror wall 1 m to its left: the image is at (−2, 3), 3.61 m away; the
    // mixed paths sit at (3 + 3.61)/2 = 3.30 m.
    let target = SimTarget { position_m: [0.0, 3.0, 0.0], velocity_mps: [0.0; 3], rcs_dbsm: 10.0 };
    let m = Multipath {
        plane_point_m: [-1.0, 0.0, 0.0],
        plane_normal: [1.0, 0.0, 0.0],
        bounce_loss_db: 3.0,
    };
    let with =
        quiet(vec![target.clone()], Impairments { multipath: Some(m), ..Impairments::default() });
    let without = quiet(vec![target], Impairments::default());
    let (a, b) = (frame_of(&config, with, 0), frame_of(&config, without, 0));
    let image_range = 2f64.hypot(3.0);
    for (range, what) in [(0.5 * (3.0 + image_range), "mixed path"), (image_range, "mirror image")]
    {
        let bin = (range / dr).round() as usize;
        let ghost = strongest(a.chirp(0, 0, 0), bin - 1..=bin + 1).1.norm();
        let clean = strongest(b.chirp(0, 0, 0), bin - 1..=bin + 1).1.norm();
        assert!(ghost > 3.0 * clean, "{what} at {range:.2} m: {ghost} vs {clean}");
    }
}

#[test]
fn lever_arm_truth_has_lateral_velocity_yaw_rate_times_offset() {
    let sim = SimRadar::for_scene(Scene::builtin("turn-lever").unwrap(), SEED).unwrap();
    for frame in [0, 7, 30] {
        let t = sim.truth(frame);
        assert!((t.velocity_mps[0] - (-0.6 * 0.25)).abs() < 1e-12, "{t:?}");
        assert!((t.velocity_mps[1] - 0.3).abs() < 1e-12, "{t:?}");
        assert!((t.yaw_rate_rad_per_s - 0.6).abs() < 1e-12);
    }
    // Static reflectors rotate relative to the radar within one frame by yaw rate × chirp train.
    let states = sim.chirp_states(3);
    let (first, last) = (states[0], states[states.len() - 1]);
    let p = sim.scene().static_targets().next().unwrap().position_m;
    let az = |s: &RadarState| {
        let r = s.to_radar(p);
        r[0].atan2(r[1])
    };
    // Turning left, the world turns right in the radar frame: azimuths grow.
    let turned = az(&last) - az(&first);
    let expected = 0.6 * (last.time_s - first.time_s);
    // The translation changes the azimuth too (by at most 0.4 m/s × 39 ms / range), so only the sign
    // and magnitude are checked loosely.
    assert!((turned - expected).abs() < 0.2 * expected, "{turned} vs {expected}");
}

#[test]
fn vibration_truth_is_the_mean_over_the_chirps() {
    let scene = Scene::builtin("legged").unwrap();
    let vib = scene.trajectory.vibration().unwrap();
    let sim = SimRadar::for_scene(scene, SEED).unwrap();
    let c = sim.config().clone();
    let w = 2.0 * PI * vib.frequency_hz;
    let mut largest: f64 = 0.0;
    for frame in 0..8u64 {
        // The chirps' ramp starts, from the configuration alone.
        let times: Vec<f64> = (0..c.loops_per_frame)
            .flat_map(|l| (0..c.tx_of_slot.len()).map(move |s| (l, s)))
            .map(|(l, s)| frame as f64 * c.frame_period_s + c.idle_time_s + c.chirp_start_s(l, s))
            .collect();
        let mean_shake = times.iter().map(|t| vib.amplitude_m * w * (w * t).cos()).sum::<f64>()
            / times.len() as f64;
        let t = sim.truth(frame);
        assert!((t.velocity_mps[1] - (0.4 + mean_shake)).abs() < 1e-9, "frame {frame}: {t:?}");
        largest = largest.max(mean_shake.abs());
    }
    assert!(largest > 0.005, "the shake shows in the truth ({largest} m/s)");
}

#[test]
fn truth_is_the_finite_difference_of_the_position_over_the_frame() {
    for (name, tolerance) in [("walk", 1e-6), ("fast", 1e-6), ("oblique", 1e-6), ("legged", 1e-4)] {
        let sim = SimRadar::for_scene(Scene::builtin(name).unwrap(), SEED).unwrap();
        for frame in [0, 13, 31] {
            let states = sim.chirp_states(frame);
            let (a, b) = (states[0], states[states.len() - 1]);
            let dt = b.time_s - a.time_s;
            let fd = [
                (b.position_m[0] - a.position_m[0]) / dt,
                (b.position_m[1] - a.position_m[1]) / dt,
            ];
            let t = sim.truth(frame);
            for k in 0..2 {
                assert!(
                    (t.velocity_mps[k] - fd[k]).abs() < tolerance,
                    "{name} {frame}: {t:?} vs {fd:?}"
                );
            }
        }
    }
}

#[test]
fn frames_are_seed_stable_in_any_order() {
    let mut config = RadarConfig::radartrack();
    config.loops_per_frame = 6;
    let scene = Scene::builtin("real-corridor").unwrap();
    let one = |seed: u64, frames: &[u64]| {
        let mut sim = SimRadar::new(config.clone(), scene.clone(), seed).unwrap();
        let mut frame = AdcFrame::new(config.layout());
        for &f in frames {
            sim.synthesize(f, &mut frame);
        }
        frame
    };
    let direct = one(5, &[3]);
    assert_eq!(direct, one(5, &[0, 1, 2, 3]), "frame 3 does not depend on what came before");
    assert_eq!(direct, one(5, &[3]), "the same seed gives the same frame");
    assert_ne!(direct, one(6, &[3]), "another seed gives another frame");
    assert_ne!(direct, one(5, &[4]), "another frame is another frame");
}

#[test]
fn every_catalogued_scene_synthesises_a_frame_on_its_configuration() {
    for (name, _) in Scene::catalogue() {
        let scene = Scene::builtin(name).unwrap();
        let mut config = scene.config.clone().unwrap_or_else(RadarConfig::radartrack);
        config.loops_per_frame = 3; // a few loops keep the test quick; the physics is per chirp
        let expected_samples = scene.config.as_ref().map_or(256, |c| c.samples_per_chirp);
        let mut sim = SimRadar::new(config.clone(), scene, SEED).unwrap().with_frame_limit(1);
        let mut frame = AdcFrame::new(sim.layout());
        let meta = sim.read_frame(&mut frame).unwrap();
        assert!(meta.is_complete(), "{name}");
        assert_eq!(frame.chirp(0, 0, 0).len(), expected_samples, "{name}");
        // Something above the noise: the strongest bin of the first chirp beats the noise floor.
        let chirp = frame.chirp(1, 0, 0);
        let n = chirp.len();
        let peak = (1..n).map(|b| dft_at(chirp, b as f64).norm()).fold(0.0, f64::max);
        let noise_floor = DEFAULT_NOISE_STD_COUNTS * 2f64.sqrt() * (n as f64).sqrt();
        assert!(peak > 5.0 * noise_floor, "{name}: peak {peak} vs noise {noise_floor}");
        let truth = sim.truth(0);
        assert!(truth.speed_mps.is_finite() && truth.speed_mps < 4.4, "{name}: {truth:?}");
    }
}
