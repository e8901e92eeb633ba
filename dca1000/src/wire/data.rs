//! Data packets on the data port.

use super::{DATA_HEADER_BYTES, MAX_BYTE_COUNT, MAX_DATA_PAYLOAD_BYTES};
use crate::WireError;

mod field {
    pub(super) type Field = core::ops::Range<usize>;
    pub(super) const SEQ: Field = 0..4;
    pub(super) const BYTE_COUNT: Field = 4..10;
    pub(super) const PAYLOAD_START: usize = 10;
}

/// A view of a data packet: u32 sequence number, u48 count of payload bytes sent before this packet,
/// then up to [`MAX_DATA_PAYLOAD_BYTES`] of raw LVDS data.
///
/// # Examples
///
/// ```
/// use dca1000::wire::DataPacket;
///
/// let bytes = [1, 0, 0, 0, 0xb0, 0x05, 0, 0, 0, 0, 0xaa, 0xbb];
/// let packet = DataPacket::new_checked(&bytes[..])?;
/// assert_eq!((packet.seq(), packet.byte_count(), packet.payload()), (1, 1456, &[0xaa, 0xbb][..]));
/// # Ok::<(), dca1000::WireError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DataPacket<T: AsRef<[u8]>> {
    buffer: T,
}

impl<T: AsRef<[u8]>> DataPacket<T> {
    /// Wraps `buffer` without checking it; accessors may panic on a buffer under 10 bytes.
    pub fn new_unchecked(buffer: T) -> Self {
        Self { buffer }
    }

    /// Wraps `buffer` after checking that it holds a header and at most
    /// [`MAX_DATA_PAYLOAD_BYTES`] of payload.
    ///
    /// # Errors
    ///
    /// [`WireError::Truncated`] or [`WireError::PayloadTooLong`].
    pub fn new_checked(buffer: T) -> Result<Self, WireError> {
        let len = buffer.as_ref().len();
        if len < DATA_HEADER_BYTES {
            return Err(WireError::Truncated { what: "data", len, need: DATA_HEADER_BYTES });
        }
        if len - DATA_HEADER_BYTES > MAX_DATA_PAYLOAD_BYTES {
            return Err(WireError::PayloadTooLong {
                what: "data",
                len: len - DATA_HEADER_BYTES,
                max: MAX_DATA_PAYLOAD_BYTES,
            });
        }
        Ok(Self { buffer })
    }

    /// The sequence number (1 for the first packet after RESET_FPGA).
    pub fn seq(&self) -> u32 {
        let b = &self.buffer.as_ref()[field::SEQ];
        u32::from_le_bytes([b[0], b[1], b[2], b[3]])
    }

    /// Payload bytes the card sent before this packet since its counters were reset.
    pub fn byte_count(&self) -> u64 {
        let b = &self.buffer.as_ref()[field::BYTE_COUNT];
        u64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], 0, 0])
    }

    /// The raw LVDS payload.
    pub fn payload(&self) -> &[u8] {
        &self.buffer.as_ref()[field::PAYLOAD_START..]
    }

    /// The underlying buffer.
    pub fn into_inner(self) -> T {
        self.buffer
    }
}

impl<T: AsRef<[u8]> + AsMut<[u8]>> DataPacket<T> {
    /// Sets the sequence number.
    pub fn set_seq(&mut self, value: u32) {
        self.buffer.as_mut()[field::SEQ].copy_from_slice(&value.to_le_bytes());
    }

    /// Sets the byte count; only the low 48 bits are kept.
    pub fn set_byte_count(&mut self, value: u64) {
        let bytes = (value & MAX_BYTE_COUNT).to_le_bytes();
        self.buffer.as_mut()[field::BYTE_COUNT].copy_from_slice(&bytes[..6]);
    }

    /// The payload, mutable.
    pub fn payload_mut(&mut self) -> &mut [u8] {
        &mut self.buffer.as_mut()[field::PAYLOAD_START..]
    }
}

/// A parsed data packet header.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct DataRepr {
    /// Sequence number.
    pub seq: u32,
    /// Byte count (48 bits).
    pub byte_count: u64,
}

impl DataRepr {
    /// Parses a checked packet.
    pub fn parse<T: AsRef<[u8]>>(packet: &DataPacket<T>) -> Self {
        Self { seq: packet.seq(), byte_count: packet.byte_count() }
    }

    /// Writes header and `payload` into the front of `buf`; returns the packet length.
    ///
    /// # Errors
    ///
    /// [`WireError::PayloadTooLong`] for a payload over [`MAX_DATA_PAYLOAD_BYTES`],
    /// [`WireError::Truncated`] when `buf` is too small.
    pub fn emit(&self, payload: &[u8], buf: &mut [u8]) -> Result<usize, WireError> {
        if payload.len() > MAX_DATA_PAYLOAD_BYTES {
            return Err(WireError::PayloadTooLong {
                what: "data",
                len: payload.len(),
                max: MAX_DATA_PAYLOAD_BYTES,
            });
        }
        let len = DATA_HEADER_BYTES + payload.len();
        let Some(buf) = buf.get_mut(..len) else {
            return Err(WireError::Truncated { what: "data buffer", len: buf.len(), need: len });
        };
        let mut packet = DataPacket::new_unchecked(buf);
        packet.set_seq(self.seq);
        packet.set_byte_count(self.byte_count);
        packet.payload_mut().copy_from_slice(payload);
        Ok(len)
    }
}
