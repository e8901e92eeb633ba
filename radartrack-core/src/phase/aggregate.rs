//! Robust aggregation of per-(reflector, antenna) speeds into one frame speed (the paper's
//! Algorithm 2, with an explicit bin width).

use super::series::median;

/// One speed estimate from one (reflector, virtual antenna) series.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Sample {
    /// Signed speed along the heading, m/s.
    pub(crate) speed_mps: f64,
    /// Index of the reflector (candidate bin) it came from.
    pub(crate) reflector_idx: usize,
    /// Index of the virtual antenna it came from.
    pub(crate) antenna_idx: usize,
    /// The series' mean range rate (receding positive), m/s.
    pub(crate) radial_mps: f64,
    /// Speed from the uniform mean phase rate (cubic fit), m/s (NaN when not computed).
    pub(crate) mean_speed_mps: f64,
    /// Range rate from the uniform mean phase rate, m/s.
    pub(crate) mean_radial_mps: f64,
    /// The reflector's frame-start position relative to the antenna's phase centre, m.
    pub(crate) position_m: [f64; 3],
    /// Time the range rate refers to (middle of this TX's chirp train), s after the frame start.
    pub(crate) time_s: f64,
}

/// The aggregate of the samples of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Aggregate {
    /// Median of the samples in and next to the modal bin, m/s.
    pub(crate) speed_mps: f64,
    /// `1.4826·MAD / √(reflectors)` of those samples, m/s.
    pub(crate) sigma_mps: f64,
    /// Distinct reflectors among those samples.
    pub(crate) reflectors: usize,
    /// Distinct virtual antennas among those samples.
    pub(crate) antennas: usize,
    /// Samples used.
    pub(crate) samples: usize,
    /// Lowest and highest speed of the samples used (the modal bin widened by one bin each side), m/s.
    pub(crate) window_mps: (f64, f64),
}

/// Binned mode, then the median of the samples within one bin width of the modal bin.
///
/// The bin width is `max(width_abs_mps, width_rel·|median of all samples|)`. The modal bin is the
/// interval of that width holding the most samples, its edges sliding to the data (a histogram whose
/// bin edges float, so a cluster split by a fixed edge is not undercounted). The frame speed is the
/// median of the samples in that interval widened by one bin on each side. The uncertainty counts
/// reflectors, not samples, because the antennas of one reflector share its geometry errors.
///
/// `samples` is reordered; `scratch` holds at least `samples.len()` values, `seen` at least one flag per
/// reflector index and `antennas_seen` one per antenna index.
pub(crate) fn aggregate(
    samples: &mut [Sample],
    width_abs_mps: f64,
    width_rel: f64,
    scratch: &mut [f64],
    seen: &mut [bool],
    antennas_seen: &mut [bool],
) -> Option<Aggregate> {
    let n = samples.len();
    if n == 0 {
        return None;
    }
    samples.sort_unstable_by(|a, b| a.speed_mps.total_cmp(&b.speed_mps));
    for (s, x) in scratch.iter_mut().zip(samples.iter()) {
        *s = x.speed_mps;
    }
    let overall = median(&mut scratch[..n])?;
    let width = width_abs_mps.max(width_rel * overall.abs());
    // Densest interval [v_lo, v_lo + width] by two pointers over the sorted speeds.
    let (mut best_lo, mut best_count, mut hi) = (0, 0, 0);
    for lo in 0..n {
        while hi < n && samples[hi].speed_mps - samples[lo].speed_mps <= width {
            hi += 1;
        }
        if hi - lo > best_count {
            (best_lo, best_count) = (lo, hi - lo);
        }
    }
    let lo_edge = samples[best_lo].speed_mps - width;
    let hi_edge = samples[best_lo + best_count - 1].speed_mps + width;
    seen.fill(false);
    antennas_seen.fill(false);
    let mut m = 0;
    let (mut reflectors, mut antennas) = (0, 0);
    for s in samples.iter().filter(|s| s.speed_mps >= lo_edge && s.speed_mps <= hi_edge) {
        scratch[m] = s.speed_mps;
        m += 1;
        if let Some(flag) = seen.get_mut(s.reflector_idx)
            && !*flag
        {
            *flag = true;
            reflectors += 1;
        }
        if let Some(flag) = antennas_seen.get_mut(s.antenna_idx)
            && !*flag
        {
            *flag = true;
            antennas += 1;
        }
    }
    let speed = median(&mut scratch[..m])?;
    for v in &mut scratch[..m] {
        *v = (*v - speed).abs();
    }
    let mad = median(&mut scratch[..m])?;
    let sigma = 1.4826 * mad / (reflectors.max(1) as f64).sqrt();
    Some(Aggregate {
        speed_mps: speed,
        sigma_mps: sigma,
        reflectors,
        antennas,
        samples: m,
        window_mps: (lo_edge, hi_edge),
    })
}

