//! The complex range spectrum at the few bins the phase estimator needs.
//!
//! Why a full FFT rather than a direct DFT at the wanted bins: a direct windowed DFT costs 256 complex
//! multiply–adds per bin and chirp, so it only wins below about five bins, while the estimator follows
//! ten to twenty reflectors; a 256-point rustfft (SIMD) per chirp costs about as much as five such bins.
//!
//! # Normalisation, window, bin order, units
//!
//! Each chirp's 256 `i16` samples are multiplied by a **symmetric** Hann window
//! `w[n] = ½ − ½·cos(2πn/(N−1))` and transformed by an unnormalised forward FFT
//! `X[k] = Σ w[n]·x[n]·e^{−j2πkn/N}` (ADC counts; coherent window gain `Σw = (N−1)/2`). With complex
//! baseband sampling, bin `k` (0 … N−1) is range `k·Δr` (`Δr = RadarConfig::range_resolution_m`).
//! Because the window is symmetric about `(N−1)/2`, the phase of a reflector at any bin inside its main
//! lobe is `φ₀ + 4π·r/λ` with λ the wavelength at the centre of the sampled band
//! (`RadarConfig::wavelength_m`): range migration inside a frame moves the peak but keeps that slope.

use std::sync::Arc;

use num_complex::Complex;
use radar_hal::{AdcFrame, FrameLayout};
use rustfft::{Fft, FftPlanner};

/// Where the range spectra come from.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Source<'a> {
    /// Transform the ADC samples here.
    Adc(&'a AdcFrame),
    /// A range-FFT cube computed elsewhere, in the frame's order loop → slot → RX → bin.
    RangeFft(&'a [Complex<f32>]),
}

/// A planned per-loop range transform with its buffers, allocated once.
pub(crate) struct RangeSpectrum {
    layout: FrameLayout,
    fft: Arc<dyn Fft<f32>>,
    window: Vec<f32>,
    /// One loop: every chirp slot × RX, `samples` bins each (virtual antenna `slot·rx + rx_idx`).
    loop_buf: Vec<Complex<f32>>,
    scratch: Vec<Complex<f32>>,
    /// Mean power per bin over the profile loops and all virtual antennas.
    profile: Vec<f64>,
}

impl std::fmt::Debug for RangeSpectrum {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RangeSpectrum").field("layout", &self.layout).finish_non_exhaustive()
    }
}

impl RangeSpectrum {
    pub(crate) fn new(layout: FrameLayout) -> Self {
        let n = layout.samples;
        let fft = FftPlanner::<f32>::new().plan_fft_forward(n);
        let denom = (n.max(2) - 1) as f64;
        let window = (0..n)
            .map(|i| (0.5 - 0.5 * (std::f64::consts::TAU * i as f64 / denom).cos()) as f32)
            .collect();
        let scratch = vec![Complex::new(0.0, 0.0); fft.get_inplace_scratch_len()];
        Self {
            layout,
            fft,
            window,
            loop_buf: vec![Complex::new(0.0, 0.0); layout.slots * layout.rx * n],
            scratch,
            profile: vec![0.0; n],
        }
    }

    /// Windows and transforms every chirp of loop `loop_idx` into `loop_buf`.
    fn transform_loop(&mut self, frame: &AdcFrame, loop_idx: usize) {
        let n = self.layout.samples;
        let start = self.layout.offset(loop_idx, 0, 0);
        let raw = &frame.samples()[start..start + self.loop_buf.len()];
        for (chirp_out, chirp_in) in self.loop_buf.chunks_exact_mut(n).zip(raw.chunks_exact(n)) {
            for ((out, &x), &w) in chirp_out.iter_mut().zip(chirp_in).zip(&self.window) {
                *out = Complex::new(f32::from(x.re) * w, f32::from(x.im) * w);
            }
        }
        self.fft.process_with_scratch(&mut self.loop_buf, &mut self.scratch);
    }

    /// The spectra of loop `loop_idx`: transformed from the ADC samples into `loop_buf`, or borrowed
    /// from a precomputed range-FFT cube.
    fn loop_spectra<'a>(&'a mut self, source: Source<'a>, loop_idx: usize) -> &'a [Complex<f32>] {
        match source {
            Source::Adc(frame) => {
                self.transform_loop(frame, loop_idx);
                &self.loop_buf
            }
            Source::RangeFft(cube) => {
                let start = self.layout.offset(loop_idx, 0, 0);
                &cube[start..start + self.loop_buf.len()]
            }
        }
    }

    /// The mean power per bin over `loops` (all virtual antennas), arbitrary units (counts²).
    pub(crate) fn profile(&mut self, source: Source<'_>, loops: &[usize]) -> &[f64] {
        let n = self.layout.samples;
        let mut profile = std::mem::take(&mut self.profile);
        profile.fill(0.0);
        for &loop_idx in loops {
            for chirp in self.loop_spectra(source, loop_idx).chunks_exact(n) {
                for (p, z) in profile.iter_mut().zip(chirp) {
                    *p += f64::from(z.norm_sqr());
                }
            }
        }
        self.profile = profile;
        let count = (loops.len() * self.layout.slots * self.layout.rx).max(1) as f64;
        self.profile.iter_mut().for_each(|p| *p /= count);
        &self.profile
    }

