//! Capture file formats, each reader a [`radar_hal::FrameSource`].
//!
//! | Format | Reader | Gaps known? |
//! |---|---|---|
//! | our capture directory (`adc_data.bin`, `frames.csv`, `capture.toml`) | [`CaptureDirReader`] / [`CaptureWriter`] | yes (`gaps.csv`) |
//! | mmWave Studio `adc_data.bin` (reordered, zero-filled payload stream) | [`RawStreamReader::studio_adc_data`] | no: zero-fill is invisible |
//! | TI DCA1000 CLI `<prefix>_Raw_<n>.bin` (split files, optionally reordered) | [`RawStreamReader::ti_cli`] | no |
//! | mmWave Studio `adc_data_Raw_0.bin` (14-byte header per packet) | [`StudioRawReader`] | yes, from byte counts |
//! | pcap / pcapng of DCA1000 traffic | [`PcapFrameReader`] | yes, from byte counts |
//!
//! Readers take the frame layout and I/Q order from a [`radar_hal::RadarConfig`] the caller parsed.
//! A trailing partial frame is a warning and a statistic, never an error.

mod capture_dir;
mod packets;
mod pcap;
mod raw_stream;

use radar_hal::{AdcFrame, FrameLayout, FrameMeta, IqOrder};

pub use self::{
    capture_dir::{
        CaptureDirReader, CaptureInfo, CaptureStatus, CaptureWriter, FrameRecord, WrittenCounts,
    },
    packets::{PcapFrameReader, StudioRawReader},
    pcap::{PcapUdpReader, UdpDatagram},
    raw_stream::RawStreamReader,
};
use crate::Error;

/// A source that can hand out a frame's raw wire bytes (SDK LVDS layout) without decoding them, so
/// converting between formats is a copy.
pub trait RawFrameSource: radar_hal::FrameSource {
    /// Fills `bytes` (resized to the frame size) with the next frame's wire bytes.
    ///
    /// # Errors
    ///
    /// [`Error::EndOfStream`] after the last frame; I/O and format errors otherwise.
    fn read_raw_frame(&mut self, bytes: &mut Vec<u8>) -> Result<FrameMeta, Error>;
}

/// Decodes wire bytes into `frame`, reshaping it to `layout` first if needed.
pub(crate) fn decode_into(
    bytes: &[u8],
    layout: FrameLayout,
    iq_order: IqOrder,
    frame: &mut AdcFrame,
) -> Result<(), radar_hal::Error> {
    if frame.layout() != layout {
        frame.reshape(layout);
    }
    radar_hal::wire::decode(bytes, iq_order, frame.samples_mut())
}

/// Implements [`radar_hal::FrameSource`] for a [`RawFrameSource`] with `layout`, `iq_order` and a
/// `scratch: Vec<u8>` field.
macro_rules! frame_source_via_raw {
    ($ty:ty) => {
        impl radar_hal::FrameSource for $ty {
            fn layout(&self) -> radar_hal::FrameLayout {
                self.layout
            }
            fn read_frame(
                &mut self,
                frame: &mut radar_hal::AdcFrame,
            ) -> Result<radar_hal::FrameMeta, radar_hal::Error> {
                let mut scratch = std::mem::take(&mut self.scratch);
                let result = crate::format::RawFrameSource::read_raw_frame(self, &mut scratch);
                let decoded = match result {
                    Ok(meta) => {
                        crate::format::decode_into(&scratch, self.layout, self.iq_order, frame)
                            .map(|()| meta)
                    }
                    Err(err) => Err(err.into()),
                };
                self.scratch = scratch;
                decoded
            }
        }
    };
}
pub(crate) use frame_source_via_raw;

#[cfg(test)]
mod tests;
