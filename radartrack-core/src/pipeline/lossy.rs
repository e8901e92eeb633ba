//! Frames that lost packets: which chirp loops arrived whole, the lost ones rebuilt from their
//! neighbours, and the estimate of such a frame with its σ widened for what was lost.
//!
//! A lost UDP packet (1456 bytes of a 2.24 MB RadarTrack frame) is zero-filled by the frame assembler
//! and listed in [`FrameMeta::zero_filled`]. Left as zeros it ruins that chirp's range FFT in every range
//! bin, the Doppler FFT then smears every reflector over all Doppler bins, and the fit sees hundreds of
//! false points. At 1 % packet loss a frame loses about 15 packets spread over 15 to 20 of its 182
//! loops, so the longest run of whole loops is short too (a quarter of the frame at best), and the
//! phase method's fallback, that run alone, rarely has enough.
//!
//! Over one loop (one chirp per TX, a few hundred µs) a reflector's phase advances by a fraction of a
//! radian, so the samples of a lost loop are close to the cubic through the same samples of the two
//! nearest whole loops before and after it. [`repair_lost_loops`] writes that cubic; both methods
//! then run on the repaired frame as on a whole one: the Doppler FFT over every loop, the phase slope
//! over every loop, where the rebuilt loops lie on a smooth curve through measured ones and add no
//! information of their own. The estimate keeps `complete: false`, and each σ (and covariance) is
//! widened by √(loops / whole loops): a least-squares slope over a random subset of `n` of the `N`
//! loops has √(N/n) times the whole frame's σ, and the Doppler fit's inputs have √(N/n) times the noise.
//!
//! A frame is repaired only when at most [`MAX_LOST_LOOPS_FRACTION`] of its loops lost bytes and no
//! more than [`MAX_LOST_RUN_LOOPS`] consecutive loops are lost (across a longer gap the cubic no longer
//! follows the phase at walking speeds); otherwise it is estimated as before, from its longest run of
//! whole loops if that holds half the frame, and the reasons are `frame_incomplete`.

use radar_hal::{AdcFrame, Complex, FrameLayout, FrameMeta};

use super::Pipeline;
use crate::SpeedEstimate;

/// An incomplete frame is repaired and estimated when at most this fraction of its chirp loops lost
/// bytes.
pub const MAX_LOST_LOOPS_FRACTION: f64 = 0.4;

/// An incomplete frame is repaired only when no more than this many consecutive loops were lost.
pub const MAX_LOST_RUN_LOOPS: usize = 4;

/// Which chirp loops of a frame arrived whole (none of their wire bytes zero-filled).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LoopMask {
    whole: Vec<bool>,
}

impl LoopMask {
    /// The mask of a frame of `layout` whose `meta.zero_filled` wire-byte ranges were lost (loop-major
    /// wire order: loop `l` is bytes `l·B .. (l+1)·B`, `B` = frame bytes / loops).
    pub fn of(layout: FrameLayout, meta: &FrameMeta) -> Self {
        let loops = layout.loops;
        let mut whole = vec![true; loops];
        let loop_bytes = layout.frame_bytes() / loops.max(1);
        if loops > 0 && loop_bytes > 0 {
            for range in meta.zero_filled.iter().filter(|r| r.start < r.end) {
                let first = range.start / loop_bytes;
                let last = ((range.end - 1) / loop_bytes).min(loops - 1);
                for w in whole.iter_mut().take(last + 1).skip(first) {
                    *w = false;
                }
            }
        }
        Self { whole }
    }

    /// Loops in the frame.
    pub fn loops(&self) -> usize {
        self.whole.len()
    }

    /// Loops that arrived whole.
    pub fn whole_loops(&self) -> usize {
        self.whole.iter().filter(|&&w| w).count()
    }

    /// Whether loop `l` arrived whole (false beyond the frame).
    pub fn is_whole(&self, l: usize) -> bool {
        self.whole.get(l).copied().unwrap_or(false)
    }

    /// The longest run of consecutive lost loops.
    pub fn longest_lost_run(&self) -> usize {
        self.whole.split(|&w| w).map(<[bool]>::len).max().unwrap_or(0)
    }

    /// Whether the frame is within the limits for repair ([`MAX_LOST_LOOPS_FRACTION`],
    /// [`MAX_LOST_RUN_LOOPS`]) and has at least two whole loops.
    pub fn repairable(&self) -> bool {
        let lost = self.loops() - self.whole_loops();
        self.whole_loops() >= 2
            && lost as f64 <= MAX_LOST_LOOPS_FRACTION * self.loops() as f64
            && self.longest_lost_run() <= MAX_LOST_RUN_LOOPS
    }

