//! A deterministic frame source for the emulator, tests and benchmarks.

use radar_hal::{AdcFrame, Complex, Error, FrameLayout, FrameMeta, FrameSource, IqOrder};

/// Frames of deterministic pseudo-random samples: sample *k* of frame *i* depends on the seed, *i* and
/// *k*, never repeats with the 1456-byte packet period, so any misplaced byte shows.
///
/// # Examples
///
/// ```
/// use dca1000::emulator::PatternSource;
/// use radar_hal::{AdcFrame, FrameLayout, FrameSource as _, IqOrder};
///
/// let layout = FrameLayout { loops: 1, slots: 1, rx: 1, samples: 4 };
/// let mut source = PatternSource::new(layout, Some(1), 7);
/// let mut frame = AdcFrame::new(layout);
/// source.read_frame(&mut frame)?;
/// assert_eq!(PatternSource::new(layout, None, 7).frame_bytes(0, IqOrder::QFirst).len(), 16);
/// assert!(source.read_frame(&mut frame).is_err()); // one frame only
/// # Ok::<(), radar_hal::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct PatternSource {
    layout: FrameLayout,
    limit: Option<u64>,
    seed: u64,
    next: u64,
}

impl PatternSource {
    /// `limit` frames (none: endless) of `layout` from `seed`.
    pub fn new(layout: FrameLayout, limit: Option<u64>, seed: u64) -> Self {
        Self { layout, limit, seed, next: 0 }
    }

    /// Fills `frame` with frame `index`.
    pub fn fill(&self, index: u64, frame: &mut AdcFrame) {
        if frame.layout() != self.layout {
            frame.reshape(self.layout);
        }
        let base = (self.seed.wrapping_mul(0x9E37_79B9) ^ index.wrapping_mul(40_503)) as u32;
        for (k, s) in frame.samples_mut().iter_mut().enumerate() {
            let h = (k as u32).wrapping_mul(2_654_435_761).wrapping_add(base);
            let g = h.rotate_left(13).wrapping_mul(0x85EB_CA6B);
            *s = Complex::new((h >> 16) as i16, (g >> 16) as i16);
        }
    }

    /// The wire bytes of frame `index` in `order`.
    pub fn frame_bytes(&self, index: u64, order: IqOrder) -> Vec<u8> {
        let mut frame = AdcFrame::new(self.layout);
        self.fill(index, &mut frame);
        let mut bytes = vec![0; self.layout.frame_bytes()];
        // The buffer is sized from the same layout, so encoding cannot fail.
        let _ = radar_hal::wire::encode(frame.samples(), order, &mut bytes);
        bytes
    }
}

impl FrameSource for PatternSource {
    fn layout(&self) -> FrameLayout {
        self.layout
    }

    fn read_frame(&mut self, frame: &mut AdcFrame) -> Result<FrameMeta, Error> {
        if self.limit.is_some_and(|limit| self.next >= limit) {
            return Err(Error::end_of_stream());
        }
        let index = self.next;
        self.fill(index, frame);
        self.next += 1;
        Ok(FrameMeta { index, timestamp_s: 0.0, zero_filled: Vec::new() })
    }
}