    /// The spectrum at `bins` on loops `first_loop..end_loop` and every virtual antenna, written to
    /// `series` in the order bin → virtual antenna → loop (stride: the frame's loop count; the first
    /// `end_loop − first_loop` entries of each series are filled).
    ///
    /// # Panics
    ///
    /// If `series` is shorter than `bins.len() × antennas × loops`, a bin is outside the spectrum, or
    /// the loop range is empty or outside the frame.
    #[cfg(test)]
    pub(crate) fn extract(
        &mut self,
        source: Source<'_>,
        bins: &[usize],
        (first_loop, end_loop): (usize, usize),
        series: &mut [Complex<f32>],
    ) {
        self.extract_following(source, bins, &[], (first_loop, end_loop), series);
    }

    /// As `extract` (the test-only form without migration), following each reflector through range migration: with a
    /// `migration` entry `(range at the frame start in bins, drift in bins per loop)` for bin `i` whose
    /// drift over the loops reaches half a bin, loop `l` reads the bin nearest the reflector's range at
    /// that loop, and the bin change's phase (`2π·Δk·c/N` for a window symmetric about `c = (N−1)/2`) is
    /// removed, so the series' phase stays `φ₀ + 4π·r(t)/λ` while the reflector crosses bins. Bins
    /// without an entry, or drifting less, are read where they are.
    pub(crate) fn extract_following(
        &mut self,
        source: Source<'_>,
        bins: &[usize],
        migration: &[(f64, f64)],
        (first_loop, end_loop): (usize, usize),
        series: &mut [Complex<f32>],
    ) {
        let n = self.layout.samples;
        let loops = self.layout.loops;
        let antennas = self.layout.slots * self.layout.rx;
        assert!(series.len() >= bins.len() * antennas * loops, "series buffer too short");
        assert!(first_loop < end_loop && end_loop <= loops, "loop range outside the frame");
        let span = (end_loop - first_loop) as f64;
        let centre = (n as f64 - 1.0) / 2.0;
        for loop_idx in first_loop..end_loop {
            let spectra = self.loop_spectra(source, loop_idx);
            for (bin_idx, &bin) in bins.iter().enumerate() {
                let (read, rotate) = match migration.get(bin_idx) {
                    Some(&(start, drift)) if (drift * span).abs() >= 0.5 => {
                        let at = (start + drift * loop_idx as f64).round();
                        let at = at.clamp(1.0, (n - 2) as f64) as usize;
                        let dk = at as f64 - bin as f64;
                        let angle = std::f64::consts::TAU * dk * centre / n as f64;
                        (at, Some(Complex::from_polar(1.0f32, angle as f32)))
                    }
                    _ => (bin, None),
                };
                for antenna_idx in 0..antennas {
                    let z = spectra[antenna_idx * n + read];
                    series[(bin_idx * antennas + antenna_idx) * loops + loop_idx - first_loop] =
                        rotate.map_or(z, |r| z * r);
                }
            }
        }
    }

    #[cfg(test)]
    pub(crate) fn buffer_fingerprint(&self) -> [(usize, usize); 3] {
        [
            (self.loop_buf.as_ptr() as usize, self.loop_buf.capacity()),
            (self.scratch.as_ptr() as usize, self.scratch.capacity()),
            (self.profile.as_ptr() as usize, self.profile.capacity()),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The spectrum at a bin equals a naive windowed DFT of the same chirp.
    #[test]
    fn extract_matches_naive_dft() {
        let layout = FrameLayout { loops: 3, slots: 2, rx: 2, samples: 64 };
        let mut frame = AdcFrame::new(layout);
        for (i, s) in frame.samples_mut().iter_mut().enumerate() {
            let phase = 0.37 * i as f64 + 0.001 * (i * i) as f64;
            *s = Complex::new((1000.0 * phase.cos()) as i16, (1000.0 * phase.sin()) as i16);
        }
        let mut spectrum = RangeSpectrum::new(layout);
        let bins = [3usize, 17];
        let mut series = vec![Complex::new(0.0f32, 0.0); bins.len() * 4 * 3];
        spectrum.extract(Source::Adc(&frame), &bins, (0, 3), &mut series);
        for (bin_idx, &bin) in bins.iter().enumerate() {
            for antenna_idx in 0..4 {
                for loop_idx in 0..3 {
                    let chirp = frame.chirp(loop_idx, antenna_idx / 2, antenna_idx % 2);
                    let naive: Complex<f64> = chirp
                        .iter()
                        .enumerate()
                        .map(|(n, x)| {
                            let w = 0.5 - 0.5 * (std::f64::consts::TAU * n as f64 / 63.0).cos();
                            let arg = -std::f64::consts::TAU * (bin * n) as f64 / 64.0;
                            Complex::new(f64::from(x.re), f64::from(x.im))
                                * w
                                * Complex::from_polar(1.0, arg)
                        })
                        .sum();
                    let got = series[(bin_idx * 4 + antenna_idx) * 3 + loop_idx];
                    let got = Complex::new(f64::from(got.re), f64::from(got.im));
                    assert!(
                        (got - naive).norm() < 1e-3 * naive.norm().max(1.0),
                        "{got} vs {naive}"
                    );
                }
            }
        }
    }
}
