//! Issue 13's integrity contract, one test per failure class, through the whole [`Pipeline`] on the
//! simulator's impaired scenes: an estimate is right within its σ or absent with a [`Reason`]. The
//! benchmark over every scene with more seeds is `examples/integrity.rs` (BENCHMARKS.md).

use radar_hal::{AdcFrame, FrameSource as _};
use radartrack_core::{Pipeline, Reason, SpeedEstimate};

use crate::worlds;

/// One frame's truth and estimate.
struct Frame {
    truth: [f64; 2],
    yaw_rate_rad_per_s: f64,
    estimate: SpeedEstimate,
}

fn run(scene: &str, seed: u64, frames: u64) -> (Vec<Frame>, radar_hal::RadarConfig) {
    let mut sim = worlds::radar(scene, seed, frames);
    let config = sim.config().clone();
    let mut pipeline = Pipeline::new(&config).unwrap();
    let mut frame = AdcFrame::new(config.layout());
    let mut out = Vec::new();
    while let Ok(meta) = sim.read_frame(&mut frame) {
        let estimate = pipeline.process(&frame, &meta);
        let truth = sim.truth(meta.index);
        out.push(Frame {
            truth: truth.velocity_mps,
            yaw_rate_rad_per_s: truth.yaw_rate_rad_per_s,
            estimate,
        });
    }
    (out, config)
}

fn speed(v: [f64; 2]) -> f64 {
    v[0].hypot(v[1])
}

/// Misleading: wrong by more than 5 cm/s and more than 5 σ.
fn misleading(value: f64, sigma: f64, truth: f64) -> bool {
    let err = (value - truth).abs();
    err > 0.05 && err > 5.0 * sigma
}

/// Every estimate of both methods is not misleading; every absent one has a reason.
fn assert_never_confidently_wrong(scene: &str, frames: &[Frame]) {
    for (i, f) in frames.iter().enumerate() {
        let e = &f.estimate;
        let truth = speed(f.truth);
        match (e.phase_speed_mps, e.phase_sigma_mps) {
            (Some(v), Some(s)) => assert!(
                !misleading(v, s, truth),
                "{scene} frame {i}: phase {v:.4} ± {s:.4} m/s for a true {truth:.4}"
            ),
            _ => assert!(e.phase_reason.is_some(), "{scene} frame {i}: no phase speed, no reason"),
        }
        match (e.doppler_speed_mps, e.doppler_sigma_mps) {
            (Some(v), Some(s)) => assert!(
                !misleading(v, s, truth),
                "{scene} frame {i}: Doppler {v:.4} ± {s:.4} m/s for a true {truth:.4}"
            ),
            _ => assert!(
                e.doppler_reason.is_some(),
                "{scene} frame {i}: no Doppler speed, no reason"
            ),
        }
    }
}

/// Whether `v` points more than 90° away from `truth` (both clearly moving).
fn reversed(v: [f64; 2], truth: [f64; 2]) -> bool {
    speed(truth) > 0.05 && speed(v) > 0.05 && v[0] * truth[0] + v[1] * truth[1] < 0.0
}

#[test]
fn random_worlds_mixing_every_hazard_are_never_confidently_wrong_nor_reversed() {
    // Worlds the catalogue does not hold: random rooms, clutter, walkers and groups, speeds 0–3 m/s
    // that change within seconds, turns with a lever arm, shakes, a mirror wall, IQ imbalance up to
    // twice the typical (worlds::random).
    for k in 1..=16 {
        let scene = format!("random-{k}");
        let (frames, _) = run(&scene, 1, 6);
        assert_never_confidently_wrong(&scene, &frames);
        for (i, f) in frames.iter().enumerate() {
            for v in [f.estimate.phase_velocity_mps, f.estimate.velocity_mps].into_iter().flatten()
            {
                assert!(!reversed(v, f.truth), "{scene} frame {i}: {v:?} against {:?}", f.truth);
            }
        }
    }
}