    /// How much each σ of an estimate from the repaired frame is widened: √(loops / whole loops).
    pub fn sigma_factor(&self) -> f64 {
        (self.loops() as f64 / self.whole_loops().max(1) as f64).sqrt()
    }
}

/// Rebuilds the lost loops of `frame` (`mask`) sample by sample on the cubic through the two nearest
/// whole loops before and the two after (Lagrange, at their loop indices; with one whole loop on a
/// side, the quadratic or the line through what there is; a copy of the nearest whole loop at the
/// frame's ends). Returns the number of loops rebuilt, or `None` (leaving the frame alone) when the
/// mask does not fit the frame or no loop is whole.
///
/// A cubic, not the chord: a reflector's samples turn by θ per loop (0.3 rad at 0.5 m/s in the
/// RadarTrack profile), and the chord across a gap of `g` loops misses the arc by about θ²g²/8 of its
/// amplitude, 17 % across three lost loops. That error repeats in every range bin of a strong
/// reflector and raises a Doppler skirt far above the noise, which the detector then reports as
/// hundreds of moving points; the cubic's error is of order θ⁴g⁴/100, below 1 %.
pub fn repair_lost_loops(frame: &mut AdcFrame, mask: &LoopMask) -> Option<usize> {
    let loops = frame.layout().loops;
    if loops == 0 || mask.loops() != loops || mask.whole_loops() == 0 {
        return None;
    }
    let loop_len = frame.layout().sample_count() / loops;
    let samples = frame.samples_mut();
    let mut rebuilt = 0;
    // At most four interpolation nodes (two whole loops each side): fixed arrays, no allocation.
    let mut nodes = [(0usize, 0.0f32); 4];
    for l in (0..loops).filter(|&l| !mask.is_whole(l)) {
        let (mut xs, mut before, mut count) = ([0usize; 4], 0, 0);
        for k in (0..l).rev().filter(|&k| mask.is_whole(k)).take(2) {
            xs[count] = k;
            (before, count) = (before + 1, count + 1);
        }
        for k in (l + 1..loops).filter(|&k| mask.is_whole(k)).take(2) {
            xs[count] = k;
            count += 1;
        }
        let xs = &xs[..count];
        let used = match (before, count - before) {
            (0, 0) => return None,
            (b, a) if b > 0 && a > 0 => {
                // Lagrange weights of each node at l.
                for (node, &xi) in nodes.iter_mut().zip(xs) {
                    let w = xs.iter().filter(|&&xj| xj != xi).fold(1.0_f64, |w, &xj| {
                        w * (l as f64 - xj as f64) / (xi as f64 - xj as f64)
                    });
                    *node = (xi, w as f32);
                }
                count
            }
            // Only one side has whole loops: the nearest one (the first found) is repeated.
            _ => {
                nodes[0] = (xs[0], 1.0);
                1
            }
        };
        let nodes = &nodes[..used];
        for i in 0..loop_len {
            let (mut re, mut im) = (0.0_f32, 0.0_f32);
            for &(k, w) in nodes {
                let x = samples[k * loop_len + i];
                re += w * f32::from(x.re);
                im += w * f32::from(x.im);
            }
            let clamp = |v: f32| v.round().clamp(-32768.0, 32767.0) as i16;
            samples[l * loop_len + i] = Complex::new(clamp(re), clamp(im));
        }
        rebuilt += 1;
    }
    Some(rebuilt)
}

impl Pipeline {
    /// The estimate of an incomplete frame from its repaired loops, flagged `complete: false` with
    /// widened σ; `None` when the frame lost too much to be repaired (the caller then estimates it as
    /// it is).
    pub(super) fn process_incomplete(
        &mut self,
        frame: &AdcFrame,
        meta: &FrameMeta,
    ) -> Option<SpeedEstimate> {
        let mask = LoopMask::of(frame.layout(), meta);
        if !mask.repairable() {
            return None;
        }
        let mut repaired = match self.repair.take() {
            Some(mut r) if r.layout() == frame.layout() => {
                r.samples_mut().copy_from_slice(frame.samples());
                r
            }
            _ => frame.clone(),
        };
        repair_lost_loops(&mut repaired, &mask)?;
        let whole = FrameMeta { zero_filled: Vec::new(), ..meta.clone() };
        let mut e = self.process(&repaired, &whole);
        self.repair = Some(repaired);
        e.complete = false;
        let k = mask.sigma_factor();
        for sigma in [&mut e.phase_sigma_mps, &mut e.doppler_sigma_mps].into_iter().flatten() {
            *sigma *= k;
        }
        for cov in
            [&mut e.velocity_covariance, &mut e.phase_velocity_covariance].into_iter().flatten()
        {
            cov.iter_mut().for_each(|c| *c *= k * k);
        }
        Some(e)
    }
}

