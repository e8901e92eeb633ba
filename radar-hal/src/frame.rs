//! Frames of ADC samples and what is known about each.

use std::ops::Range;

use num_complex::Complex;

/// The shape of one frame: loops × chirp slots × RX channels × samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct FrameLayout {
    /// Loops per frame (chirps per TX).
    pub loops: usize,
    /// Chirp slots per loop (one TX each).
    pub slots: usize,
    /// RX channels.
    pub rx: usize,
    /// Complex samples per chirp and RX channel.
    pub samples: usize,
}

impl FrameLayout {
    /// Complex samples in one frame.
    pub fn sample_count(&self) -> usize {
        self.loops * self.slots * self.rx * self.samples
    }

    /// Bytes of one frame on the wire (complex 16-bit samples).
    pub fn frame_bytes(&self) -> usize {
        self.sample_count() * 4
    }

    /// Index of the first sample of (`loop_idx`, `slot`, `rx`) in the frame buffer.
    pub fn offset(&self, loop_idx: usize, slot: usize, rx: usize) -> usize {
        ((loop_idx * self.slots + slot) * self.rx + rx) * self.samples
    }
}

/// One frame of raw ADC samples, in the order loop → chirp slot (TX) → RX → sample.
///
/// The caller owns and reuses it: [`FrameSource::read_frame`](crate::FrameSource::read_frame) fills it
/// in place and never allocates per frame.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AdcFrame {
    layout: FrameLayout,
    samples: Vec<Complex<i16>>,
}

impl AdcFrame {
    /// A zeroed frame of `layout`.
    pub fn new(layout: FrameLayout) -> Self {
        Self { layout, samples: vec![Complex::new(0, 0); layout.sample_count()] }
    }

    /// The frame's shape.
    pub fn layout(&self) -> FrameLayout {
        self.layout
    }

    /// Reshapes the buffer to `layout`, reusing its allocation where it is large enough. Samples are
    /// zeroed.
    pub fn reshape(&mut self, layout: FrameLayout) {
        self.layout = layout;
        self.samples.clear();
        self.samples.resize(layout.sample_count(), Complex::new(0, 0));
    }

    /// All samples.
    pub fn samples(&self) -> &[Complex<i16>] {
        &self.samples
    }

    /// All samples, mutable.
    pub fn samples_mut(&mut self) -> &mut [Complex<i16>] {
        &mut self.samples
    }

    /// The samples of one chirp on one RX channel.
    ///
    /// # Panics
    ///
    /// If an index is outside the layout.
    pub fn chirp(&self, loop_idx: usize, slot: usize, rx: usize) -> &[Complex<i16>] {
        self.check_index(loop_idx, slot, rx);
        let start = self.layout.offset(loop_idx, slot, rx);
        &self.samples[start..start + self.layout.samples]
    }

    /// The samples of one chirp on one RX channel, mutable.
    ///
    /// # Panics
    ///
    /// If an index is outside the layout.
    pub fn chirp_mut(&mut self, loop_idx: usize, slot: usize, rx: usize) -> &mut [Complex<i16>] {
        self.check_index(loop_idx, slot, rx);
        let start = self.layout.offset(loop_idx, slot, rx);
        &mut self.samples[start..start + self.layout.samples]
    }

    fn check_index(&self, loop_idx: usize, slot: usize, rx: usize) {
        let l = self.layout;
        assert!(
            loop_idx < l.loops && slot < l.slots && rx < l.rx,
            "chirp ({loop_idx}, {slot}, {rx}) outside layout {l:?}"
        );
    }
}

/// What a source knows about one frame it delivered.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FrameMeta {
    /// Frame number since the stream started (0-based; gaps mean frames were dropped).
    pub index: u64,
    /// When the frame was taken, s: Unix time for live captures, time since the stream's first
    /// frame for simulated and replayed sources.
    pub timestamp_s: f64,
    /// Byte ranges of the frame (offsets into its wire bytes) that were not received and were
    /// zero-filled. Empty for a complete frame.
    pub zero_filled: Vec<Range<usize>>,
}

impl FrameMeta {
    /// Whether every byte of the frame arrived.
    pub fn is_complete(&self) -> bool {
        self.zero_filled.is_empty()
    }

    /// Number of zero-filled bytes.
    pub fn zero_filled_bytes(&self) -> usize {
        self.zero_filled.iter().map(|r| r.end - r.start).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chirp_order_is_loop_slot_rx_sample() {
        let layout = FrameLayout { loops: 2, slots: 3, rx: 4, samples: 8 };
        let mut frame = AdcFrame::new(layout);
        frame.chirp_mut(1, 2, 3)[0] = Complex::new(7, -7);
        let (l, s, r) = (1, 2, 3);
        let flat = ((l * 3 + s) * 4 + r) * 8;
        assert_eq!(frame.samples()[flat], Complex::new(7, -7));
        assert_eq!(layout.frame_bytes(), 2 * 3 * 4 * 8 * 4);
    }

    #[test]
    fn meta_counts_zero_filled_bytes() {
        let meta = FrameMeta { index: 3, timestamp_s: 0.3, zero_filled: vec![0..10, 20..25] };
        assert!(!meta.is_complete());
        assert_eq!(meta.zero_filled_bytes(), 15);
    }
}
