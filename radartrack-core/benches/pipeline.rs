//! Criterion bench of the whole per-frame pipeline (DSP → Doppler fit → phase estimate) on consecutive
//! RadarTrack-profile frames of the simulated `corridor` scene, plus CPU time per frame on the calling
//! thread and across all threads (the build machine is shared, so wall-clock figures include waiting for a
//! core). `RADARTRACK_DSP_THREADS` sets the DSP's thread count (default: `DspParams::default`).

#![allow(
    clippy::expect_used,
    clippy::panic,
    reason = "set-up on built-in scenes: a failure is a failed run"
)]

use std::hint::black_box;

use criterion::{Criterion, criterion_main};
use radar_hal::{
    AdcFrame, FrameMeta, RadarConfig,
    sim::{Scene, SimRadar},
};
use radartrack_core::{Pipeline, PipelineOptions};

/// 256 samples × 182 loops × 12 virtual antennas (3 TX × 4 RX): the RadarTrack profile.
const FRAME_256X182X12: &str = "FRAME_256x182x12";
/// Frames cycled through, so the phase estimator's tracking sees a moving scene.
const FRAMES: u64 = 8;

#[path = "common/cpu_time.rs"]
mod cpu_time;

use cpu_time::{process_cpu_ns, thread_cpu_ns};

fn bench_pipeline(c: &mut Criterion) {
    let config = RadarConfig::radartrack();
    let mut sim = SimRadar::new(config.clone(), Scene::builtin("corridor").expect("built-in"), 7)
        .expect("valid");
    let frames: Vec<(AdcFrame, FrameMeta)> = (0..FRAMES)
        .map(|i| {
            let mut f = AdcFrame::new(config.layout());
            sim.synthesize(i, &mut f);
            (
                f,
                FrameMeta {
                    index: i,
                    timestamp_s: i as f64 * config.frame_period_s,
                    zero_filled: vec![],
                },
            )
        })
        .collect();
    let mut options = PipelineOptions::default();
    if let Ok(threads) = std::env::var("RADARTRACK_DSP_THREADS") {
        options.dsp.threads = threads.parse().expect("RADARTRACK_DSP_THREADS is a thread count");
    }
    let threads = options.dsp.threads;
    let mut pipeline = Pipeline::with_options(&config, options).expect("valid");
    assert!(
        pipeline.process(&frames[0].0, &frames[0].1).phase_speed_mps.is_some(),
        "the bench scene gives a phase speed"
    );
    let mut i = 0usize;
    if let (Some(start), Some(process_start)) = (thread_cpu_ns(), process_cpu_ns()) {
        let n = 200;
        for _ in 0..n {
            let (f, m) = &frames[i % frames.len()];
            black_box(pipeline.process(black_box(f), m));
            i += 1;
        }
        let cpu_ms = thread_cpu_ns().map_or(f64::NAN, |end| (end - start) as f64 / 1e6);
        let all_ms = process_cpu_ns().map_or(f64::NAN, |end| (end - process_start) as f64 / 1e6);
        #[expect(clippy::print_stderr, reason = "a bench reports its CPU-time figure")]
        {
            eprintln!(
                "pipeline/{FRAME_256X182X12}, {threads} DSP thread(s): {:.2} ms of CPU per frame on the calling thread, {:.2} ms across all threads, over {n} frames",
                cpu_ms / f64::from(n),
                all_ms / f64::from(n)
            );
        }
    }
    c.bench_function(&format!("pipeline/{FRAME_256X182X12}"), |b| {
        b.iter(|| {
            let (f, m) = &frames[i % frames.len()];
            i += 1;
            black_box(pipeline.process(black_box(f), m))
        });
    });
}

fn benches() {
    let mut c = Criterion::default().configure_from_args();
    bench_pipeline(&mut c);
}

criterion_main!(benches);
