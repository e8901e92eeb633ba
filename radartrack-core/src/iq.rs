//! Blind IQ-imbalance correction per RX, from the frame's own second-order statistics.
//!
//! An RX whose I and Q paths differ in gain and phase receives `y = μ·x + ν·conj(x)`
//! (`reference/receiver-impairments.md`): every reflector gets an image at the negated beat frequency
//! (bin `N − k`), with negated Doppler and mirrored azimuth — a rigid "static" set whose fit is the
//! platform's velocity with its forward part reversed — and the images of near reflectors fall on far
//! ones and bend their phases. The ideal beat signal is circular (`E[x²] = 0`: tones at non-zero
//! frequency and receiver noise), so `E[y²] / E[|y|²] = 2w / (1 + |w|²)` with `w = ν/μ*`, and
//! `z = y − w·conj(y) = (μ − w·ν*)·x` removes the image.
//!
//! The statistics are taken on the first difference along fast time of each chirp, `y[n+1] − y[n]`
//! (the imbalance commutes with it): that removes the DC offset and suppresses the TX→RX leakage, a
//! near-zero-frequency tone that is not circular over one chirp, by about 33 dB, while reflectors keep
//! their weight. A frame is corrected only when some RX's `|w|` exceeds [`MIN_IMAGE_RATIO`], so a
//! balanced receiver's frames pass bit for bit.

use num_complex::Complex;
use radar_hal::AdcFrame;

/// Image-to-signal amplitude ratio `|w|` below which no correction is made: −46 dB (a real xWR18xx
/// has about −33 dB; noise alone puts the estimate near 0.001 on the RadarTrack profile's frames).
pub const MIN_IMAGE_RATIO: f64 = 0.005;

/// Per-RX image ratios and the corrected frame.
#[derive(Debug, Clone)]
pub(crate) struct IqCorrector {
    ratios: Vec<Complex<f64>>,
    corrected: AdcFrame,
}

impl IqCorrector {
    pub(crate) fn new(frame: &AdcFrame) -> Self {
        Self { ratios: vec![Complex::new(0.0, 0.0); frame.layout().rx], corrected: frame.clone() }
    }

    /// The last frame's estimated `w = ν/μ*` per RX.
    pub(crate) fn ratios(&self) -> &[Complex<f64>] {
        &self.ratios
    }

    /// Estimates the imbalance of `frame`; returns the corrected frame when any RX needs it.
    pub(crate) fn correct<'a>(&'a mut self, frame: &'a AdcFrame) -> &'a AdcFrame {
        let layout = frame.layout();
        if self.corrected.layout() != layout {
            return frame;
        }
        let mut any = false;
        for rx in 0..layout.rx {
            let (mut s2, mut p) = (Complex::new(0.0f64, 0.0), 0.0f64);
            for l in 0..layout.loops {
                for s in 0..layout.slots {
                    let chirp = frame.chirp(l, s, rx);
                    for pair in chirp.windows(2) {
                        let d = Complex::new(
                            f64::from(pair[1].re) - f64::from(pair[0].re),
                            f64::from(pair[1].im) - f64::from(pair[0].im),
                        );
                        s2 += d * d;
                        p += d.norm_sqr();
                    }
                }
            }
            let c = if p > 0.0 { s2 / p } else { Complex::new(0.0, 0.0) };
            // The small root of c = 2w/(1 + |w|²).
            let w = c / (1.0 + (1.0 - c.norm_sqr()).max(0.0).sqrt());
            self.ratios[rx] = if w.norm().is_finite() { w } else { Complex::new(0.0, 0.0) };
            any |= self.ratios[rx].norm() > MIN_IMAGE_RATIO;
        }
        if !any {
            return frame;
        }
        for l in 0..layout.loops {
            for s in 0..layout.slots {
                for rx in 0..layout.rx {
                    let w = self.ratios[rx];
                    let src = frame.chirp(l, s, rx);
                    let dst = self.corrected.chirp_mut(l, s, rx);
                    for (o, y) in dst.iter_mut().zip(src) {
                        let y = Complex::new(f64::from(y.re), f64::from(y.im));
                        let z = y - w * y.conj();
                        *o = Complex::new(quantize(z.re), quantize(z.im));
                    }
                }
            }
        }
        &self.corrected
    }
}

fn quantize(v: f64) -> i16 {
    v.round().clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16
}
