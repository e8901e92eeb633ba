//! Window functions and the sub-bin peak interpolators that match them.

/// Coherent gain of the periodic Hann window (the mean of its coefficients), exactly 1/2.
pub const HANN_COHERENT_GAIN: f64 = 0.5;

/// The periodic (DFT-even) Hann window of length `len`, w(n) = ½ − ½·cos(2πn/len), scaled by `scale`.
///
/// The periodic form (not the symmetric one, which divides by len − 1) makes the spectrum of a windowed
/// tone exactly three shifted Dirichlet kernels, which is what [`hann_peak_offset`] inverts.
pub(super) fn hann_periodic(len: usize, scale: f64) -> Vec<f32> {
    (0..len)
        .map(|n| {
            let w = 0.5 - 0.5 * (std::f64::consts::TAU * n as f64 / len as f64).cos();
            (w * scale) as f32
        })
        .collect()
}

/// Sub-bin offset of a tone from the peak bin, from the magnitudes of a Hann-windowed spectrum
/// (Grandke's interpolator), in bins within [−½, ½].
///
/// `left`, `peak`, `right` are the **magnitudes** (not powers) at bins k − 1, k, k + 1, with `peak` the
/// largest. For a single tone at k + δ the larger neighbour over the peak is α = (1 + |δ|)/(2 − |δ|), so
/// |δ| = (2α − 1)/(α + 1), exactly (up to the leakage of the negative-frequency image). The
/// non-coherent sum of several antennas keeps this shape, since each antenna sees the same tone.
pub(crate) fn hann_peak_offset(left: f64, peak: f64, right: f64) -> f64 {
    if peak.is_nan() || peak <= 0.0 {
        return 0.0;
    }
    let (neighbour, sign) = if right >= left { (right, 1.0) } else { (left, -1.0) };
    let alpha = (neighbour / peak).clamp(0.0, 1.0);
    let delta = ((2.0 * alpha - 1.0) / (alpha + 1.0)).clamp(0.0, 0.5);
    sign * delta
}

/// The sub-bin interpolator of a periodic Hann window of `window_len` points zero-padded to an FFT
/// of `fft_len` ≥ `window_len` points: Grandke's [`hann_peak_offset`] generalised, exact for one tone.
///
/// A tone at bin k + δ gives magnitudes |W(δ/L)| at the peak and |W((1 − |δ|)/L)| at the larger
/// neighbour, W the window's DTFT and L = `fft_len`; within the main lobe (±2/`window_len` cycles)
/// their ratio grows monotonically with |δ| ∈ [0, ½]. It is tabulated once at [`Self::TABLE`] + 1
/// offsets and inverted by a table search and two regula-falsi steps on the exact ratio. With no
/// padding this is Grandke's closed form, which is used then.
#[derive(Debug, Clone)]
pub(super) struct HannInterpolator {
    window_len: usize,
    fft_len: usize,
    /// ratio(i / (2·TABLE)) for i in 0..=TABLE; empty without padding.
    ratios: Vec<f64>,
}

impl HannInterpolator {
    /// Intervals of the ratio table over δ ∈ [0, ½].
    const TABLE: usize = 256;

    /// For a window of `window_len` points in an FFT of `fft_len` ≥ `window_len` points.
    pub(super) fn new(window_len: usize, fft_len: usize) -> Self {
        let mut interp = Self { window_len, fft_len: fft_len.max(window_len), ratios: Vec::new() };
        if interp.fft_len != window_len {
            interp.ratios = (0..=Self::TABLE)
                .map(|i| interp.ratio(i as f64 / (2 * Self::TABLE) as f64))
                .collect();
        }
        interp
    }

    /// |W((1 − δ)/L)| / |W(δ/L)|: the larger neighbour over the peak for a tone δ bins off it.
    fn ratio(&self, delta: f64) -> f64 {
        let l = self.fft_len as f64;
        hann_dtft_magnitude(self.window_len, (1.0 - delta) / l)
            / hann_dtft_magnitude(self.window_len, delta / l)
    }

    /// Sub-bin offset of a tone from the peak bin, in bins of the FFT within [−½, ½], from the
    /// magnitudes at bins k − 1, k, k + 1 (`peak` the largest).
    pub(super) fn peak_offset(&self, left: f64, peak: f64, right: f64) -> f64 {
        let (Some(&first), Some(&last)) = (self.ratios.first(), self.ratios.last()) else {
            return hann_peak_offset(left, peak, right);
        };
        if peak.is_nan() || peak <= 0.0 {
            return 0.0;
        }
        let (neighbour, sign) = if right >= left { (right, 1.0) } else { (left, -1.0) };
        let alpha = (neighbour / peak).clamp(0.0, 1.0);
        if alpha.is_nan() || alpha <= first {
            return 0.0;
        }
        if alpha >= last {
            return sign * 0.5;
        }
        // ratios[i] < alpha ≤ ratios[i + 1].
        let i = self.ratios.partition_point(|&r| r < alpha).clamp(1, Self::TABLE) - 1;
        let step = 0.5 / Self::TABLE as f64;
        let (mut lo, mut hi) = (i as f64 * step, (i + 1) as f64 * step);
        let (mut r_lo, mut r_hi) = (self.ratios[i], self.ratios[i + 1]);
        let secant = |lo: f64, hi: f64, r_lo: f64, r_hi: f64| {
            if r_hi > r_lo { lo + (alpha - r_lo) * (hi - lo) / (r_hi - r_lo) } else { lo }
        };
        for _ in 0..2 {
            let mid = secant(lo, hi, r_lo, r_hi);
            let r_mid = self.ratio(mid);
            if r_mid < alpha {
                (lo, r_lo) = (mid, r_mid);
            } else {
                (hi, r_hi) = (mid, r_mid);
            }
        }
        sign * secant(lo, hi, r_lo, r_hi)
    }
}

