//! Proof that the per-frame path does not allocate: every output buffer keeps its address and capacity
//! over frames of different content (a reallocation would move at least one of them).
//!
//! A counting `#[global_allocator]` needs `unsafe impl GlobalAlloc`, which the workspace forbids; this
//! is the equivalent check on the buffers the chain writes. The plan's own scratch (FFT scratch, Doppler
//! columns, detection list) is sized once in `DspPlan::new` and bounded by construction.

use radar_hal::{AdcFrame, Complex, RadarConfig};
use radartrack_core::{DopplerEgo, DopplerParams, DspOutput, DspPlan, EgoVelocity};

/// A frame with a few beat tones whose range, Doppler and angle change with `variant`.
fn tone_frame(config: &RadarConfig, variant: usize) -> AdcFrame {
    let layout = config.layout();
    let mut frame = AdcFrame::new(layout);
    let tones = [
        (20.3 + variant as f64, 0.05, 0.4),
        (61.7, -0.021 * variant as f64, -0.3),
        (140.2, 0.11, 0.9),
    ];
    for l in 0..layout.loops {
        for s in 0..layout.slots {
            for r in 0..layout.rx {
                let chirp = frame.chirp_mut(l, s, r);
                for (n, x) in chirp.iter_mut().enumerate() {
                    let mut z = Complex::new(0.0f64, 0.0);
                    for &(bin, cycles_per_loop, spatial) in &tones {
                        let phase = std::f64::consts::TAU
                            * (bin * n as f64 / layout.samples as f64
                                + cycles_per_loop * l as f64
                                + spatial * (s * layout.rx + r) as f64 / 8.0);
                        z += Complex::from_polar(500.0, phase);
                    }
                    *x = Complex::new(z.re.round() as i16, z.im.round() as i16);
                }
            }
        }
    }
    frame
}

#[test]
fn processing_frames_keeps_every_buffer_in_place() {
    let config = RadarConfig::radartrack();
    let frames: Vec<AdcFrame> = (0..4).map(|v| tone_frame(&config, v)).collect();
    let mut dsp = DspPlan::new(&config).unwrap();
    let mut out = DspOutput::new(&dsp);
    let mut ego = DopplerEgo::new(DopplerParams::default());
    let mut velocity = EgoVelocity {
        inliers: Vec::with_capacity(1024),
        outliers: Vec::with_capacity(1024),
        ..Default::default()
    };
    let addresses = |out: &DspOutput, v: &EgoVelocity| {
        [
            out.range_cube().as_slice().as_ptr() as usize,
            out.power_map().as_ptr() as usize,
            out.range_profile().as_ptr() as usize,
            out.points().as_ptr() as usize,
            v.inliers.as_ptr() as usize,
            v.outliers.as_ptr() as usize,
        ]
    };
    dsp.process(&frames[0], &mut out);
    let _ = ego.estimate_into(out.points(), &mut velocity);
    let before = addresses(&out, &velocity);
    let capacities = (velocity.inliers.capacity(), velocity.outliers.capacity());
    let mut point_counts = Vec::new();
    for frame in frames.iter().cycle().take(8) {
        dsp.process(frame, &mut out);
        let _ = ego.estimate_into(out.points(), &mut velocity);
        point_counts.push(out.points().len());
        assert_eq!(addresses(&out, &velocity), before);
        assert_eq!((velocity.inliers.capacity(), velocity.outliers.capacity()), capacities);
    }
    // The frames really differ and really produce points, so the buffers were rewritten.
    assert!(point_counts.iter().all(|&n| n >= 3), "{point_counts:?}");
}
