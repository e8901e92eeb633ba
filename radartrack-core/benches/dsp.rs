//! Criterion bench of the whole DSP chain on one RadarTrack-profile frame: range FFT → range–Doppler →
//! CFAR → angle → Doppler ego-velocity fit (decoding is benchmarked in radar-hal).

use std::{f64::consts::TAU, hint::black_box};

use criterion::{Criterion, criterion_main};
use radar_hal::{AdcFrame, Complex, RadarConfig, SPEED_OF_LIGHT_MPS};
use radartrack_core::{DopplerEgo, DopplerParams, DspOutput, DspPlan, EgoVelocity};

/// 256 samples × 182 loops × 12 virtual antennas (3 TX × 4 RX): the RadarTrack profile.
const FRAME_256X182X12: &str = "FRAME_256x182x12";

/// A frame of a static scene (30 reflectors) seen from a radar moving at 0.8 m/s forward, plus two
/// movers and noise, so CFAR, angle and fit do realistic work.
fn scene_frame(config: &RadarConfig) -> AdcFrame {
    let layout = config.layout();
    let mut acc = vec![Complex::<f64>::default(); layout.sample_count()];
    let d = SPEED_OF_LIGHT_MPS / 77e9 / 2.0;
    let mut reflectors = Vec::new();
    for i in 0..32 {
        let az = (-50.0 + 100.0 * f64::from(i) / 31.0).to_radians();
        let range = 1.0 + 0.29 * f64::from(i);
        let v = if i % 16 == 5 { 1.3 } else { -0.8 * az.cos() };
        reflectors.push((range, az, v, 200.0));
    }
    let f_first = config.start_freq_hz + config.slope_hz_per_s * config.adc_start_time_s;
    for &(range, az, v, amp) in &reflectors {
        for l in 0..layout.loops {
            for (s, &tx) in config.tx_of_slot.iter().enumerate() {
                let r = range + v * config.chirp_start_s(l, s);
                let tx_x = [0.0, 2.0, 4.0][usize::from(tx)];
                for (ri, &rx) in config.rx_channels.iter().enumerate() {
                    let tau =
                        (2.0 * r - (tx_x + f64::from(rx)) * d * f64::sin(az)) / SPEED_OF_LIGHT_MPS;
                    let step = Complex::from_polar(
                        1.0,
                        TAU * config.slope_hz_per_s * tau / config.sample_rate_hz,
                    );
                    let mut z = Complex::from_polar(amp, TAU * f_first * tau);
                    let off = layout.offset(l, s, ri);
                    for a in &mut acc[off..off + layout.samples] {
                        *a += z;
                        z *= step;
                    }
                }
            }
        }
    }
    let mut frame = AdcFrame::new(layout);
    let mut state = 0x5EEDu64;
    for (dst, a) in frame.samples_mut().iter_mut().zip(&acc) {
        state =
            state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        let n = ((state >> 40) as f64 / f64::from(1u32 << 24) - 0.5) * 40.0;
        *dst = Complex::new((a.re + n).round() as i16, (a.im - n).round() as i16);
    }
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