/// The σ of a frame speed `speed_mps` from the `n` reflectors' speeds (each the median of its samples'
/// speeds) among the reflector indices flagged in `include`: `1.4826·MAD/√n` of them widened for few
/// reflectors ([`mad_sigma_widening`]), and at least the
/// distance of `speed_mps` from their median. The first says how far the reflectors disagree when they
/// disagree more than the modal window shows; the second catches a mode that sits on a few reflectors
/// agreeing closely with each other but not with the rest (two of five, 40 mm/s below the other three,
/// on a short-range 20-loop configuration). `None` with fewer than three such reflectors.
///
/// `scratch` holds at least `samples.len() + include.len()` values.
pub(crate) fn between_reflectors_sigma_mps(
    samples: &[Sample],
    include: &[bool],
    speed_mps: f64,
    scratch: &mut [f64],
) -> Option<f64> {
    let (values, medians) = scratch.split_at_mut(samples.len());
    let mut n = 0;
    for (r, _) in include.iter().enumerate().filter(|(_, flag)| **flag) {
        let mut m = 0;
        for s in samples.iter().filter(|s| s.reflector_idx == r) {
            values[m] = s.speed_mps;
            m += 1;
        }
        if let Some(v) = median(&mut values[..m]) {
            medians[n] = v;
            n += 1;
        }
    }
    if n < 3 {
        return None;
    }
    let centre = median(&mut medians[..n])?;
    for v in &mut medians[..n] {
        *v = (*v - centre).abs();
    }
    let mad = median(&mut medians[..n])?;
    Some((mad_sigma_widening(n) * 1.4826 * mad / (n as f64).sqrt()).max((speed_mps - centre).abs()))
}

