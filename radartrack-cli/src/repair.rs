//! `estimate --allow-incomplete`: an incomplete frame's lost chirp loops rebuilt from the whole loops
//! around them, so both estimators can use the frame.
//!
//! A lost packet zero-fills part of a chirp. Left as zeros it ruins that chirp's range FFT in every
//! range bin, and the Doppler fit then sees hundreds of false points; the Doppler method cannot use
//! such a frame as it is. Over one loop (one chirp per TX, a few hundred µs) a reflector's phase
//! advances by a fraction of a radian, so the samples of a lost loop are close to the straight line
//! between the same samples of the nearest whole loops before and after it: this module writes that
//! line. The estimate keeps `complete: false`.

use radar_hal::{AdcFrame, Complex, FrameMeta};

/// Rebuilds the loops of `frame` that `meta` lists as (partly) zero-filled by interpolating, sample by
/// sample, between the nearest whole loops (copying the nearest one at the frame's ends). Returns the
/// number of loops rebuilt, or `None` (leaving the frame alone) when more than `max_lost_fraction` of
/// the loops were hit or none is whole.
pub(crate) fn fill_lost_loops(
    frame: &mut AdcFrame,
    meta: &FrameMeta,
    max_lost_fraction: f64,
) -> Option<usize> {
    let layout = frame.layout();
    let loops = layout.loops;
    if loops == 0 {
        return None;
    }
    let loop_len = layout.sample_count() / loops;
    let loop_bytes = layout.frame_bytes() / loops;
    if loop_len == 0 || loop_bytes == 0 {
        return None;
    }
    let mut lost = vec![false; loops];
    for range in meta.zero_filled.iter().filter(|r| r.start < r.end) {
        let first = range.start / loop_bytes;
        let last = ((range.end - 1) / loop_bytes).min(loops - 1);
        for l in lost.iter_mut().take(last + 1).skip(first) {
            *l = true;
        }
    }
    let lost_count = lost.iter().filter(|&&l| l).count();
    if lost_count == loops || lost_count as f64 > max_lost_fraction * loops as f64 {
        return None;
    }
    let samples = frame.samples_mut();
    let mut before = vec![Complex::new(0i16, 0i16); loop_len];
    let mut after = before.clone();
    for l in (0..loops).filter(|&l| lost[l]) {
        let prev = (0..l).rev().find(|&k| !lost[k]);
        let next = (l + 1..loops).find(|&k| !lost[k]);
        let (a, b, w) = match (prev, next) {
            (Some(p), Some(n)) => (p, n, (l - p) as f32 / (n - p) as f32),
            (Some(p), None) => (p, p, 0.0),
            (None, Some(n)) => (n, n, 0.0),
            (None, None) => return None,
        };
        before.copy_from_slice(&samples[a * loop_len..(a + 1) * loop_len]);
        after.copy_from_slice(&samples[b * loop_len..(b + 1) * loop_len]);
        let target = &mut samples[l * loop_len..(l + 1) * loop_len];
        for ((t, x), y) in target.iter_mut().zip(&before).zip(&after) {
            let mix = |u: i16, v: i16| {
                (f32::from(u) * (1.0 - w) + f32::from(v) * w).round().clamp(-32768.0, 32767.0)
                    as i16
            };
            *t = Complex::new(mix(x.re, y.re), mix(x.im, y.im));
        }
    }
    Some(lost_count)
}

#[cfg(test)]
mod tests {
    use radar_hal::RadarConfig;

    use super::*;

    #[test]
    fn a_lost_loop_is_the_line_between_its_whole_neighbours() {
        let layout = RadarConfig::radartrack().layout();
        let mut frame = AdcFrame::new(layout);
        let loop_len = layout.sample_count() / layout.loops;
        for (i, s) in frame.samples_mut().iter_mut().enumerate() {
            let l = (i / loop_len) as i16;
            *s = Complex::new(10 * l, -3 * l);
        }
        let loop_bytes = layout.frame_bytes() / layout.loops;
        // Part of loop 5 and all of loop 6 lost, zero-filled.
        let lost = 5 * loop_bytes + 100..7 * loop_bytes;
        for s in &mut frame.samples_mut()[5 * loop_len..7 * loop_len] {
            *s = Complex::new(0, 0);
        }
        let meta = FrameMeta { index: 0, timestamp_s: 0.0, zero_filled: vec![lost] };
        assert_eq!(fill_lost_loops(&mut frame, &meta, 0.1), Some(2));
        assert_eq!(frame.samples()[5 * loop_len], Complex::new(50, -15));
        assert_eq!(frame.samples()[7 * loop_len - 1], Complex::new(60, -18));
        let half = std::iter::once(0..layout.frame_bytes() / 2).collect();
        let too_much = FrameMeta { index: 0, timestamp_s: 0.0, zero_filled: half };
        assert_eq!(fill_lost_loops(&mut frame, &too_much, 0.1), None);
    }
}
