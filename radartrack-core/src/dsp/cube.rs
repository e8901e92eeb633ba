//! Read-only views of the complex data cubes in a [`DspOutput`](super::DspOutput).

use num_complex::Complex;
use radar_hal::FrameLayout;

/// The range spectra of one frame: loop × chirp slot × RX × range bin, the [`AdcFrame`] order with
/// samples replaced by range bins.
///
/// Each spectrum is the Hann-windowed, 1/Σw-normalised forward FFT of one chirp on one RX (see
/// [`DspPlan`](super::DspPlan)); bin k is at range k·`range_resolution_m`. The phase of a reflector's bin
/// grows by 4π·δr/λ when its range grows by δr, which is what the phase estimator reads.
///
/// [`AdcFrame`]: radar_hal::AdcFrame
#[derive(Debug, Clone, Copy)]
pub struct RangeCube<'a> {
    data: &'a [Complex<f32>],
    layout: FrameLayout,
}

impl<'a> RangeCube<'a> {
    pub(super) fn new(data: &'a [Complex<f32>], layout: FrameLayout) -> Self {
        Self { data, layout }
    }

    /// The shape (`samples` = range bins).
    pub fn layout(&self) -> FrameLayout {
        self.layout
    }

    /// The range spectrum of chirp slot `slot` of loop `loop_idx` on RX `rx` (position in the frame's RX
    /// order).
    ///
    /// # Panics
    ///
    /// If an index is outside the layout.
    pub fn spectrum(&self, loop_idx: usize, slot: usize, rx: usize) -> &'a [Complex<f32>] {
        let l = self.layout;
        assert!(
            loop_idx < l.loops && slot < l.slots && rx < l.rx,
            "({loop_idx}, {slot}, {rx}) outside {l:?}"
        );
        let start = l.offset(loop_idx, slot, rx);
        &self.data[start..start + l.samples]
    }

    /// One complex range bin.
    ///
    /// # Panics
    ///
    /// If an index is outside the layout.
    pub fn bin(&self, loop_idx: usize, slot: usize, rx: usize, range_bin: usize) -> Complex<f32> {
        self.spectrum(loop_idx, slot, rx)[range_bin]
    }

    /// The whole cube, flat.
    pub fn as_slice(&self) -> &'a [Complex<f32>] {
        self.data
    }
}