/// How much wider `1.4826·MAD/√n` of `n` reflectors' speeds must be for three of it to cover 99 % of
/// the errors of their median, were the speeds normal: the MAD of a few values is often far below
/// their spread (three of five close together), so unwidened its 3σ misses 16 % of the errors with five
/// reflectors, 8 % with eight and 4 % with twenty. Quantiles of `|median| / (3·1.4826·MAD/√n)` over
/// 400 000 normal draws per `n` (3 to 20), then `1 + 7.4/n`, which meets the table at 20; the test
/// `the_widened_between_reflector_sigma_covers_the_median_at_three_sigma` draws its own.
fn mad_sigma_widening(n: usize) -> f64 {
    const K: [f64; 18] = [
        37.04, 5.2, 5.2, 2.85, 2.87, 2.13, 2.19, 1.82, 1.86, 1.66, 1.67, 1.53, 1.56, 1.47, 1.49,
        1.4, 1.43, 1.37,
    ];
    match n {
        0..=2 => f64::INFINITY,
        3..=20 => K[n - 3],
        _ => 1.0 + 7.4 / n as f64,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn samples(values: &[(f64, usize)]) -> Vec<Sample> {
        values
            .iter()
            .enumerate()
            .map(|(i, &(speed_mps, reflector_idx))| Sample {
                speed_mps,
                reflector_idx,
                antenna_idx: i % 3,
                radial_mps: 0.0,
                mean_speed_mps: f64::NAN,
                mean_radial_mps: 0.0,
                position_m: [0.0; 3],
                time_s: 0.0,
            })
            .collect()
    }

    #[test]
    fn mode_ignores_a_minority_cluster_and_outliers() {
        // 9 samples near 0.500 from 3 reflectors, 6 near 0.45 from a mixed bin, two wild outliers.
        let mut s = samples(&[
            (0.5001, 0),
            (0.4999, 0),
            (0.5002, 0),
            (0.5000, 1),
            (0.4998, 1),
            (0.5003, 1),
            (0.5001, 2),
            (0.5000, 2),
            (0.4999, 2),
            (0.45, 3),
            (0.451, 3),
            (0.449, 3),
            (0.452, 4),
            (0.448, 4),
            (0.45, 4),
            (3.0, 5),
            (-2.0, 5),
        ]);
        let mut scratch = vec![0.0; s.len()];
        let mut seen = vec![false; 6];
        let a = aggregate(&mut s, 0.002, 0.01, &mut scratch, &mut seen, &mut [false; 3]).unwrap();
        assert!((a.speed_mps - 0.5).abs() < 2e-4, "{a:?}");
        assert_eq!(a.reflectors, 3);
        assert_eq!(a.samples, 9);
        assert_eq!(a.antennas, 3);
        assert!(a.sigma_mps > 0.0 && a.sigma_mps < 1e-3, "{a:?}");
    }

    #[test]
    fn empty_input_has_no_aggregate() {
        assert_eq!(aggregate(&mut [], 0.002, 0.01, &mut [], &mut [], &mut []), None);
    }

    #[test]
    fn disagreeing_reflectors_set_the_between_reflector_sigma() {
        // Five reflectors whose own series agree to 0.1 mm/s but whose speeds are 0.48 … 0.52 m/s:
        // median 0.50, |deviations| 0.02 0.01 0 0.01 0.02, MAD 0.01; five reflectors' widening 5.2.
        let mut values = Vec::new();
        for (r, v) in [0.48, 0.49, 0.50, 0.51, 0.52].iter().enumerate() {
            values.extend([(v - 0.0001, r), (*v, r), (v + 0.0001, r)]);
        }
        // A sixth reflector far off, not among the fitted ones.
        values.extend([(0.9, 5), (0.9, 5), (0.9, 5)]);
        let s = samples(&values);
        let mut include = [true; 6];
        include[5] = false;
        let mut scratch = vec![0.0; s.len() + include.len()];
        let sigma = between_reflectors_sigma_mps(&s, &include, 0.50, &mut scratch).unwrap();
        let expected = 5.2 * 1.4826 * 0.01 / 5f64.sqrt();
        assert!((sigma - expected).abs() < 1e-6, "{sigma} vs {expected}");
        // The modal window of the same samples holds the reflectors that agree best, and a σ ten
        // times smaller.
        let mut all = s.clone();
        let (mut seen, mut antennas) = ([false; 6], [false; 3]);
        let agg = aggregate(&mut all, 0.002, 0.01, &mut scratch, &mut seen, &mut antennas).unwrap();
        assert!(agg.sigma_mps * 10.0 < sigma, "{agg:?}");
        // Fewer than three reflectors give none.
        let two = [true, true, false, false, false, false];
        assert_eq!(between_reflectors_sigma_mps(&s, &two, 0.50, &mut scratch), None);
    }

    #[test]
    fn a_mode_on_a_close_minority_of_reflectors_gets_their_distance_from_the_rest_as_sigma() {
        // The frame of `walk` on the 20-loop doppler_v0 configuration: two reflectors agree on 0.597,
        // three read 0.634 … 0.641 (truth 0.639), eight antennas each.
        let mut values = Vec::new();
        for (r, v) in [0.5968, 0.5976, 0.6342, 0.6402, 0.6408].iter().enumerate() {
            values.extend((0..8).map(|a| (v + 1e-4 * (f64::from(a) - 3.5), r)));
        }
        let s = samples(&values);
        let include = [true; 5];
        let mut scratch = vec![0.0; s.len() + include.len()];
        let mut all = s.clone();
        let (mut seen, mut antennas) = ([false; 5], [false; 3]);
        let agg = aggregate(&mut all, 0.002, 0.01, &mut scratch, &mut seen, &mut antennas).unwrap();
        assert!((agg.speed_mps - 0.597).abs() < 1e-3, "the mode is the pair's: {agg:?}");
        // The spread alone (1.4826 × MAD 6.6 mm/s over √5) would say 4.4 mm/s, and the 42 mm/s error of the
        // mode would be 9σ.
        let sigma =
            between_reflectors_sigma_mps(&s, &include, agg.speed_mps, &mut scratch).unwrap();
        assert!((sigma - (0.6342 - agg.speed_mps)).abs() < 1e-6, "{sigma}");
        assert!(0.6389 - agg.speed_mps < 3.0 * sigma + 1e-3, "the truth within 3σ: σ {sigma}");
        // A speed at the reflectors' median keeps the spread's σ (widened 5.2 times for five).
        let at_median = between_reflectors_sigma_mps(&s, &include, 0.6342, &mut scratch).unwrap();
        let spread = 5.2 * 1.4826 * (0.6408 - 0.6342) / 5f64.sqrt();
        assert!((at_median - spread).abs() < 1e-6, "{at_median} vs {spread}");
    }

    #[test]
    fn the_widened_between_reflector_sigma_covers_the_median_at_three_sigma() {
        // n reflectors' speeds, normal around the truth 0 with σ 1 (one sample each): the σ covers
        // the median (the frame's speed) at three of it in 99 % of draws, where the bare
        // 1.4826·MAD/√n misses far more often.
        let mut rng = crate::dsp::testutil::Rng(0x5EED);
        let trials = 20_000;
        for (n, bare_misses_at_least) in [(5, 0.12), (8, 0.06), (12, 0.04)] {
            let (mut missed, mut bare_missed) = (0, 0);
            for _ in 0..trials {
                let mut speeds: Vec<f64> = (0..n).map(|_| rng.gaussian_pair().0).collect();
                let values: Vec<(f64, usize)> = speeds.iter().copied().zip(0..n).collect();
                let s = samples(&values);
                let mut scratch = vec![0.0; 2 * n];
                let median = median(&mut speeds).unwrap();
                let sigma =
                    between_reflectors_sigma_mps(&s, &vec![true; n], median, &mut scratch).unwrap();
                missed += usize::from(median.abs() > 3.0 * sigma);
                bare_missed += usize::from(median.abs() > 3.0 * sigma / mad_sigma_widening(n));
            }
            let (share, bare) = (missed as f64 / trials as f64, bare_missed as f64 / trials as f64);
            assert!(share < 0.0125, "{n} reflectors: {share} outside 3σ");
            assert!(bare > bare_misses_at_least, "{n} reflectors unwidened: {bare} outside 3σ");
        }
    }
}
