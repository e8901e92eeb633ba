//! The two hardware traits: controlling a radar and pulling frames from a capture path.

use crate::{AdcFrame, Error, FrameLayout, FrameMeta, RadarConfig};

/// A radar whose chirps and frames can be configured, started and stopped (the IWR1843 over its UART
/// CLI, or the simulated radar).
#[cfg_attr(any(test, feature = "mock"), mockall::automock)]
pub trait RadarControl: Send {
    /// Applies `config`; returns the frame layout the device actually committed to.
    ///
    /// # Errors
    ///
    /// [`ErrorKind::InvalidConfig`](crate::ErrorKind::InvalidConfig) when the device refuses the
    /// configuration, or a transport error.
    fn configure(&mut self, config: &RadarConfig) -> Result<FrameLayout, Error>;

    /// Starts transmitting frames.
    ///
    /// # Errors
    ///
    /// When the device refuses to start or does not answer.
    fn start(&mut self) -> Result<(), Error>;

    /// Stops transmitting. Stopping a stopped radar succeeds.
    ///
    /// # Errors
    ///
    /// When the device does not answer.
    fn stop(&mut self) -> Result<(), Error>;
}

/// A source of raw ADC frames: a capture card, a recorded file, or the simulated radar.
///
/// Frames are pulled: the caller owns the buffer and asks for the next frame when it is ready, which
/// makes back-pressure explicit and tests easy to script.
#[cfg_attr(any(test, feature = "mock"), mockall::automock)]
pub trait FrameSource: Send {
    /// The shape of the frames this source delivers.
    fn layout(&self) -> FrameLayout;

    /// Fills `frame` (reshaped to [`layout`](FrameSource::layout) if needed) with the next frame.
    ///
    /// # Errors
    ///
    /// [`ErrorKind::EndOfStream`](crate::ErrorKind::EndOfStream) after the last frame of a finite
    /// source; [`ErrorKind::Timeout`](crate::ErrorKind::Timeout) when no frame arrived in time;
    /// [`ErrorKind::DataLoss`](crate::ErrorKind::DataLoss) when frames were lost and the source chose
    /// to report it rather than deliver a partial frame; transport errors otherwise.
    fn read_frame(&mut self, frame: &mut AdcFrame) -> Result<FrameMeta, Error>;
}

impl<T: RadarControl + ?Sized> RadarControl for &mut T {
    fn configure(&mut self, config: &RadarConfig) -> Result<FrameLayout, Error> {
        T::configure(self, config)
    }
    fn start(&mut self) -> Result<(), Error> {
        T::start(self)
    }
    fn stop(&mut self) -> Result<(), Error> {
        T::stop(self)
    }
}

impl<T: RadarControl + ?Sized> RadarControl for Box<T> {
    fn configure(&mut self, config: &RadarConfig) -> Result<FrameLayout, Error> {
        T::configure(self, config)
    }
    fn start(&mut self) -> Result<(), Error> {
        T::start(self)
    }
    fn stop(&mut self) -> Result<(), Error> {
        T::stop(self)
    }
}

impl<T: FrameSource + ?Sized> FrameSource for &mut T {
    fn layout(&self) -> FrameLayout {
        T::layout(self)
    }
    fn read_frame(&mut self, frame: &mut AdcFrame) -> Result<FrameMeta, Error> {
        T::read_frame(self, frame)
    }
}

impl<T: FrameSource + ?Sized> FrameSource for Box<T> {
    fn layout(&self) -> FrameLayout {
        T::layout(self)
    }
    fn read_frame(&mut self, frame: &mut AdcFrame) -> Result<FrameMeta, Error> {
        T::read_frame(self, frame)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ErrorKind;

    #[test]
    fn traits_are_object_safe_and_boxed_sources_forward() {
        let layout = FrameLayout { loops: 1, slots: 1, rx: 1, samples: 2 };
        let mut mock = MockFrameSource::new();
        mock.expect_layout().return_const(layout);
        mock.expect_read_frame().returning(|_| Err(Error::end_of_stream()));
        let mut boxed: Box<dyn FrameSource> = Box::new(mock);
        assert_eq!(boxed.layout(), layout);
        let mut frame = AdcFrame::new(layout);
        assert_eq!(boxed.read_frame(&mut frame).unwrap_err().kind(), ErrorKind::EndOfStream);
    }
}
