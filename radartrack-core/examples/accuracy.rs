//! Accuracy of the phase-based and Doppler-based speed on every built-in simulated scene.
//!
//! `cargo run --release -p radartrack-core --example accuracy -- [FRAMES] [SEEDS]` prints the table of
//! BENCHMARKS.md: per scene, the median and 95th-percentile absolute error of each estimator against the
//! simulator's ground truth, and the frames without an estimate.

#![allow(
    clippy::expect_used,
    clippy::panic,
    reason = "set-up on built-in scenes: a failure is a failed run"
)]

use radar_hal::{
    AdcFrame, FrameSource as _, RadarConfig,
    sim::{BUILTIN_SCENES, Scene, SimRadar},
};
use radartrack_core::Pipeline;

#[derive(Default)]
struct Errors {
    phase: Vec<f64>,
    doppler: Vec<f64>,
    phase_rel: Vec<f64>,
    doppler_rel: Vec<f64>,
    phase_missing: usize,
    doppler_missing: usize,
    frames: usize,
}

fn percentile(v: &mut [f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let idx = ((v.len() - 1) as f64 * p).round() as usize;
    v[idx]
}

fn run_scene(name: &str, frames: u64, seeds: u64) -> Errors {
    let config = RadarConfig::radartrack();
    let mut errors = Errors::default();
    for seed in 1..=seeds {
        let scene = Scene::builtin(name).expect("built-in scene");
        let mut sim =
            SimRadar::new(config.clone(), scene, seed).expect("valid").with_frame_limit(frames);
        let mut pipeline = Pipeline::new(&config).expect("valid");
        let mut frame = AdcFrame::new(config.layout());
        while let Ok(meta) = sim.read_frame(&mut frame) {
            let truth = sim.truth(meta.index).speed_mps;
            let e = pipeline.process(&frame, &meta);
            errors.frames += 1;
            match e.phase_speed_mps {
                Some(v) => {
                    errors.phase.push((v - truth).abs());
                    if truth > 0.0 {
                        errors.phase_rel.push((v - truth).abs() / truth);
                    }
                }
                None => errors.phase_missing += 1,
            }
            match e.doppler_speed_mps {
                Some(v) => {
                    errors.doppler.push((v - truth).abs());
                    if truth > 0.0 {
                        errors.doppler_rel.push((v - truth).abs() / truth);
                    }
                }
                None => errors.doppler_missing += 1,
            }
        }
    }
    errors
}

#[expect(clippy::print_stdout, reason = "an example that prints a table")]
fn main() {
    let mut args = std::env::args().skip(1);
    let frames: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(40);
    let seeds: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(3);
    println!("{frames} frames × {seeds} seeds per scene, RadarTrack profile; errors in mm/s");
    println!();
    println!(
        "| scene | phase median | phase p95 | phase median rel. | Doppler median | Doppler p95 | Doppler median rel. | no phase | no Doppler |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    let names: Vec<&str> = BUILTIN_SCENES.iter().map(|(n, _)| *n).collect();
    // Two worker threads, one scene at a time each (the machine has two cores).
    let next = std::sync::atomic::AtomicUsize::new(0);
    let mut results: Vec<(usize, Errors)> = std::thread::scope(|s| {
        let work = || {
            let mut done = Vec::new();
            loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(name) = names.get(i) else { return done };
                done.push((i, run_scene(name, frames, seeds)));
            }
        };
        let a = s.spawn(work);
        let b = s.spawn(work);
        let mut all = a.join().expect("scene thread");
        all.extend(b.join().expect("scene thread"));
        all
    });
    results.sort_by_key(|(i, _)| *i);
    for (i, mut e) in results {
        println!(
            "| {} | {:.2} | {:.2} | {:.2} % | {:.2} | {:.2} | {:.2} % | {}/{} | {}/{} |",
            names[i],
            1e3 * percentile(&mut e.phase, 0.5),
            1e3 * percentile(&mut e.phase, 0.95),
            100.0 * percentile(&mut e.phase_rel, 0.5),
            1e3 * percentile(&mut e.doppler, 0.5),
            1e3 * percentile(&mut e.doppler, 0.95),
            100.0 * percentile(&mut e.doppler_rel, 0.5),
            e.phase_missing,
            e.frames,
            e.doppler_missing,
            e.frames
        );
    }
}
