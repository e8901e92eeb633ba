//! Criterion bench of the whole DSP chain on one RadarTrack-profile frame: range FFT → range–Doppler →
//! CFAR → angle → Doppler ego-velocity fit (decoding is benchmarked in radar-hal).
//!
//! `dsp_process` and `whole_chain` use `RADARTRACK_DSP_THREADS` threads (default: `DspParams`'s);
//! `dsp_process_threads/1` and `/2` fix the count, so one run compares them.

#![allow(
    clippy::expect_used,
    clippy::panic,
    reason = "set-up on built-in scenes: a failure is a failed run"
)]

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_main};
use radar_hal::{
    AdcFrame, RadarConfig,
    sim::{Scene, SimRadar},
};
use radartrack_core::{DopplerEgo, DopplerParams, DspOutput, DspParams, DspPlan, EgoVelocity};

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

#[path = "common/cpu_time.rs"]
mod cpu_time;

use cpu_time::{process_cpu_ns, thread_cpu_ns};

/// The thread count of `dsp_process` and `whole_chain`: `RADARTRACK_DSP_THREADS` if set, else the
/// default of [`DspParams`].
fn threads_from_env() -> usize {
    std::env::var("RADARTRACK_DSP_THREADS").map_or_else(
        |_| DspParams::default().threads,
        |v| v.parse().expect("RADARTRACK_DSP_THREADS is a thread count"),
    )
}

fn plan(config: &RadarConfig, threads: usize) -> DspPlan {
    DspPlan::with_params(config, DspParams { threads, ..DspParams::default() })
        .expect("the RadarTrack profile is valid")
}

fn bench_chain(c: &mut Criterion) {
    let config = RadarConfig::radartrack();
    let frame = scene_frame(&config);
    let threads = threads_from_env();
    let mut dsp = plan(&config, threads);
    let mut out = DspOutput::new(&dsp);
    let mut ego = DopplerEgo::new(DopplerParams::default());
    let mut velocity = EgoVelocity::default();
    dsp.process(&frame, &mut out);
    assert!(
        ego.estimate_into(out.points(), &mut velocity).is_ok(),
        "the bench scene must yield a fit"
    );

    const CPU_FRAMES: u32 = 100;
    if let (Some(start_ns), Some(process_start_ns)) = (thread_cpu_ns(), process_cpu_ns()) {
        let wall = std::time::Instant::now();
        for _ in 0..CPU_FRAMES {
            dsp.process(black_box(&frame), &mut out);
            black_box(ego.estimate_into(out.points(), &mut velocity).is_ok());
        }
        let per_frame_ms = |start: u64, end: Option<u64>| {
            end.map_or(f64::NAN, |end| (end - start) as f64 / 1e6 / f64::from(CPU_FRAMES))
        };
        #[expect(
            clippy::print_stderr,
            reason = "the bench reports CPU time beside criterion's wall time"
        )]
        {
            eprintln!(
                "{FRAME_256X182X12}/whole_chain, {threads} DSP thread(s): {:.3} ms CPU per frame on the \
                 calling thread, {:.3} ms CPU in all threads (10 ms ticks), {:.3} ms wall ({} points)",
                per_frame_ms(start_ns, thread_cpu_ns()),
                per_frame_ms(process_start_ns, process_cpu_ns()),
                wall.elapsed().as_secs_f64() * 1e3 / f64::from(CPU_FRAMES),
                out.points().len()
            );
        }
    }

    let mut group = c.benchmark_group(FRAME_256X182X12);
    group.bench_function("dsp_process", |b| b.iter(|| dsp.process(black_box(&frame), &mut out)));
    for threads in [1, 2] {
        let mut dsp = plan(&config, threads);
        group.bench_with_input(
            BenchmarkId::new("dsp_process_threads", threads),
            &frame,
            |b, frame| {
                b.iter(|| dsp.process(black_box(frame), &mut out));
            },
        );
    }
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