#[cfg(test)]
mod tests {
    use radar_hal::RadarConfig;

    use super::*;

    fn meta(zero_filled: Vec<std::ops::Range<usize>>) -> FrameMeta {
        FrameMeta { index: 0, timestamp_s: 0.0, zero_filled }
    }

    #[test]
    fn the_mask_marks_every_loop_a_lost_range_touches() {
        let layout = RadarConfig::radartrack().layout();
        let loop_bytes = layout.frame_bytes() / layout.loops;
        // Part of loop 5 and all of 6; one byte of loop 9 and one of 10 (a range across the boundary).
        let mask = LoopMask::of(
            layout,
            &meta(vec![
                5 * loop_bytes + 100..7 * loop_bytes,
                10 * loop_bytes - 1..10 * loop_bytes + 1,
            ]),
        );
        let lost: Vec<usize> = (0..layout.loops).filter(|&l| !mask.is_whole(l)).collect();
        assert_eq!(lost, [5, 6, 9, 10]);
        assert_eq!(mask.whole_loops(), layout.loops - 4);
        assert_eq!(mask.longest_lost_run(), 2);
        assert!(mask.repairable());
        let k = mask.sigma_factor();
        assert!((k * k - layout.loops as f64 / (layout.loops - 4) as f64).abs() < 1e-12);
    }

    #[test]
    fn too_many_or_too_long_losses_are_not_repairable() {
        let layout = RadarConfig::radartrack().layout();
        let loop_bytes = layout.frame_bytes() / layout.loops;
        let run = |loops: usize| meta(std::iter::once(0..loops * loop_bytes).collect());
        assert!(LoopMask::of(layout, &run(MAX_LOST_RUN_LOOPS)).repairable());
        assert!(!LoopMask::of(layout, &run(MAX_LOST_RUN_LOOPS + 1)).repairable());
        // Every other loop lost: short runs, but half the frame.
        let alternate = (0..layout.loops).step_by(2).map(|l| l * loop_bytes..l * loop_bytes + 1);
        assert!(!LoopMask::of(layout, &meta(alternate.collect())).repairable());
        assert!(
            !LoopMask::of(layout, &meta(std::iter::once(0..layout.frame_bytes()).collect()))
                .repairable()
        );
    }

    #[test]
    fn a_lost_loop_is_rebuilt_exactly_on_a_cubic_in_slow_time() {
        let layout = RadarConfig::radartrack().layout();
        let mut frame = AdcFrame::new(layout);
        let loop_len = layout.sample_count() / layout.loops;
        for (i, s) in frame.samples_mut().iter_mut().enumerate() {
            // A quadratic and a line in slow time: the cubic through four whole loops holds both.
            let l = (i / loop_len) as i16;
            *s = Complex::new(l * (l - 1) / 2, -3 * l);
        }
        let loop_bytes = layout.frame_bytes() / layout.loops;
        for s in &mut frame.samples_mut()[5 * loop_len..7 * loop_len] {
            *s = Complex::new(0, 0);
        }
        // The last loop lost too: copied from the one before it.
        let last = layout.loops - 1;
        let mask = LoopMask::of(
            layout,
            &meta(vec![
                5 * loop_bytes + 100..7 * loop_bytes,
                last * loop_bytes..last * loop_bytes + 8,
            ]),
        );
        assert_eq!(repair_lost_loops(&mut frame, &mask), Some(3));
        assert_eq!(frame.samples()[5 * loop_len], Complex::new(10, -15));
        assert_eq!(frame.samples()[7 * loop_len - 1], Complex::new(15, -18));
        let before = (last - 1) as i16;
        assert_eq!(
            frame.samples()[last * loop_len],
            Complex::new(before * (before - 1) / 2, -3 * before)
        );
        let none = LoopMask::of(layout, &meta(std::iter::once(0..layout.frame_bytes()).collect()));
        assert_eq!(repair_lost_loops(&mut frame, &none), None);
    }
}
