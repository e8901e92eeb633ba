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
    /// `[Σ dr², Σ di², Σ dr·di]` per RX of the last frame (see [`difference_moments`]).
    moments: Vec<[f64; 3]>,
    corrected: AdcFrame,
}

impl IqCorrector {
    pub(crate) fn new(frame: &AdcFrame) -> Self {
        let rx = frame.layout().rx;
        Self {
            ratios: vec![Complex::new(0.0, 0.0); rx],
            moments: vec![[0.0; 3]; rx],
            corrected: frame.clone(),
        }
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
        // Σ dr², Σ di², Σ dr·di per RX over every chirp's first differences.
        self.moments.fill([0.0; 3]);
        for (c, chirp) in frame.samples().chunks_exact(layout.samples.max(1)).enumerate() {
            let m = difference_moments(chirp);
            for (acc, v) in self.moments[c % layout.rx].iter_mut().zip(m) {
                *acc += v;
            }
        }
        for (rx, &[a, b, cross]) in self.moments.iter().enumerate() {
            // E[d²] = Σ(dr² − di²) + 2i·Σ dr·di, E[|d|²] = Σ(dr² + di²).
            let (s2, p) = (Complex::new(a - b, 2.0 * cross), a + b);
            let c = if p > 0.0 { s2 / p } else { Complex::new(0.0, 0.0) };
            // The small root of c = 2w/(1 + |w|²).
            let w = c / (1.0 + (1.0 - c.norm_sqr()).max(0.0).sqrt());
            self.ratios[rx] = if w.norm().is_finite() { w } else { Complex::new(0.0, 0.0) };
            any |= self.ratios[rx].norm() > MIN_IMAGE_RATIO;
        }
        if !any {
            return frame;
        }
        let chirps = self.corrected.samples_mut().chunks_exact_mut(layout.samples.max(1));
        for (c, (dst, src)) in
            chirps.zip(frame.samples().chunks_exact(layout.samples.max(1))).enumerate()
        {
            let w = self.ratios[c % layout.rx];
            for (o, y) in dst.iter_mut().zip(src) {
                let y = Complex::new(f64::from(y.re), f64::from(y.im));
                let z = y - w * y.conj();
                *o = Complex::new(quantize(z.re), quantize(z.im));
            }
        }
        &self.corrected
    }
}

/// `[Σ dr², Σ di², Σ dr·di]` over the first differences `d[n] = y[n+1] − y[n]` of one chirp.
///
/// Every term is an integer of magnitude below 2³², so while an RX's sums stay below 2⁵³ (always for
/// fewer than 2²⁰ sample pairs per RX and frame; the RadarTrack profile has 139,000) every f64 addition
/// is exact and the sums do not depend on the order of the additions: they are split over independent
/// lanes, which the compiler vectorises, and give the same bits as one running sum in sample order.
fn difference_moments(chirp: &[Complex<i16>]) -> [f64; 3] {
    const LANES: usize = 4;
    let (mut a, mut b, mut c) = ([0.0f64; LANES], [0.0f64; LANES], [0.0f64; LANES]);
    let (head, rest) = chirp.split_at(1.min(chirp.len()));
    let Some(first) = head.first() else { return [0.0; 3] };
    let mut prev = (f64::from(first.re), f64::from(first.im));
    let mut blocks = rest.chunks_exact(LANES);
    for block in &mut blocks {
        let mut re = [0.0f64; LANES + 1];
        let mut im = [0.0f64; LANES + 1];
        (re[0], im[0]) = prev;
        for (k, y) in block.iter().enumerate() {
            re[k + 1] = f64::from(y.re);
            im[k + 1] = f64::from(y.im);
        }
        for k in 0..LANES {
            let (dr, di) = (re[k + 1] - re[k], im[k + 1] - im[k]);
            a[k] += dr * dr;
            b[k] += di * di;
            c[k] += dr * di;
        }
        prev = (re[LANES], im[LANES]);
    }
    for y in blocks.remainder() {
        let (re, im) = (f64::from(y.re), f64::from(y.im));
        let (dr, di) = (re - prev.0, im - prev.1);
        a[0] += dr * dr;
        b[0] += di * di;
        c[0] += dr * di;
        prev = (re, im);
    }
    [a.iter().sum(), b.iter().sum(), c.iter().sum()]
}

/// `v` rounded half away from zero and saturated to `i16`, NaN to 0: the same as
/// `v.round().clamp(-32768.0, 32767.0) as i16`, without the library call `round` needs on a CPU
/// without SSE4.1 (the x86-64 baseline), where it cost more than the rest of the correction.
fn quantize(v: f64) -> i16 {
    // Clamping before rounding gives the same result: both ends are integers.
    let v = v.clamp(f64::from(i16::MIN), f64::from(i16::MAX));
    let t = v as i32; // towards zero; NaN gives 0
    let frac = v - f64::from(t);
    let r = t + i32::from(frac >= 0.5) - i32::from(frac <= -0.5);
    r as i16
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantize_is_round_then_saturate() {
        let reference = |v: f64| v.round().clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16;
        let mut values = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            0.499_999_999_999_999_94,
            -0.499_999_999_999_999_94,
            1.5,
            -1.5,
            2.5,
            -2.5,
            32_766.5,
            32_767.499_999,
            32_767.5,
            32_768.0,
            -32_768.5,
            -32_767.5,
            -32_769.0,
            1e300,
            -1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::MIN_POSITIVE,
        ];
        // A sweep in steps of 1/64 (exact halves among them) and odd fractions.
        values.extend((-2_200_000..2_200_000).map(|k| f64::from(k) / 64.0));
        values.extend((-40_000..40_000).map(|k| f64::from(k) * 0.823_456_7));
        for v in values {
            assert_eq!(quantize(v), reference(v), "{v}");
        }
    }

    #[test]
    fn difference_moments_equal_one_running_sum_in_sample_order() {
        let reference = |chirp: &[Complex<i16>]| {
            let mut m = [0.0f64; 3];
            for pair in chirp.windows(2) {
                let dr = f64::from(pair[1].re) - f64::from(pair[0].re);
                let di = f64::from(pair[1].im) - f64::from(pair[0].im);
                m[0] += dr * dr;
                m[1] += di * di;
                m[2] += dr * di;
            }
            m
        };
        // A xorshift sequence, full-scale values and the extremes back to back, every length up to 21
        // (each remainder of the 4-sample blocks) and a whole chirp.
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 48) as u16 as i16
        };
        let mut chirps: Vec<Vec<Complex<i16>>> =
            (0..=21).map(|n| (0..n).map(|_| Complex::new(next(), next())).collect()).collect();
        chirps.push((0..256).map(|_| Complex::new(next(), next())).collect());
        chirps.push(
            (0..37)
                .map(|k| {
                    if k % 2 == 0 {
                        Complex::new(i16::MIN, i16::MAX)
                    } else {
                        Complex::new(i16::MAX, i16::MIN)
                    }
                })
                .collect(),
        );
        for chirp in &chirps {
            assert_eq!(
                difference_moments(chirp).map(f64::to_bits),
                reference(chirp).map(f64::to_bits),
                "{} samples",
                chirp.len()
            );
        }
    }
}
