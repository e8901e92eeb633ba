//! Each static reflector's range rate, from its range peak early and late in the frame, against the
//! radial velocity the Doppler fit predicts for it: a Doppler folded by whole spans (which the TDM
//! slots cannot always reveal) leaves the fit's radial velocities off the range rates by a multiple
//! of twice the unambiguous speed.

use num_complex::Complex;
use radar_hal::FrameLayout;

use crate::{Point, dsp::hann_peak_offset};

/// The strongest static reflectors measured.
const REFLECTORS: usize = 6;
/// Loops read per window, at most.
const WINDOW_LOOPS: usize = 16;
/// Fewer measured reflectors than this give no verdict.
const MIN_REFLECTORS: usize = 3;

/// The median over the strongest `inliers` of `points` of (measured range rate − the radial velocity
/// the fit `velocity_mps` predicts), m/s; `None` with fewer than three reflectors measured.
///
/// The range peak (Hann-interpolated, the first slot's RX summed non-coherently over up to 16 loops of
/// a window) is found within a bin and a half of the point's bin in the first and the last third of the
/// loops; the range rate is its move over the time between the windows' starts (both windows sample
/// their loops alike).
pub(super) fn range_rate_mismatch_mps(
    cube: &[Complex<f32>],
    layout: FrameLayout,
    loop_period_s: f64,
    range_bin_m: f64,
    points: &[Point],
    inliers: &[usize],
    velocity_mps: [f64; 2],
) -> Option<f64> {
    let FrameLayout { loops, slots, rx, samples: n } = layout;
    let window = loops / 3;
    if window == 0 || n < 5 {
        return None;
    }
    let virt = slots * rx;
    // The first slot's RX and at most `WINDOW_LOOPS` loops of each window: the peak of a strong static
    // reflector needs no more, and a fold moves it by whole bins.
    let step = window.div_ceil(WINDOW_LOOPS);
    let peak_bin = |first_loop: usize, r: usize| {
        let mut power = [0f64; 5];
        for l in (first_loop..first_loop + window).step_by(step) {
            let first_slot = &cube[l * virt * n..(l * virt + rx) * n];
            for spectrum in first_slot.chunks_exact(n) {
                for (p, z) in power.iter_mut().zip(&spectrum[r - 2..=r + 2]) {
                    *p += f64::from(z.norm_sqr());
                }
            }
        }
        // The peak among the three middle bins, so that it has both neighbours.
        let k = if power[1] >= power[2] && power[1] >= power[3] {
            1
        } else if power[3] > power[2] {
            3
        } else {
            2
        };
        let mag = |i: usize| power[i].sqrt();
        k as f64 + hann_peak_offset(mag(k - 1), mag(k), mag(k + 1))
    };
    let dt_s = (loops - window) as f64 * loop_period_s;
    // The strongest measurable inliers in distinct range bins, without allocating: indices into
    // `points`, strongest first. Two arrivals of one cell share its range peak, one measurement: a
    // median over duplicates counts one peak twice.
    let mut strongest = [usize::MAX; REFLECTORS];
    for k in 0..REFLECTORS {
        let taken = &strongest[..k];
        let next = inliers
            .iter()
            .copied()
            .filter(|&i| {
                points.get(i).is_some_and(|p| {
                    (2..n.saturating_sub(2)).contains(&p.range_bin)
                        && !taken.iter().any(|&j| points[j].range_bin == p.range_bin)
                })
            })
            .max_by(|&a, &b| points[a].power.total_cmp(&points[b].power).then(b.cmp(&a)));
        let Some(next) = next else { break };
        strongest[k] = next;
    }
    let mut mismatch = [0f64; REFLECTORS];
    let mut count = 0;
    for &i in strongest.iter().filter(|&&i| i != usize::MAX) {
        let p = &points[i];
        let moved_bins = peak_bin(loops - window, p.range_bin) - peak_bin(0, p.range_bin);
        let rate_mps = moved_bins * range_bin_m / dt_s;
        let (s, c) = p.horizontal_direction();
        let predicted_mps = -(velocity_mps[0] * s + velocity_mps[1] * c);
        mismatch[count] = rate_mps - predicted_mps;
        count += 1;
    }
    if count < MIN_REFLECTORS {
        return None;
    }
    let mismatch = &mut mismatch[..count];
    let mid = count / 2;
    Some(*mismatch.select_nth_unstable_by(mid, f64::total_cmp).1)
}

#[cfg(test)]
mod tests {
    use std::f64::consts::TAU;

    use super::*;

    const N: usize = 64;
    const LOOP_S: f64 = 1e-3;
    const BIN_M: f64 = 0.05;

