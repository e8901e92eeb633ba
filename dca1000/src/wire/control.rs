//! Command and response packets on the config port.

use std::fmt;

use super::{
    COMMAND_OVERHEAD_BYTES, FOOTER, HEADER, MAX_COMMAND_PAYLOAD_BYTES, RESPONSE_BYTES, read_u16,
    write_u16,
};
use crate::WireError;

/// The command codes of the DCA1000 FPGA (TI DCA1000 CLI `rf_api.h`; reference note §A.4), each
/// documented with TI's name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u16)]
#[non_exhaustive]
pub enum CommandCode {
    /// RESET_FPGA: re-initialises the FPGA and resets its packet counters.
    ResetFpga = 0x01,
    /// RESET_AR_DEV: resets (reboots) the radar, presumably through the 60-pin connector's reset line.
    ResetRadar = 0x02,
    /// CONFIG_FPGA_GEN: log mode, LVDS lanes, transfer and capture mode, data format.
    ConfigFpga = 0x03,
    /// CONFIG_EEPROM: writes addresses and ports into the card's EEPROM.
    ConfigEeprom = 0x04,
    /// RECORD_START: starts LVDS → Ethernet streaming.
    RecordStart = 0x05,
    /// RECORD_STOP: stops streaming.
    RecordStop = 0x06,
    /// PLAYBACK_START (playback mode only).
    PlaybackStart = 0x07,
    /// PLAYBACK_STOP (playback mode only).
    PlaybackStop = 0x08,
    /// SYSTEM_CONNECT: the aliveness ping.
    SystemConnect = 0x09,
    /// SYSTEM_ERROR: sent unsolicited by the card with an [`AsyncStatus`](super::AsyncStatus) bitmask.
    AsyncStatus = 0x0A,
    /// CONFIG_PACKET_DATA: packet size and inter-packet delay.
    ConfigPackets = 0x0B,
    /// CONFIG_DATA_MODE_AR_DEV (unused).
    ConfigDataModeRadar = 0x0C,
    /// INIT_FPGA_PLAYBACK (unused).
    InitFpgaPlayback = 0x0D,
    /// READ_FPGA_VERSION: the version comes back in the status field.
    ReadFpgaVersion = 0x0E,
}

impl CommandCode {
    /// TI's name for the command.
    pub fn ti_name(self) -> &'static str {
        match self {
            Self::ResetFpga => "RESET_FPGA",
            Self::ResetRadar => "RESET_AR_DEV",
            Self::ConfigFpga => "CONFIG_FPGA_GEN",
            Self::ConfigEeprom => "CONFIG_EEPROM",
            Self::RecordStart => "RECORD_START",
            Self::RecordStop => "RECORD_STOP",
            Self::PlaybackStart => "PLAYBACK_START",
            Self::PlaybackStop => "PLAYBACK_STOP",
            Self::SystemConnect => "SYSTEM_CONNECT",
            Self::AsyncStatus => "SYSTEM_ERROR",
            Self::ConfigPackets => "CONFIG_PACKET_DATA",
            Self::ConfigDataModeRadar => "CONFIG_DATA_MODE_AR_DEV",
            Self::InitFpgaPlayback => "INIT_FPGA_PLAYBACK",
            Self::ReadFpgaVersion => "READ_FPGA_VERSION",
        }
    }
}

impl fmt::Display for CommandCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} ({:#04x})", self.ti_name(), u16::from(*self))
    }
}

impl From<CommandCode> for u16 {
    fn from(code: CommandCode) -> Self {
        code as u16
    }
}

impl TryFrom<u16> for CommandCode {
    type Error = WireError;

    fn try_from(value: u16) -> Result<Self, WireError> {
        Ok(match value {
            0x01 => Self::ResetFpga,
            0x02 => Self::ResetRadar,
            0x03 => Self::ConfigFpga,
            0x04 => Self::ConfigEeprom,
            0x05 => Self::RecordStart,
            0x06 => Self::RecordStop,
            0x07 => Self::PlaybackStart,
            0x08 => Self::PlaybackStop,
            0x09 => Self::SystemConnect,
            0x0A => Self::AsyncStatus,
            0x0B => Self::ConfigPackets,
            0x0C => Self::ConfigDataModeRadar,
            0x0D => Self::InitFpgaPlayback,
            0x0E => Self::ReadFpgaVersion,
            other => return Err(WireError::UnknownCommand(other)),
        })
    }
}

mod field {
    pub(super) type Field = core::ops::Range<usize>;
    pub(super) const HEADER: Field = 0..2;
    pub(super) const CODE: Field = 2..4;
    pub(super) const SIZE: Field = 4..6;
    pub(super) const PAYLOAD_START: usize = 6;
    pub(super) const STATUS: Field = 4..6;
    pub(super) const RESPONSE_FOOTER: Field = 6..8;
}

