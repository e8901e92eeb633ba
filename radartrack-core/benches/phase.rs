//! Criterion bench of the phase-based ego-speed estimator on one RadarTrack-profile frame
//! (182 loops × 3 TX × 4 RX × 256 samples) of the simulator's `corridor` scene, with the scene's static
//! reflectors at the frame start as input (the estimator keeps the strongest 24 bins).
//!
//! Run: `cargo bench -p radartrack-core --bench phase`.

#![allow(
    clippy::expect_used,
    clippy::panic,
    reason = "set-up on built-in scenes: a failure is a failed run"
)]
#![expect(missing_docs, reason = "criterion_group! generates an undocumented public function")]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use radar_hal::{
    AdcFrame, Complex, FrameSource as _, RadarConfig,
    sim::{Scene, SimRadar},
};
use radartrack_core::{PhaseEstimator, PhaseMethod, PhaseOptions, StaticReflector};
use rustfft::FftPlanner;

/// One RadarTrack-profile frame and 10–20 of its static reflectors.
fn frame_and_reflectors(
    reflectors: usize,
) -> (RadarConfig, AdcFrame, radar_hal::FrameMeta, Vec<StaticReflector>, f64) {
    let config = RadarConfig::radartrack();
    let scene = Scene::builtin("corridor").expect("built-in scene");
    let mut sim =
        SimRadar::new(config.clone(), scene, 1).expect("valid simulator").with_frame_limit(1);
    let mut frame = AdcFrame::new(sim.layout());
    let meta = sim.read_frame(&mut frame).expect("one frame");
    let truth = sim.truth(meta.index);
    let mut statics: Vec<StaticReflector> = sim
        .scene()
        .targets
        .iter()
        .filter(|t| t.is_static())
        .map(|t| {
            let p = t.position_m;
            let q = truth.position_m;
            StaticReflector::from_position([p[0] - q[0], p[1] - q[1], p[2] - q[2]])
        })
        .filter(|r| r.range_m > 0.5 && r.azimuth_rad.abs() < 1.0)
        .collect();
    statics.sort_by(|a, b| a.range_m.total_cmp(&b.range_m));
    let step = (statics.len() / reflectors).max(1);
    let chosen = statics.into_iter().step_by(step).take(reflectors).collect();
    (config, frame, meta, chosen, truth.heading_rad)
}

fn bench_phase(c: &mut Criterion) {
    let mut group = c.benchmark_group("phase_estimate_frame_182x3x4x256");
    for reflectors in [10usize, 20] {
        let (config, frame, meta, statics, heading) = frame_and_reflectors(reflectors);
        for method in [PhaseMethod::Slope, PhaseMethod::Quartic] {
            let options = PhaseOptions { method, ..PhaseOptions::default() };
            let mut estimator = PhaseEstimator::with_options(&config, options);
            group.bench_function(format!("{method:?}_{reflectors}_reflectors"), |b| {
                b.iter(|| {
                    // Each iteration is a first frame: forget what the previous one followed.
                    estimator.reset();
                    black_box(estimator.estimate(&frame, &meta, &statics, heading))
                });
            });
        }
    }
    // The phase part alone, on a range-FFT cube the Doppler stage would have computed anyway.
    let (config, frame, meta, statics, heading) = frame_and_reflectors(20);
    let cube = range_fft_cube(&frame);
    let mut estimator = PhaseEstimator::new(&config);
    group.bench_function("Slope_20_reflectors_from_range_fft", |b| {
        b.iter(|| {
            estimator.reset();
            black_box(estimator.estimate_range_fft(&cube, &meta, &statics, heading))
        });
    });
    group.finish();
}

/// A symmetric-Hann range FFT of every chirp, in the frame's order.
fn range_fft_cube(frame: &AdcFrame) -> Vec<Complex<f32>> {
    let n = frame.layout().samples;
    let fft = FftPlanner::<f32>::new().plan_fft_forward(n);
    let mut cube: Vec<Complex<f32>> = frame
        .samples()
        .chunks_exact(n)
        .flat_map(|chirp| {
            chirp.iter().enumerate().map(move |(i, x)| {
                let w =
                    (0.5 - 0.5 * (std::f64::consts::TAU * i as f64 / (n - 1) as f64).cos()) as f32;
                Complex::new(f32::from(x.re) * w, f32::from(x.im) * w)
            })
        })
        .collect();
    fft.process(&mut cube);
    cube
}

criterion_group!(benches, bench_phase);
criterion_main!(benches);