    /// A range cube of tones (Hann-windowed direct DFT) at the reflectors' ranges, each moving at its
    /// range rate, and the points at their mid-frame bins.
    fn cube(
        layout: FrameLayout,
        reflectors: &[(f64, f64, f64)],
    ) -> (Vec<Complex<f32>>, Vec<Point>) {
        let virt = layout.slots * layout.rx;
        let mut cube = vec![Complex::new(0.0f32, 0.0); layout.loops * virt * N];
        let hann: Vec<f64> =
            (0..N).map(|i| 0.5 - 0.5 * (TAU * i as f64 / N as f64).cos()).collect();
        for &(range_m, rate_mps, _) in reflectors {
            for l in 0..layout.loops {
                let bin = (range_m + rate_mps * l as f64 * LOOP_S) / BIN_M;
                for k in 0..N {
                    let z: Complex<f64> = (0..N)
                        .map(|i| {
                            let phase = TAU * (bin - k as f64) * i as f64 / N as f64;
                            Complex::from_polar(hann[i], phase)
                        })
                        .sum();
                    for v in 0..virt {
                        let c = &mut cube[(l * virt + v) * N + k];
                        *c += Complex::new(z.re as f32, z.im as f32);
                    }
                }
            }
        }
        let mid_s = layout.loops as f64 * LOOP_S / 2.0;
        let points = reflectors
            .iter()
            .map(|&(range_m, rate_mps, azimuth_rad)| {
                let range_m = range_m + rate_mps * mid_s;
                Point {
                    range_m,
                    azimuth_rad,
                    radial_velocity_mps: rate_mps,
                    power: 1.0,
                    range_bin: (range_m / BIN_M).round() as usize,
                    ..Point::default()
                }
            })
            .collect();
        (cube, points)
    }

    /// Five static reflectors (range, range rate, azimuth) seen from (0, 2.4) m/s: range rate
    /// −2.4·cos θ; the layout and the velocity.
    fn five_static_reflectors() -> (FrameLayout, [f64; 2], Vec<(f64, f64, f64)>) {
        let layout = FrameLayout { loops: 24, slots: 2, rx: 2, samples: N };
        let v = [0.0, 2.4];
        let reflectors = [-40.0f64, -20.0, 0.0, 15.0, 35.0]
            .iter()
            .enumerate()
            .map(|(i, deg)| {
                let az = deg.to_radians();
                (0.8 + 0.45 * i as f64, -(v[0] * az.sin() + v[1] * az.cos()), az)
            })
            .collect();
        (layout, v, reflectors)
    }

    #[test]
    fn range_rates_agree_with_the_true_velocity_and_show_a_fold() {
        let (layout, v, reflectors) = five_static_reflectors();
        let (cube, points) = cube(layout, &reflectors);
        let inliers: Vec<usize> = (0..points.len()).collect();
        let mismatch = |fit: [f64; 2]| {
            range_rate_mismatch_mps(&cube, layout, LOOP_S, BIN_M, &points, &inliers, fit).unwrap()
        };
        assert!(mismatch(v).abs() < 0.1, "true velocity: {}", mismatch(v));
        // A fit 1.95 m/s slower (a fold of a ±0.97 m/s span): the range rates are 1.95·cos θ faster.
        let folded = mismatch([0.0, 0.45]);
        assert!((folded + 1.95 * 0.94).abs() < 0.2, "folded fit: {folded}");
        // Too few reflectors measured: no verdict.
        assert!(
            range_rate_mismatch_mps(&cube, layout, LOOP_S, BIN_M, &points, &inliers[..2], v)
                .is_none()
        );
    }

    #[test]
    fn points_sharing_a_range_bin_are_one_measurement() {
        // Five static reflectors, and four stronger points in the first one's
        // range bin at 80° (the DSP's second arrivals of one cell, or clutter there): they share that
        // bin's one range peak, whose rate (−1.84 m/s) is not the −0.42 m/s their azimuth predicts.
        let (layout, v, reflectors) = five_static_reflectors();
        let (cube, mut points) = cube(layout, &reflectors);
        let shared = Point { azimuth_rad: 80f64.to_radians(), power: 2.0, ..points[0] };
        points.extend([shared; 4]);
        let inliers: Vec<usize> = (0..points.len()).collect();
        let mismatch =
            range_rate_mismatch_mps(&cube, layout, LOOP_S, BIN_M, &points, &inliers, v).unwrap();
        // Counted four times, the shared bin would be the median (−1.4 m/s, a fold by the
        // unambiguous speed of many configurations).
        assert!(mismatch.abs() < 0.1, "{mismatch}");
    }
}