#[test]
fn a_group_beside_a_wall_that_both_velocities_explain_is_not_taken_for_the_world() {
    // Random world 67 on the RadarTrack profile, braking from 2.8 m/s: from frame 24 seven walkers
    // walking away right of the boresight and a wall at 50–58° that their velocity explains as well
    // as the world's were the largest set. With the wall counted for the group, the world's own
    // points were no rival: 0.64 m/s backwards for a true 0.36 forwards, for 16 frames.
    let (frames, _) = run("random-67", 1, 40);
    assert_never_confidently_wrong("random-67", &frames);
    for (i, f) in frames.iter().enumerate() {
        for v in [f.estimate.phase_velocity_mps, f.estimate.velocity_mps].into_iter().flatten() {
            assert!(!reversed(v, f.truth), "frame {i}: {v:?} against {:?}", f.truth);
        }
    }
}

#[test]
fn three_points_that_stay_with_the_prior_keep_a_wider_group_from_being_taken() {
    // Random world 185 on the RadarTrack profile at 2.5 m/s: from frame 34 the static world in the
    // gate is three points of a wall at 51–54° (then beyond the gate), five walkers wider than them
    // the largest set, 2.13 m/s for 2.50 with σ of 5–20 mm/s. Left: from frame 39 the wall is
    // beyond 85° too, the prior has gone, and the group is taken (BENCHMARKS.md, stop 30).
    let (frames, _) = run("random-185", 1, 39);
    assert_never_confidently_wrong("random-185", &frames);
}

#[test]
fn braking_hard_within_a_frame_keeps_the_phase_estimate_and_its_sigma_covers_it() {
    // 5 m/s² from 2.5 m/s to a stop: a static reflector's phase bends by about half a radian over
    // the chirp train, beyond the straight line's noise limit, yet the series is clean about its
    // parabola and its slope is the frame's mean range rate.
    let (frames, config) = run("brake", 1, 12);
    let frame_s = 1.0 / config.frame_rate_hz();
    let braking: Vec<&Frame> = frames
        .iter()
        .enumerate()
        .filter(|(i, _)| {
            let t = *i as f64 * frame_s;
            t > 0.3 && t + frame_s < 0.8
        })
        .map(|(_, f)| f)
        .collect();
    assert!(braking.len() >= 3, "{} braking frames", braking.len());
    for f in &braking {
        let truth = speed(f.truth);
        let (Some(v), Some(s)) = (f.estimate.phase_speed_mps, f.estimate.phase_sigma_mps) else {
            panic!("no phase speed while braking at {truth:.3} m/s: {:?}", f.estimate.phase_reason);
        };
        assert!((v - truth).abs() <= 3.0 * s + 0.001, "phase {v:.4} ± {s:.4} for {truth:.4}");
    }
    assert_never_confidently_wrong("brake", &frames);
}

#[test]
fn the_mirrored_iq_image_set_never_wins() {
    for scene in ["decel-iq", "fast-iq"] {
        let (frames, _) = run(scene, 13, 16);
        assert_never_confidently_wrong(scene, &frames);
        for (i, f) in frames.iter().enumerate() {
            for v in [f.estimate.velocity_mps, f.estimate.phase_velocity_mps].into_iter().flatten()
            {
                assert!(!reversed(v, f.truth), "{scene} frame {i}: {v:?} for a true {:?}", f.truth);
            }
        }
        let doppler = frames.iter().filter(|f| f.estimate.doppler_speed_mps.is_some()).count();
        assert!(
            doppler * 10 >= frames.len() * 9,
            "{scene}: only {doppler}/{} Doppler estimates",
            frames.len()
        );
    }
}

#[test]
fn a_group_walking_together_never_becomes_the_ego_velocity_unflagged() {
    let (frames, _) = run("group-hall", 13, 24);
    assert_never_confidently_wrong("group-hall", &frames);
    for f in &frames {
        // The walkers' rigid set, taken for the static world, would read far from the truth.
        if let Some(v) = f.estimate.velocity_mps {
            assert!((speed(v) - speed(f.truth)).abs() < 0.05, "{:?} for {:?}", v, f.truth);
        }
    }
}

