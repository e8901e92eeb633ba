//! Frames transformed on worker threads ([`DspWorkers`]) against one thread ([`Pipeline::process`]):
//! the same estimates, points and labels to the bit, with the IQ correction at work, incomplete frames
//! among whole ones and a stream that starts again; a stop, a source error and a dead worker end the
//! run without hanging.

use num_complex::Complex;
use radar_hal::{AdcFrame, FrameLayout, FrameMeta, FrameSource as _};
use radartrack_core::{DspWorkers, Pipeline, Point, PointClass, SpeedEstimate, WorkerStopped};

use crate::worlds;

/// What one frame left: its estimate, points and labels.
type Seen = (SpeedEstimate, Vec<Point>, Vec<PointClass>);

/// Frames of `decel-iq` (IQ imbalance: the correction rewrites them) with frame 3 missing one loop
/// (repairable), frame 5 missing nine tenths (beyond repair), then the first three frames again as a
/// new stream (indices from 0: the IQ moments and the priors start again).
fn frames() -> (radar_hal::RadarConfig, Vec<(AdcFrame, FrameMeta)>) {
    let mut sim = worlds::radar("decel-iq", 2, 8);
    let config = sim.config().clone();
    let layout = config.layout();
    let mut out = Vec::new();
    let mut frame = AdcFrame::new(layout);
    while let Ok(meta) = sim.read_frame(&mut frame) {
        out.push((frame.clone(), meta));
    }
    let loop_samples = layout.slots * layout.rx * layout.samples;
    let bytes_per_sample = layout.frame_bytes() / layout.sample_count();
    let (frame3, meta3) = &mut out[3];
    frame3.samples_mut()[10 * loop_samples..11 * loop_samples].fill(Complex::new(0, 0));
    let lost = 10 * loop_samples * bytes_per_sample..11 * loop_samples * bytes_per_sample;
    meta3.zero_filled = std::iter::once(lost).collect();
    let (frame5, meta5) = &mut out[5];
    let kept = frame5.samples().len() / 10;
    frame5.samples_mut()[kept..].fill(Complex::new(0, 0));
    meta5.zero_filled = std::iter::once(kept * bytes_per_sample..layout.frame_bytes()).collect();
    let again: Vec<_> = out[..3].to_vec();
    out.extend(again);
    (config, out)
}

fn one_thread(config: &radar_hal::RadarConfig, frames: &[(AdcFrame, FrameMeta)]) -> Vec<Seen> {
    let mut pipeline = Pipeline::new(config).unwrap();
    frames
        .iter()
        .map(|(f, m)| {
            let e = pipeline.process(f, m);
            (e, pipeline.points().to_vec(), pipeline.labels().to_vec())
        })
        .collect()
}

fn on_workers(
    config: &radar_hal::RadarConfig,
    frames: &[(AdcFrame, FrameMeta)],
    workers: usize,
) -> Vec<Seen> {
    let mut pipeline = Pipeline::new(config).unwrap();
    let mut pool = DspWorkers::new(config, pipeline.dsp_params(), workers).unwrap();
    assert_eq!(pool.workers(), workers);
    let mut input = frames.iter().cloned();
    let mut seen = Vec::new();
    pool.run(
        &mut pipeline,
        || Ok::<_, WorkerStopped>(input.next()),
        |p, e, _, _| {
            seen.push((e.clone(), p.points().to_vec(), p.labels().to_vec()));
            Ok(true)
        },
    )
    .unwrap();
    seen
}

#[test]
fn frames_transformed_on_workers_give_the_estimates_points_and_labels_of_one_thread() {
    let (config, frames) = frames();
    let reference = one_thread(&config, &frames);
    assert_eq!(reference.len(), 11);
    // The case is not empty: estimates, a repaired frame, one beyond repair, a corrected receiver.
    assert!(reference.iter().filter(|s| s.0.phase_speed_mps.is_some()).count() >= 6);
    assert!(reference[3].0.phase_speed_mps.is_some() && !reference[3].0.complete);
    assert!(reference[5].0.doppler_speed_mps.is_none() && !reference[5].0.complete);
    for workers in [1, 2, 3] {
        let got = on_workers(&config, &frames, workers);
        assert_eq!(got.len(), reference.len(), "{workers} workers");
        for (i, (a, b)) in reference.iter().zip(&got).enumerate() {
            assert!(a == b, "{workers} workers, frame {i}: {:?} against {:?}", a.0, b.0);
        }
    }
}

#[test]
fn the_iq_correction_is_at_work_in_these_frames() {
    let (config, frames) = frames();
    let mut pipeline = Pipeline::new(&config).unwrap();
    pipeline.process(&frames[0].0, &frames[0].1);
    assert!(
        pipeline.iq_image_ratios().any(|w| w > radartrack_core::MIN_IMAGE_RATIO),
        "decel-iq's receivers are corrected: {:?}",
        pipeline.iq_image_ratios().collect::<Vec<_>>()
    );
}

#[test]
fn a_stop_from_each_ends_the_run_with_frames_still_in_flight() {
    let (config, frames) = frames();
    let mut pipeline = Pipeline::new(&config).unwrap();
    let mut pool = DspWorkers::new(&config, pipeline.dsp_params(), 2).unwrap();
    let mut input = frames[..3].iter().cloned();
    let mut taken = 0;
    pool.run(
        &mut pipeline,
        || Ok::<_, WorkerStopped>(input.next()),
        |_, _, _, _| {
            taken += 1;
            Ok(false)
        },
    )
    .unwrap();
    assert_eq!(taken, 1);
    // Two frames were still with the workers; dropping the pool ends and joins them.
    drop(pool);
}

#[derive(Debug, PartialEq)]
enum Failure {
    Source,
    Worker,
}

impl From<WorkerStopped> for Failure {
    fn from(_: WorkerStopped) -> Self {
        Self::Worker
    }
}

#[test]
fn a_source_error_ends_the_run_with_that_error() {
    let (config, frames) = frames();
    let mut pipeline = Pipeline::new(&config).unwrap();
    let mut pool = DspWorkers::new(&config, pipeline.dsp_params(), 2).unwrap();
    let mut input = frames[..4].iter().cloned();
    let mut estimates = 0;
    let result = pool.run(
        &mut pipeline,
        || input.next().map(Some).ok_or(Failure::Source),
        |_, _, _, _| {
            estimates += 1;
            Ok(true)
        },
    );
    assert_eq!(result, Err(Failure::Source));
    assert!(estimates <= 4);
}

#[test]
fn a_worker_that_dies_with_its_frame_is_an_error_not_a_hang() {
    let (config, frames) = frames();
    let mut pipeline = Pipeline::new(&config).unwrap();
    let mut pool = DspWorkers::new(&config, pipeline.dsp_params(), 2).unwrap();
    // A frame of another layout makes the worker's plan panic (the run never hands one in: it
    // goes to `Pipeline::process`, which says `layout_mismatch`).
    let layout = config.layout();
    let other = AdcFrame::new(FrameLayout { loops: layout.loops / 2, ..layout });
    pool.submit(other, frames[0].1.clone()).unwrap();
    assert_eq!(pool.finish(&mut pipeline).err(), Some(WorkerStopped));
    // The other worker still works.
    let (mut frame, meta) = frames[1].clone();
    pipeline.prepare(&mut frame, &meta);
    pool.submit(frame, meta).unwrap();
    let (estimate, _, _) = pool.finish(&mut pipeline).unwrap().unwrap();
    assert_eq!(estimate.frame, 1);
}
