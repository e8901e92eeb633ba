//! The integrity contract on the real configurations of `shared/fixtures/cfg/`, in worlds the
//! simulator's catalogue does not hold (`radartrack-core/tests/worlds.rs`): a 2-TX configuration of
//! 20 loops (±1.2 m/s unambiguous, 6 m range), where the phase stage is left with one or two
//! reflectors and every reflector's unknown elevation biases the speeds low, and a 5 m-range
//! configuration where a group of walkers fills the view.

use radar_hal::{AdcFrame, FrameSource as _};
use radartrack_core::{Pipeline, SpeedEstimate};

use crate::util::fixture;

#[allow(dead_code, reason = "the test worlds of radartrack-core, of which these tests use a few")]
#[path = "../../radartrack-core/tests/worlds.rs"]
mod worlds;

fn fixture_config(stem: &str) -> radar_hal::RadarConfig {
    let path = fixture(&format!("cfg/{stem}.cfg"));
    let cfg = iwr1843_config::parse(&std::fs::read_to_string(&path).unwrap()).unwrap();
    iwr1843_config::to_radar_config(&cfg).unwrap()
}

/// The estimates of `frames` frames of random world `k` on `cfg`, noise seed `seed`, each with the
/// frame's true velocity (m/s).
fn estimates(k: u64, cfg: &str, seed: u64, frames: u64) -> Vec<([f64; 2], SpeedEstimate)> {
    let config = fixture_config(cfg);
    let mut sim = radar_hal::sim::SimRadar::new(config.clone(), worlds::random(k), seed)
        .unwrap()
        .with_frame_limit(frames);
    let mut pipeline = Pipeline::new(&config).unwrap();
    let mut frame = AdcFrame::new(config.layout());
    let mut out = Vec::new();
    while let Ok(meta) = sim.read_frame(&mut frame) {
        let e = pipeline.process(&frame, &meta);
        out.push((sim.truth(meta.index).velocity_mps, e));
    }
    out
}

fn reversed(v: [f64; 2], truth: [f64; 2]) -> bool {
    truth[0].hypot(truth[1]) > 0.05
        && v[0].hypot(v[1]) > 0.05
        && v[0] * truth[0] + v[1] * truth[1] < 0.0
}

#[test]
fn a_phase_speed_read_backwards_from_one_reflector_is_refused_not_reported_reversed() {
    // Random world 15 on the 20-loop 2-TX configuration: in some frames the phase stage keeps one
    // reflector, whose phase runs the wrong way (the Doppler speed's magnitude, the opposite sign).
    for seed in [1, 2] {
        for (i, (truth, e)) in
            estimates(15, "xwr_raw_ros_1843_doppler_v0", seed, 8).into_iter().enumerate()
        {
            if let Some(v) = e.phase_velocity_mps {
                assert!(
                    !reversed(v, truth),
                    "seed {seed} frame {i}: phase {v:?} against {truth:?}"
                );
            }
        }
    }
}

#[test]
fn a_compact_group_filling_a_short_range_view_is_not_taken_for_the_world() {
    // Random world 40 on the 5 m-range configuration: four walkers ahead and one static point form the
    // best rigid set; the three other static reflectors, spread wide, say it is not the world.
    for (i, (truth, e)) in estimates(40, "xwr_raw_ros_1843_range_v0", 1, 4).into_iter().enumerate()
    {
        for v in [e.phase_velocity_mps, e.velocity_mps].into_iter().flatten() {
            assert!(!reversed(v, truth), "frame {i}: {v:?} against {truth:?}");
        }
    }
}

#[test]
fn on_an_azimuth_only_array_the_doppler_sigma_covers_the_reflectors_unknown_elevations() {
    // Random world 1 on the 2-TX configuration: reflectors up to 0.5 m above and below the radar at
    // 2–6 m read their radial speeds low by up to 1 %, all of them; the residuals do not show it.
    let (mut covered, mut count) = (0, 0);
    for seed in [1, 2] {
        for (truth, e) in estimates(1, "xwr_raw_ros_1843_doppler_v0", seed, 40) {
            if let (Some(v), Some(s)) = (e.doppler_speed_mps, e.doppler_sigma_mps) {
                count += 1;
                covered += usize::from((v - truth[0].hypot(truth[1])).abs() <= 3.0 * s + 0.001);
            }
        }
    }
    assert!(count >= 40, "{count} Doppler estimates");
    assert!(covered * 10 >= count * 9, "{covered} of {count} within 3σ + 1 mm/s");
}

/// The misleading speeds (error > 0.05 m/s and > 5σ) of `frames` frames of random world `k` on
/// `cfg`, noise seed 1, as (frame, speed, σ, true speed), phase and Doppler.
fn misleading(k: u64, cfg: &str, frames: u64) -> Vec<(usize, f64, f64, f64)> {
    let mut out = Vec::new();
    for (i, (truth, e)) in estimates(k, cfg, 1, frames).into_iter().enumerate() {
        let speed = truth[0].hypot(truth[1]);
        for (v, s) in
            [(e.phase_speed_mps, e.phase_sigma_mps), (e.doppler_speed_mps, e.doppler_sigma_mps)]
        {
            if let (Some(v), Some(s)) = (v, s)
                && (v - speed).abs() > 0.05
                && (v - speed).abs() > 5.0 * s
            {
                out.push((i, v, s, speed));
            }
        }
    }
    out
}

#[test]
fn a_few_walkers_in_a_narrow_sector_with_no_static_set_beside_them_give_no_estimate() {
    // Random world 17 on the 5 m-range configuration: from frame 14 a group of five walkers within
    // 20° is the only rigid set in the ±60° gate (one static reflector left in it, the rest of the
    // room beyond it). Taken for the world it read 2.1 m/s for 1.5 with σ of 4–50 mm/s.
    let wrong = misleading(17, "xwr_raw_ros_1843_range_v0", 22);
    assert!(wrong.is_empty(), "(frame, speed, σ, true speed): {wrong:?}");
}

#[test]
fn the_walls_of_a_narrow_room_beyond_the_azimuth_gate_keep_a_group_ahead_from_being_taken() {
    // Random world 45 on the 5 m-range configuration: a narrow room whose walls lie beyond ±60°, a
    // group of nine walkers ahead the largest rigid set within it, two static reflectors beside them.
    // Taken for the world the group read 0.85 m/s for 1.41 with σ of 5 mm/s, every frame.
    let wrong = misleading(45, "xwr_raw_ros_1843_range_v0", 12);
    assert!(wrong.is_empty(), "(frame, speed, σ, true speed): {wrong:?}");
}