/// A view of a command packet (host → card).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CommandPacket<T: AsRef<[u8]>> {
    buffer: T,
}

impl<T: AsRef<[u8]>> CommandPacket<T> {
    /// Wraps `buffer` without checking it; accessors may panic on a short buffer.
    pub fn new_unchecked(buffer: T) -> Self {
        Self { buffer }
    }

    /// Wraps `buffer` after checking its length, header, payload size and footer.
    ///
    /// # Errors
    ///
    /// [`WireError`] naming the first thing that is wrong.
    pub fn new_checked(buffer: T) -> Result<Self, WireError> {
        let packet = Self::new_unchecked(buffer);
        packet.check()?;
        Ok(packet)
    }

    fn check(&self) -> Result<(), WireError> {
        let buf = self.buffer.as_ref();
        if buf.len() < COMMAND_OVERHEAD_BYTES {
            return Err(WireError::Truncated {
                what: "command",
                len: buf.len(),
                need: COMMAND_OVERHEAD_BYTES,
            });
        }
        if self.header() != HEADER {
            return Err(WireError::BadHeader { what: "command", found: self.header() });
        }
        let size = usize::from(self.payload_len());
        if size > MAX_COMMAND_PAYLOAD_BYTES {
            return Err(WireError::PayloadTooLong {
                what: "command",
                len: size,
                max: MAX_COMMAND_PAYLOAD_BYTES,
            });
        }
        let need = COMMAND_OVERHEAD_BYTES + size;
        if buf.len() < need {
            return Err(WireError::Truncated { what: "command", len: buf.len(), need });
        }
        if self.footer() != FOOTER {
            return Err(WireError::BadFooter { what: "command", found: self.footer() });
        }
        Ok(())
    }

    /// The header word (0xA55A on a valid packet).
    pub fn header(&self) -> u16 {
        read_u16(self.buffer.as_ref(), field::HEADER)
    }

    /// The raw command code.
    pub fn code_raw(&self) -> u16 {
        read_u16(self.buffer.as_ref(), field::CODE)
    }

    /// The command code.
    ///
    /// # Errors
    ///
    /// [`WireError::UnknownCommand`] for a code this crate does not know.
    pub fn code(&self) -> Result<CommandCode, WireError> {
        CommandCode::try_from(self.code_raw())
    }

    /// The payload size field.
    pub fn payload_len(&self) -> u16 {
        read_u16(self.buffer.as_ref(), field::SIZE)
    }

    /// The payload.
    pub fn payload(&self) -> &[u8] {
        let start = field::PAYLOAD_START;
        &self.buffer.as_ref()[start..start + usize::from(self.payload_len())]
    }

    /// The footer word (0xEEAA on a valid packet).
    pub fn footer(&self) -> u16 {
        let end = field::PAYLOAD_START + usize::from(self.payload_len());
        read_u16(self.buffer.as_ref(), end..end + 2)
    }

    /// Total bytes of the packet as its size field says.
    pub fn total_len(&self) -> usize {
        COMMAND_OVERHEAD_BYTES + usize::from(self.payload_len())
    }

    /// The underlying buffer.
    pub fn into_inner(self) -> T {
        self.buffer
    }
}

impl<T: AsRef<[u8]> + AsMut<[u8]>> CommandPacket<T> {
    /// Sets the header word.
    pub fn set_header(&mut self, value: u16) {
        write_u16(self.buffer.as_mut(), field::HEADER, value);
    }

    /// Sets the command code.
    pub fn set_code(&mut self, value: u16) {
        write_u16(self.buffer.as_mut(), field::CODE, value);
    }

    /// Sets the payload size field.
    pub fn set_payload_len(&mut self, value: u16) {
        write_u16(self.buffer.as_mut(), field::SIZE, value);
    }

    /// The payload, mutable (sized by the size field).
    pub fn payload_mut(&mut self) -> &mut [u8] {
        let start = field::PAYLOAD_START;
        let len = usize::from(self.payload_len());
        &mut self.buffer.as_mut()[start..start + len]
    }

    /// Sets the footer word (after the payload, so set the size first).
    pub fn set_footer(&mut self, value: u16) {
        let end = field::PAYLOAD_START + usize::from(self.payload_len());
        write_u16(self.buffer.as_mut(), end..end + 2, value);
    }
}

/// A parsed command packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CommandRepr<'a> {
    /// The raw command code.
    pub code: u16,
    /// The payload.
    pub payload: &'a [u8],
}

impl<'a> CommandRepr<'a> {
    /// Parses a checked packet.
    pub fn parse<T: AsRef<[u8]> + ?Sized>(packet: &'a CommandPacket<&'a T>) -> Self {
        Self { code: packet.code_raw(), payload: packet.payload() }
    }

    /// Bytes [`emit`](Self::emit) writes.
    pub fn buffer_len(&self) -> usize {
        COMMAND_OVERHEAD_BYTES + self.payload.len()
    }

