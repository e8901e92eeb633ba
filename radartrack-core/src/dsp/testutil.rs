//! Synthetic beat signals for the DSP tests (independent of `radar_hal::sim`).

use std::f64::consts::TAU;

use num_complex::Complex;
use radar_hal::{AdcFrame, RadarConfig, SPEED_OF_LIGHT_MPS};

use radar_hal::antenna::ELEMENT_SPACING_M;

/// One point reflector: range at the frame start, azimuth, radial velocity (receding positive) and
/// amplitude of its beat tone in ADC counts.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Reflector {
    pub(crate) range_m: f64,
    pub(crate) azimuth_rad: f64,
    pub(crate) radial_velocity_mps: f64,
    pub(crate) amplitude: f64,
}

fn tx_x(tx: u8) -> f64 {
    match tx {
        0 => 0.0,
        1 => 2.0,
        _ => 4.0,
    }
}

/// Fills a frame with the ideal beat signals of `reflectors` plus complex Gaussian noise of
/// `noise_std` counts per component, quantised to i16.
///
/// Chirp (l, s) starts at `config.chirp_start_s(l, s)`; the reflector is at r₀ + v·t then. Element
/// (tx, rx) sits at x = (x_tx + rx)·d; its round-trip delay is τ = (2r − x·sin θ)/c and the sample at
/// ADC time tₙ has phase 2π·f(tₙ)·τ with f(t) the instantaneous ramp frequency (the radar's convention).
pub(crate) fn synth_frame(
    config: &RadarConfig,
    reflectors: &[Reflector],
    noise_std: f64,
    seed: u64,
) -> AdcFrame {
    let layout = config.layout();
    let mut acc = vec![Complex::<f64>::default(); layout.sample_count()];
    let dt = 1.0 / config.sample_rate_hz;
    for refl in reflectors {
        for l in 0..layout.loops {
            for (s, &tx) in config.tx_of_slot.iter().enumerate() {
                let t0 = config.chirp_start_s(l, s);
                let r = refl.range_m + refl.radial_velocity_mps * t0;
                for (ri, &rx) in config.rx_channels.iter().enumerate() {
                    let x = (tx_x(tx) + f64::from(rx)) * ELEMENT_SPACING_M;
                    let tau = (2.0 * r - x * refl.azimuth_rad.sin()) / SPEED_OF_LIGHT_MPS;
                    let f_first =
                        config.start_freq_hz + config.slope_hz_per_s * config.adc_start_time_s;
                    let start = Complex::from_polar(refl.amplitude, TAU * f_first * tau);
                    let step = Complex::from_polar(1.0, TAU * config.slope_hz_per_s * tau * dt);
                    let off = layout.offset(l, s, ri);
                    let mut z = start;
                    for a in &mut acc[off..off + layout.samples] {
                        *a += z;
                        z *= step;
                    }
                }
            }
        }
    }
    let mut rng = Rng(seed);
    let mut frame = AdcFrame::new(layout);
    for (dst, a) in frame.samples_mut().iter_mut().zip(&acc) {
        let (nr, ni) = rng.gaussian_pair();
        let q = |v: f64| v.round().clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16;
        *dst = Complex::new(q(a.re + noise_std * nr), q(a.im + noise_std * ni));
    }
    frame
}

/// SplitMix64, for reproducible noise without a dependency.
pub(crate) struct Rng(pub(crate) u64);

impl Rng {
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    pub(crate) fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    pub(crate) fn gaussian_pair(&mut self) -> (f64, f64) {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        (r * (TAU * u2).cos(), r * (TAU * u2).sin())
    }
}