/// |W(f)| of the periodic Hann window of `len` points at `f` cycles per sample:
/// W = ½·D(f) − ¼·D(f − 1/len) − ¼·D(f + 1/len), D the Dirichlet kernel Σ_n e^(−2πi·f·n).
fn hann_dtft_magnitude(len: usize, f: f64) -> f64 {
    use std::f64::consts::PI;
    let n = len as f64;
    let dirichlet = |g: f64| {
        let s = (PI * g).sin();
        let amplitude = if s.abs() < 1e-12 { n } else { (PI * g * n).sin() / s };
        num_complex::Complex::from_polar(amplitude, -PI * g * (n - 1.0))
    };
    (dirichlet(f) * 0.5 - dirichlet(f - 1.0 / n) * 0.25 - dirichlet(f + 1.0 / n) * 0.25).norm()
}

/// Sub-sample offset of the vertex of the parabola through three equally spaced samples, in samples
/// within [−½, ½]; 0 when the three do not form a maximum.
pub(super) fn parabolic_peak_offset(left: f64, peak: f64, right: f64) -> f64 {
    let curvature = left - 2.0 * peak + right;
    if curvature.is_nan() || curvature >= 0.0 {
        return 0.0;
    }
    (0.5 * (left - right) / curvature).clamp(-0.5, 0.5)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hann_tone_spectrum(len: usize, freq_bins: f64) -> Vec<f64> {
        let w = hann_periodic(len, 1.0);
        (0..len)
            .map(|k| {
                let (mut re, mut im) = (0.0, 0.0);
                for (n, wn) in w.iter().enumerate() {
                    let ph = std::f64::consts::TAU * (freq_bins - k as f64) * n as f64 / len as f64;
                    re += f64::from(*wn) * ph.cos();
                    im += f64::from(*wn) * ph.sin();
                }
                re.hypot(im)
            })
            .collect()
    }

    #[test]
    fn hann_has_coherent_gain_one_half() {
        let w = hann_periodic(182, 1.0);
        let mean = w.iter().map(|&x| f64::from(x)).sum::<f64>() / 182.0;
        assert!((mean - HANN_COHERENT_GAIN).abs() < 1e-6, "{mean}");
    }

    #[test]
    fn grandke_recovers_sub_bin_tone_frequency() {
        for &f in &[20.0, 20.1, 20.25, 20.4, 20.5, 19.7, 33.93] {
            let s = hann_tone_spectrum(182, f);
            let k = f.round() as usize;
            let est = k as f64 + hann_peak_offset(s[k - 1], s[k], s[k + 1]);
            assert!((est - f).abs() < 2e-3, "tone {f}: estimated {est}");
        }
    }

    /// |Σ w(n)·e^(−2πi·f·n)| directly, for f in cycles per sample.
    fn direct_dtft(w: &[f32], f: f64) -> f64 {
        let (mut re, mut im) = (0.0, 0.0);
        for (n, wn) in w.iter().enumerate() {
            let ph = -std::f64::consts::TAU * f * n as f64;
            re += f64::from(*wn) * ph.cos();
            im += f64::from(*wn) * ph.sin();
        }
        re.hypot(im)
    }

    #[test]
    fn hann_dtft_magnitude_matches_the_direct_sum() {
        let w = hann_periodic(182, 1.0);
        for f in [0.0, 1e-4, 0.3 / 192.0, 1.0 / 182.0, 1.7 / 192.0, 0.01, 0.2] {
            let (got, expect) = (hann_dtft_magnitude(182, f), direct_dtft(&w, f));
            assert!((got - expect).abs() < 1e-6 * 91.0, "f = {f}: {got} vs {expect}");
        }
    }

    #[test]
    fn padded_interpolator_recovers_sub_bin_tone_frequency() {
        // 182 loops in a 192-point FFT (the RadarTrack profile) and 20 in 24; a tone at fft bin f.
        for (len, fft_len) in [(182usize, 192usize), (20, 24), (255, 256), (100, 256)] {
            let w = hann_periodic(len, 1.0);
            let interp = HannInterpolator::new(len, fft_len);
            for f in [5.0, 5.1, 5.25, 5.4, 5.5, 4.7, 7.93, 6.0 - 1e-3] {
                let at = |k: f64| direct_dtft(&w, (k - f) / fft_len as f64);
                let k = f.round();
                let est = k + interp.peak_offset(at(k - 1.0), at(k), at(k + 1.0));
                assert!((est - f).abs() < 1e-6, "{len} in {fft_len}, tone {f}: estimated {est}");
            }
        }
    }

    #[test]
    fn unpadded_interpolator_is_grandke() {
        let interp = HannInterpolator::new(16, 16);
        assert!(interp.ratios.is_empty());
        for (l, p, r) in [(0.2, 1.0, 0.7), (0.9, 1.0, 0.1), (0.0, 1.0, 0.0)] {
            assert_eq!(interp.peak_offset(l, p, r).to_bits(), hann_peak_offset(l, p, r).to_bits());
        }
    }

    #[test]
    fn parabola_vertex_is_exact_for_a_parabola() {
        let y = |x: f64| 5.0 - (x - 0.3).powi(2);
        assert!((parabolic_peak_offset(y(-1.0), y(0.0), y(1.0)) - 0.3).abs() < 1e-12);
        assert!(parabolic_peak_offset(1.0, 0.0, 1.0).abs() < 1e-12);
    }
}
