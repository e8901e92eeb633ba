//! The phase estimator on the simulator's built-in scenes, with static reflectors and heading taken from
//! the scene's ground truth, so it is validated independently of the Doppler stage.

use radar_hal::{
    FrameSource as _,
    sim::{Scene, SimRadar},
};

use super::*;

/// Seeds of the simulated receiver noise.
const SEEDS: [u64; 2] = [11, 12];
/// Frames per scene and seed.
const FRAMES: u64 = 40;

/// Static reflectors of the scene relative to the radar at the start of `frame`.
fn truth_reflectors(sim: &SimRadar, frame: u64) -> Vec<StaticReflector> {
    let platform = sim.truth(frame).position_m;
    let t = sim.truth(frame).timestamp_s;
    sim.scene()
        .targets
        .iter()
        .filter(|target| target.is_static())
        .map(|target| {
            let p = target.position_at(t);
            [p[0] - platform[0], p[1] - platform[1], p[2] - platform[2]]
        })
        .filter(|rel| rel[1] > 0.0)
        .map(StaticReflector::from_position)
        .collect()
}

/// One frame's outcome.
struct Outcome {
    truth_mps: f64,
    estimate: Result<PhaseSpeed, PhaseNoEstimate>,
}

/// Every frame of `scene` over the seeds.
fn run_scene(scene: &str, method: PhaseMethod) -> Vec<Outcome> {
    let mut outcomes = Vec::new();
    for seed in SEEDS {
        let config = RadarConfig::radartrack();
        let scene = Scene::builtin(scene).unwrap();
        let mut sim = SimRadar::new(config.clone(), scene, seed).unwrap().with_frame_limit(FRAMES);
        let options = PhaseOptions { method, ..PhaseOptions::default() };
        let mut estimator = PhaseEstimator::with_options(&config, options);
        let mut frame = AdcFrame::new(sim.layout());
        while let Ok(meta) = sim.read_frame(&mut frame) {
            let truth = sim.truth(meta.index);
            let reflectors = truth_reflectors(&sim, meta.index);
            let estimate = estimator.estimate(&frame, &meta, &reflectors, truth.heading_rad);
            outcomes.push(Outcome { truth_mps: truth.speed_mps, estimate });
        }
    }
    assert_eq!(outcomes.len(), SEEDS.len() * FRAMES as usize, "the simulator ended early");
    outcomes
}

fn quantile(values: &[f64], q: f64) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// Median and 95th-percentile absolute error, m/s, and the median relative error; every frame must
/// have an estimate.
fn error_stats(outcomes: &[Outcome]) -> (f64, f64, f64) {
    let mut abs = Vec::new();
    let mut rel = Vec::new();
    for (i, o) in outcomes.iter().enumerate() {
        let speed =
            o.estimate.as_ref().unwrap_or_else(|e| panic!("frame {i} has no estimate: {e}"));
        let e = (speed.speed_mps - o.truth_mps).abs();
        abs.push(e);
        if o.truth_mps > 0.0 {
            rel.push(e / o.truth_mps);
        }
    }
    (
        quantile(&abs, 0.5),
        quantile(&abs, 0.95),
        if rel.is_empty() { 0.0 } else { quantile(&rel, 0.5) },
    )
}

/// Issue 6 targets: median absolute error ≤ 2 mm/s and p95 ≤ 10 mm/s.
fn assert_issue_6_targets(scene: &str) -> Vec<Outcome> {
    let outcomes = run_scene(scene, PhaseMethod::default());
    let (median, p95, _) = error_stats(&outcomes);
    assert!(median <= 0.002, "{scene}: median absolute error {median} m/s > 2 mm/s");
    assert!(p95 <= 0.010, "{scene}: p95 absolute error {p95} m/s > 10 mm/s");
    outcomes
}

#[test]
fn issue_6_corridor_within_targets() {
    assert_issue_6_targets("corridor");
}

#[test]
fn issue_6_crawl_within_targets_and_5_percent() {
    let outcomes = assert_issue_6_targets("crawl");
    let (_, _, rel) = error_stats(&outcomes);
    assert!(rel <= 0.05, "crawl: median relative error {rel} > 5 %");
}

#[test]
fn issue_6_walk_within_targets() {
    assert_issue_6_targets("walk");
}

#[test]
fn issue_6_stopgo_within_targets_and_stop_reads_zero() {
    let outcomes = assert_issue_6_targets("stopgo");
    let stopped: Vec<&Outcome> = outcomes.iter().filter(|o| o.truth_mps == 0.0).collect();
    assert!(stopped.len() >= 10, "the 40 frames should include the stop, got {}", stopped.len());
    for o in stopped {
        let speed = o.estimate.as_ref().unwrap();
        assert!(speed.stationary && speed.speed_mps == 0.0, "{speed:?}");
    }
    let moving = outcomes.iter().filter(|o| o.truth_mps >= 0.05);
    assert!(
        moving.clone().all(|o| o.estimate.as_ref().is_ok_and(|s| !s.stationary)),
        "moving read as stationary"
    );
}

#[test]
fn issue_6_crowd_within_targets() {
    assert_issue_6_targets("crowd");
}

#[test]
fn issue_6_oblique_within_targets() {
    assert_issue_6_targets("oblique");
}

/// The measurement behind the default method: on the sub-Doppler creep the slope estimator's median
/// error is below the quartic route's (simulated: about 2 µm/s against 40 µm/s).
#[test]
fn slope_is_more_accurate_than_quartic_on_crawl() {
    let (slope_median, _, _) = error_stats(&run_scene("crawl", PhaseMethod::Slope));
    let (quartic_median, _, _) = error_stats(&run_scene("crawl", PhaseMethod::Quartic));
    assert!(slope_median < quartic_median, "slope {slope_median} vs quartic {quartic_median}");
}
