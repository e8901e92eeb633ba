//! Criterion bench of the whole DSP chain on one RadarTrack-profile frame: range FFT → range–Doppler →
//! CFAR → angle → Doppler ego-velocity fit (decoding is benchmarked in radar-hal).

use std::hint::black_box;

use criterion::{Criterion, criterion_main};
use radar_hal::{
    AdcFrame, RadarConfig,
    sim::{Scene, SimRadar},
};
use radartrack_core::{DopplerEgo, DopplerParams, DspOutput, DspPlan, EgoVelocity};

/// 256 samples × 182 loops × 12 virtual antennas (3 TX × 4 RX): the RadarTrack profile.
const FRAME_256X182X12: &str = "FRAME_256x182x12";

/// Frame 30 of the simulated `walk` scene (1.5 m/s through a room, two people walking): realistic
/// work for CFAR, angle and fit.
fn scene_frame(config: &RadarConfig) -> AdcFrame {
    let scene = Scene::builtin("walk").expect("walk is a built-in scene");
    let mut sim = SimRadar::new(config.clone(), scene, 7).expect("the RadarTrack profile is valid");
    let mut frame = AdcFrame::new(config.layout());
    sim.synthesize(30, &mut frame);
    frame
}

fn bench_chain(c: &mut Criterion) {
    let config = RadarConfig::radartrack();
    let frame = scene_frame(&config);
    let mut dsp = DspPlan::new(&config).expect("the RadarTrack profile is valid");
    let mut out = DspOutput::new(&dsp);
    let mut ego = DopplerEgo::new(DopplerParams::default());
    let mut velocity = EgoVelocity::default();
    dsp.process(&frame, &mut out);
    assert!(
        ego.estimate_into(out.points(), &mut velocity).is_ok(),
        "the bench scene must yield a fit"
    );

    let mut group = c.benchmark_group(FRAME_256X182X12);
    group.bench_function("dsp_process", |b| b.iter(|| dsp.process(black_box(&frame), &mut out)));
    group.bench_function("doppler_ego_fit", |b| {
        b.iter(|| ego.estimate_into(black_box(out.points()), &mut velocity).is_ok())
    });
    group.bench_function("whole_chain", |b| {
        b.iter(|| {
            dsp.process(black_box(&frame), &mut out);
            ego.estimate_into(out.points(), &mut velocity).is_ok()
        })
    });
    group.finish();
}

/// The criterion group, in a private module: `criterion_group!` writes an undocumented `pub fn`.
mod group {
    criterion::criterion_group!(benches, super::bench_chain);
}
criterion_main!(group::benches);
