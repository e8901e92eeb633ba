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
    // The strongest measurable inliers, without allocating: indices into `points`, strongest first.
    let mut strongest = [usize::MAX; REFLECTORS];
    for &i in inliers {
        let p = &points[i];
        if p.range_bin < 2 || p.range_bin + 2 >= n {
            continue;
        }
        let mut at = i;
        for slot in &mut strongest {
            if *slot == usize::MAX {
                *slot = at;
                break;
            }
            if points[at].power > points[*slot].power {
                std::mem::swap(slot, &mut at);
            }
        }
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