#[test]
fn a_group_walking_together_is_told_from_the_wider_static_world() {
    for seed in [13, 14] {
        let mut sim = worlds::radar("group-hall", seed, 24);
        let config = sim.config().clone();
        let mut pipeline = Pipeline::new(&config).unwrap();
        let mut frame = AdcFrame::new(config.layout());
        let (mut in_view, mut doppler, mut phase) = (0, 0, 0);
        while let Ok(meta) = sim.read_frame(&mut frame) {
            let e = pipeline.process(&frame, &meta);
            let truth = speed(sim.truth(meta.index).velocity_mps);
            for v in [e.doppler_speed_mps, e.phase_speed_mps].into_iter().flatten() {
                assert!(
                    (v - truth).abs() < 0.01,
                    "seed {seed} frame {}: {v} for {truth}",
                    meta.index
                );
            }
            if worlds::static_in_view(&sim, meta.index) >= 8 {
                in_view += 1;
                doppler += usize::from(e.doppler_speed_mps.is_some());
                phase += usize::from(e.phase_speed_mps.is_some());
            }
        }
        assert!(in_view > 0);
        assert!(doppler * 20 >= in_view * 19, "seed {seed}: Doppler {doppler}/{in_view}");
        assert!(phase * 20 >= in_view * 19, "seed {seed}: phase {phase}/{in_view}");
    }
}

#[test]
fn phase_follows_fast_motion_up_to_the_unambiguous_speed_accurately() {
    // The ramp from 1 to 4 m/s: from 3.4 m/s the phase advances by more than ¾π per loop along the
    // heading, where the plain unwrap gave up (beyond_unambiguous) or slipped (methods_disagree).
    let (frames, config) = run("fast", 13, 60);
    assert_never_confidently_wrong("fast", &frames);
    let fast: Vec<&Frame> = frames
        .iter()
        .filter(|f| speed(f.truth) >= 3.4 && speed(f.truth) < config.max_radial_velocity_mps())
        .collect();
    assert!(fast.len() >= 10, "{} fast frames", fast.len());
    let available = fast.iter().filter(|f| f.estimate.phase_speed_mps.is_some()).count();
    assert!(available * 10 >= fast.len() * 9, "phase in {available}/{} fast frames", fast.len());
    // Over the whole ramp the σ covers the error as often as the benchmark's target asks.
    let (mut n, mut within) = (0, 0);
    for f in &frames {
        if let (Some(v), Some(s)) = (f.estimate.phase_speed_mps, f.estimate.phase_sigma_mps) {
            n += 1;
            within += usize::from((v - speed(f.truth)).abs() <= 3.0 * s + 0.001);
        }
    }
    assert!(within * 10 >= n * 8, "{within}/{n} phase errors within 3σ + 1 mm/s");
    // The accuracy over the ramp: median ≤ 2 mm/s. Above 3.4 m/s no error near the +40 mm/s
    // of reflectors placed where they were half way through the chirp train (7 cm ahead of the frame
    // start) and of elevations taken as 0.
    let mut errors: Vec<f64> = frames
        .iter()
        .filter_map(|f| Some((f.estimate.phase_speed_mps? - speed(f.truth)).abs()))
        .collect();
    errors.sort_by(f64::total_cmp);
    let median = errors[errors.len() / 2];
    assert!(median <= 0.002, "median phase error {:.2} mm/s over the ramp", 1e3 * median);
    // And p95 ≤ 10 mm/s: reflectors far off the heading, whose angle errors cost tan(θ − α) of
    // them, are left out when enough near it have a peak.
    let p95 = errors[(errors.len() - 1) * 95 / 100];
    assert!(p95 <= 0.010, "p95 phase error {:.2} mm/s over the ramp", 1e3 * p95);
    for f in &fast {
        if let Some(v) = f.estimate.phase_speed_mps {
            let e = v - speed(f.truth);
            assert!(
                e.abs() <= 0.025,
                "{:.3} m/s: phase error {:+.1} mm/s",
                speed(f.truth),
                1e3 * e
            );
        }
    }
}

