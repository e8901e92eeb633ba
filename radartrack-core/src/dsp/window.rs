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
pub(super) fn hann_peak_offset(left: f64, peak: f64, right: f64) -> f64 {
    if peak.is_nan() || peak <= 0.0 {
        return 0.0;
    }
    let (neighbour, sign) = if right >= left { (right, 1.0) } else { (left, -1.0) };
    let alpha = (neighbour / peak).clamp(0.0, 1.0);
    let delta = ((2.0 * alpha - 1.0) / (alpha + 1.0)).clamp(0.0, 0.5);
    sign * delta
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

    #[test]
    fn parabola_vertex_is_exact_for_a_parabola() {
        let y = |x: f64| 5.0 - (x - 0.3).powi(2);
        assert!((parabolic_peak_offset(y(-1.0), y(0.0), y(1.0)) - 0.3).abs() < 1e-12);
        assert!(parabolic_peak_offset(1.0, 0.0, 1.0).abs() < 1e-12);
    }
}