    /// Writes the packet into the front of `buf`; returns its length.
    ///
    /// # Errors
    ///
    /// [`WireError::PayloadTooLong`] or [`WireError::Truncated`] when it does not fit.
    pub fn emit(&self, buf: &mut [u8]) -> Result<usize, WireError> {
        if self.payload.len() > MAX_COMMAND_PAYLOAD_BYTES {
            return Err(WireError::PayloadTooLong {
                what: "command",
                len: self.payload.len(),
                max: MAX_COMMAND_PAYLOAD_BYTES,
            });
        }
        let len = self.buffer_len();
        let Some(buf) = buf.get_mut(..len) else {
            return Err(WireError::Truncated { what: "command buffer", len: buf.len(), need: len });
        };
        let mut packet = CommandPacket::new_unchecked(buf);
        packet.set_header(HEADER);
        packet.set_code(self.code);
        // Cannot truncate: the length was checked against MAX_COMMAND_PAYLOAD_BYTES above.
        packet.set_payload_len(self.payload.len() as u16);
        packet.payload_mut().copy_from_slice(self.payload);
        packet.set_footer(FOOTER);
        Ok(len)
    }
}

/// A view of a response packet (card → host), 8 bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ResponsePacket<T: AsRef<[u8]>> {
    buffer: T,
}

impl<T: AsRef<[u8]>> ResponsePacket<T> {
    /// Wraps `buffer` without checking it.
    pub fn new_unchecked(buffer: T) -> Self {
        Self { buffer }
    }

    /// Wraps `buffer` after checking its length, header and footer. Bytes past the eighth (Ethernet
    /// padding in a raw capture) are ignored.
    ///
    /// # Errors
    ///
    /// [`WireError`] naming the first thing that is wrong.
    pub fn new_checked(buffer: T) -> Result<Self, WireError> {
        let packet = Self::new_unchecked(buffer);
        let len = packet.buffer.as_ref().len();
        if len < RESPONSE_BYTES {
            return Err(WireError::Truncated { what: "response", len, need: RESPONSE_BYTES });
        }
        if packet.header() != HEADER {
            return Err(WireError::BadHeader { what: "response", found: packet.header() });
        }
        if packet.footer() != FOOTER {
            return Err(WireError::BadFooter { what: "response", found: packet.footer() });
        }
        Ok(packet)
    }

    /// The header word.
    pub fn header(&self) -> u16 {
        read_u16(self.buffer.as_ref(), field::HEADER)
    }

    /// The echoed raw command code.
    pub fn code_raw(&self) -> u16 {
        read_u16(self.buffer.as_ref(), field::CODE)
    }

    /// The echoed command code.
    ///
    /// # Errors
    ///
    /// [`WireError::UnknownCommand`] for a code this crate does not know.
    pub fn code(&self) -> Result<CommandCode, WireError> {
        CommandCode::try_from(self.code_raw())
    }

    /// The status word: 0 success, 1 failure, the version for READ_FPGA_VERSION, a bitmask for the
    /// unsolicited async status.
    pub fn status(&self) -> u16 {
        read_u16(self.buffer.as_ref(), field::STATUS)
    }

    /// The footer word.
    pub fn footer(&self) -> u16 {
        read_u16(self.buffer.as_ref(), field::RESPONSE_FOOTER)
    }
}

impl<T: AsRef<[u8]> + AsMut<[u8]>> ResponsePacket<T> {
    /// Sets the header word.
    pub fn set_header(&mut self, value: u16) {
        write_u16(self.buffer.as_mut(), field::HEADER, value);
    }

    /// Sets the command code.
    pub fn set_code(&mut self, value: u16) {
        write_u16(self.buffer.as_mut(), field::CODE, value);
    }

    /// Sets the status word.
    pub fn set_status(&mut self, value: u16) {
        write_u16(self.buffer.as_mut(), field::STATUS, value);
    }

    /// Sets the footer word.
    pub fn set_footer(&mut self, value: u16) {
        write_u16(self.buffer.as_mut(), field::RESPONSE_FOOTER, value);
    }
}

/// A parsed response packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ResponseRepr {
    /// The echoed raw command code.
    pub code: u16,
    /// The status word.
    pub status: u16,
}

impl ResponseRepr {
    /// Parses a checked packet.
    pub fn parse<T: AsRef<[u8]>>(packet: &ResponsePacket<T>) -> Self {
        Self { code: packet.code_raw(), status: packet.status() }
    }

    /// The 8 bytes of the packet.
    pub fn to_bytes(&self) -> [u8; RESPONSE_BYTES] {
        let mut buf = [0u8; RESPONSE_BYTES];
        let mut packet = ResponsePacket::new_unchecked(&mut buf[..]);
        packet.set_header(HEADER);
        packet.set_code(self.code);
        packet.set_status(self.status);
        packet.set_footer(FOOTER);
        buf
    }
}