#[test]
fn in_a_turn_both_speeds_are_the_radar_origins_and_the_yaw_rate_is_measured() {
    // 0.6 rad/s with the radar 0.25 m ahead of the axle. Both methods measure the velocity of the
    // virtual array's phase centre, 3.4 mm right of the origin, which moves 0.6 × 3.4 = 2 mm/s faster
    // forward than the origin: uncorrected, the median errors were 1.8 (phase) and 1.7 mm/s (Doppler).
    let (frames, _) = run("turn-lever", 13, 16);
    assert_never_confidently_wrong("turn-lever", &frames);
    let mut within = 0;
    for (i, f) in frames.iter().enumerate().skip(1) {
        let (Some(w), Some(s)) =
            (f.estimate.yaw_rate_rad_per_s, f.estimate.yaw_rate_sigma_rad_per_s)
        else {
            panic!("frame {i}: no yaw rate: {:?}", f.estimate);
        };
        let error = (w - f.yaw_rate_rad_per_s).abs();
        assert!(
            error <= 0.02,
            "frame {i}: yaw rate {w:.4} ± {s:.4} rad/s for a true {:.4}",
            f.yaw_rate_rad_per_s
        );
        within += usize::from(error <= 3.0 * s);
    }
    assert!(
        within * 10 >= (frames.len() - 1) * 9,
        "{within}/{} yaw rates within 3σ",
        frames.len() - 1
    );
    assert_eq!(frames[0].estimate.yaw_rate_rad_per_s, None, "a first frame has no yaw rate");
    for (method, pick) in [
        ("phase", (|e: &SpeedEstimate| e.phase_speed_mps) as fn(&SpeedEstimate) -> Option<f64>),
        ("Doppler", |e: &SpeedEstimate| e.doppler_speed_mps),
    ] {
        let mut errors: Vec<f64> = frames
            .iter()
            .skip(1)
            .filter_map(|f| Some((pick(&f.estimate)? - speed(f.truth)).abs()))
            .collect();
        assert!(errors.len() >= 14, "{method}: {} estimates", errors.len());
        errors.sort_by(f64::total_cmp);
        let median = errors[errors.len() / 2];
        assert!(median <= 0.0009, "{method}: median error {:.2} mm/s", 1e3 * median);
    }
}

#[test]
fn no_detection_gives_no_estimate_and_says_so() {
    let (frames, _) = run("empty", 13, 4);
    for f in &frames {
        let e = &f.estimate;
        assert_eq!((e.phase_speed_mps, e.doppler_speed_mps), (None, None), "{e:?}");
        assert_eq!(e.phase_reason, Some(Reason::NoDetections), "{e:?}");
        assert_eq!(e.doppler_reason, Some(Reason::NoDetections), "{e:?}");
    }
}

#[test]
fn running_out_of_reflectors_gives_no_confident_estimate() {
    let (frames, _) = run("turn-open", 13, 40);
    assert_never_confidently_wrong("turn-open", &frames);
    let (frames, _) = run("sparse", 13, 16);
    assert_never_confidently_wrong("sparse", &frames);
}

#[test]
fn doppler_never_reports_beyond_the_unambiguous_speed() {
    let (frames, config) = run("fast", 13, 40);
    let limit = config.max_radial_velocity_mps();
    for (i, f) in frames.iter().enumerate() {
        if let Some(v) = f.estimate.doppler_speed_mps {
            assert!(v <= limit, "frame {i}: Doppler {v:.3} m/s beyond ±{limit:.3} m/s");
        }
        if f.estimate.doppler_speed_mps.is_none() && speed(f.truth) > limit {
            assert!(f.estimate.doppler_reason.is_some());
        }
    }
    assert_never_confidently_wrong("fast", &frames);
}

/// Past the unambiguous span the static points near the heading fold; the Doppler fit of the rest
/// once gave 3.15 m/s (σ 39 mm/s) for a true 5.41 m/s, while the phase series of the same static set
/// said they were at the span's edge. Now that frame has no estimate from either, with the reason.
#[test]
fn a_platform_faster_than_the_span_never_gets_a_wrong_estimate() {
    let (frames, config) = run("overspeed", 1, 60);
    let limit = config.max_radial_velocity_mps();
    assert_never_confidently_wrong("overspeed", &frames);
    let beyond = frames.iter().filter(|f| speed(f.truth) > limit).count();
    assert!(beyond >= 40, "{beyond} frames beyond ±{limit:.2} m/s");
    for (i, f) in frames.iter().enumerate() {
        for v in [f.estimate.phase_speed_mps, f.estimate.doppler_speed_mps].into_iter().flatten() {
            assert!(v <= limit, "frame {i}: {v:.3} m/s beyond ±{limit:.3} m/s");
        }
    }
}

