//! The DCA1000EVM UDP wire protocol: zero-copy packet views and builders.
//!
//! Every field is little-endian and packed (TI `rf_api.h` declares the structures under
//! `#pragma pack(1)`). Three packet kinds travel:
//!
//! - [`CommandPacket`]: host → card config port: header, command code, payload size, payload, footer;
//! - [`ResponsePacket`]: card → host config port, 8 bytes: header, echoed code, status, footer;
//! - [`DataPacket`]: card → host data port: sequence number, 48-bit byte count, raw LVDS payload.
//!
//! The views follow smoltcp's `wire` module: `new_unchecked` wraps any buffer, `new_checked` also
//! validates lengths (and header/footer for control packets), getters read fields in place and setters
//! exist only for mutable buffers. Each typed command ([`RecordStart`], [`ConfigureFpga`], …) implements
//! [`Command`].

mod commands;
mod control;
mod data;

pub use self::{
    commands::{
        AsyncEvent, AsyncStatus, CaptureMode, Command, ConfigureEeprom, ConfigureFpga,
        ConfigurePackets, DataFormat, EepromConfig, FpgaConfig, FpgaVersion, LogMode, LvdsLanes,
        PacketConfig, ReadFpgaVersion, RecordStart, RecordStop, ResetFpga, ResetRadar,
        SystemConnect, TransferMode,
    },
    control::{CommandCode, CommandPacket, CommandRepr, ResponsePacket, ResponseRepr},
    data::{DataPacket, DataRepr},
};

/// First 16-bit word of every command and response packet (TI DCA1000 CLI `rf_api.h`; reference
/// note §A.2).
pub const HEADER: u16 = 0xA55A;

/// Last 16-bit word of every command and response packet (TI DCA1000 CLI `rf_api.h`; reference
/// note §A.2).
pub const FOOTER: u16 = 0xEEAA;

/// Largest command payload the card accepts (TI DCA1000 CLI `rf_api.h` `MAX_DATA_BYTES`; reference
/// note §A.2).
pub const MAX_COMMAND_PAYLOAD_BYTES: usize = 504;

/// Bytes of a command packet around its payload: header, code, size, footer.
pub const COMMAND_OVERHEAD_BYTES: usize = 8;

/// Bytes of a response packet: header, echoed code, status, footer (TI `rf_api.h` response
/// structure; reference note §A.3).
pub const RESPONSE_BYTES: usize = 8;

/// Bytes of a data packet's header: u32 sequence number and u48 byte count (TI DCA1000 CLI
/// `recorddatarecv.cpp`, which strips these 10 bytes before writing; reference note §A.6).
pub const DATA_HEADER_BYTES: usize = 10;

/// Largest data payload the FPGA sends (TI DCA1000 CLI `recorddatarecv.cpp`, 1456 bytes per packet;
/// observed in the fixture pcap as 1466-byte UDP payloads).
pub const MAX_DATA_PAYLOAD_BYTES: usize = 1456;

/// Largest byte count a data packet can carry (48 bits).
pub const MAX_BYTE_COUNT: u64 = (1 << 48) - 1;

type Field = core::ops::Range<usize>;

fn read_u16(buf: &[u8], field: Field) -> u16 {
    u16::from_le_bytes([buf[field.start], buf[field.start + 1]])
}

fn write_u16(buf: &mut [u8], field: Field, value: u16) {
    buf[field].copy_from_slice(&value.to_le_bytes());
}

#[cfg(test)]
mod tests;