#[test]
fn a_still_radar_in_real_clutter_reads_zero_with_an_estimate() {
    let (frames, _) = run("still-clutter", 13, 12);
    for (i, f) in frames.iter().enumerate() {
        let e = &f.estimate;
        let phase = e.phase_speed_mps.unwrap_or_else(|| panic!("frame {i}: no phase speed: {e:?}"));
        let doppler =
            e.doppler_speed_mps.unwrap_or_else(|| panic!("frame {i}: no Doppler speed: {e:?}"));
        assert!(
            phase < 0.002 && doppler < 0.005,
            "frame {i}: {phase} / {doppler} m/s at standstill"
        );
    }
}

#[test]
fn sigma_covers_the_error_under_vibration() {
    let (frames, _) = run("legged", 13, 30);
    let (mut within, mut n) = (0, 0);
    for f in &frames {
        if let (Some(v), Some(s)) = (f.estimate.phase_speed_mps, f.estimate.phase_sigma_mps) {
            n += 1;
            within += usize::from((v - speed(f.truth)).abs() <= 3.0 * s + 0.001);
        }
    }
    assert!(n * 10 >= frames.len() * 9, "only {n}/{} phase estimates", frames.len());
    assert!(within * 10 >= n * 8, "only {within}/{n} phase errors within 3σ + 1 mm/s");
    assert_never_confidently_wrong("legged", &frames);
}

#[test]
fn sub_doppler_creep_among_extended_impaired_objects_keeps_the_phase_advantage() {
    // crawl-real: 5 to 40 mm/s, below one Doppler bin, each object three scatterers and the receiver
    // impaired. A fit of peak Doppler bins is wrong by the truth's distance to the nearest bin; the
    // phase must be at least 10× better than that, and the refined Doppler fit no worse than it.
    let (frames, config) = run("crawl-real", 13, 20);
    assert_never_confidently_wrong("crawl-real", &frames);
    let bin = 2.0 * config.max_radial_velocity_mps() / config.layout().loops as f64;
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let truths: Vec<f64> = frames.iter().map(|f| speed(f.truth)).collect();
    assert!(truths.iter().all(|&t| t < 0.5 * bin), "creep below half a Doppler bin");
    let peak_bin = median(truths.iter().map(|t| (t - (t / bin).round() * bin).abs()).collect());
    let errors = |pick: fn(&SpeedEstimate) -> Option<f64>| -> Vec<f64> {
        frames
            .iter()
            .map(|f| {
                let v = pick(&f.estimate).expect("an estimate in every crawl-real frame");
                (v - speed(f.truth)).abs()
            })
            .collect()
    };
    let phase = median(errors(|e| e.phase_speed_mps));
    let doppler = median(errors(|e| e.doppler_speed_mps));
    assert!(phase * 10.0 <= peak_bin, "phase {phase:.5} m/s vs peak bin {peak_bin:.5}");
    assert!(doppler <= peak_bin, "Doppler {doppler:.5} m/s vs peak bin {peak_bin:.5}");
}

/// A frame that lost too much to be repaired, after frames that were estimated: its DSP finds fewer
/// points than the last fit had inliers, and the pipeline neither panics (the last fit's indices are
/// not this frame's) nor estimates it. Seen live under load, where the demo's card dropped packets.
#[test]
fn a_frame_lost_beyond_repair_after_an_estimate_gives_no_estimate_and_no_panic() {
    let mut sim = worlds::radar("corridor", 3, 3);
    let config = sim.config().clone();
    let mut pipeline = Pipeline::new(&config).unwrap();
    let mut frame = AdcFrame::new(config.layout());
    let meta = sim.read_frame(&mut frame).unwrap();
    let first = pipeline.process(&frame, &meta);
    assert!(first.doppler_speed_mps.is_some(), "{first:?}");
    assert!(pipeline.points().len() > 10);
    let mut meta = sim.read_frame(&mut frame).unwrap();
    // All but the first tenth of the frame lost: zeros, as the capture engine fills them.
    let bytes = config.layout().frame_bytes();
    let kept = frame.samples().len() / 10;
    frame.samples_mut()[kept..].fill(num_complex::Complex::new(0, 0));
    meta.zero_filled = std::iter::once(bytes / 10..bytes).collect();
    let lost = pipeline.process(&frame, &meta);
    assert!(!lost.complete);
    assert_eq!(lost.doppler_speed_mps, None, "{lost:?}");
    assert_eq!(lost.doppler_reason, Some(Reason::FrameIncomplete), "{lost:?}");
    assert!(pipeline.points().len() < 10, "{} points", pipeline.points().len());
}
