//! The typed commands, their payloads and the decoded status words.

use std::{fmt, net::Ipv4Addr};

use super::{CommandCode, CommandRepr};
use crate::{Error, WireError};

/// Bytes of the largest typed payload ([`EepromConfig`]).
const MAX_TYPED_PAYLOAD_BYTES: usize = 18;

/// One DCA1000 command: its code, payload and how its response's status decodes.
///
/// Modelled on probe-rs's CMSIS-DAP `Request`: the client is generic over it, so a new command is one
/// type, not a new client method.
pub trait Command {
    /// The command code on the wire.
    const CODE: CommandCode;
    /// What a successful response decodes to.
    type Response;

    /// Writes the payload into `buf` (at least 18 bytes); returns its length. Most commands have none.
    ///
    /// # Errors
    ///
    /// [`WireError::Truncated`] when `buf` is too small.
    fn encode_payload(&self, buf: &mut [u8]) -> Result<usize, WireError> {
        let _ = buf;
        Ok(0)
    }

    /// Writes the whole command packet into `buf`; returns its length.
    ///
    /// # Errors
    ///
    /// [`WireError::Truncated`] when `buf` is too small.
    fn encode(&self, buf: &mut [u8]) -> Result<usize, WireError> {
        let mut payload = [0u8; MAX_TYPED_PAYLOAD_BYTES];
        let len = self.encode_payload(&mut payload)?;
        CommandRepr { code: Self::CODE.into(), payload: &payload[..len] }.emit(buf)
    }

    /// Decodes the response's status word; `Err(status)` when it says the command failed.
    ///
    /// # Errors
    ///
    /// The status word, when it is a failure.
    fn decode_response(&self, status: u16) -> Result<Self::Response, u16>;
}

fn success_or_status(status: u16) -> Result<(), u16> {
    if status == 0 { Ok(()) } else { Err(status) }
}

fn put(buf: &mut [u8], bytes: &[u8]) -> Result<usize, WireError> {
    let Some(dst) = buf.get_mut(..bytes.len()) else {
        return Err(WireError::Truncated {
            what: "payload buffer",
            len: buf.len(),
            need: bytes.len(),
        });
    };
    dst.copy_from_slice(bytes);
    Ok(bytes.len())
}

macro_rules! simple_command {
    ($(#[$doc:meta])* $name:ident => $code:ident) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
        pub struct $name;

        impl Command for $name {
            const CODE: CommandCode = CommandCode::$code;
            type Response = ();
            fn decode_response(&self, status: u16) -> Result<(), u16> {
                success_or_status(status)
            }
        }
    };
}

simple_command!(
    /// SYSTEM_CONNECT: the aliveness ping.
    SystemConnect => SystemConnect
);
simple_command!(
    /// RESET_FPGA: re-initialises the FPGA (and zeroes its packet counters).
    ResetFpga => ResetFpga
);
simple_command!(
    /// RESET_AR_DEV: resets the radar board through the DCA1000's reset line.
    ResetRadar => ResetRadar
);
simple_command!(
    /// RECORD_START: starts streaming LVDS data as UDP.
    RecordStart => RecordStart
);
simple_command!(
    /// RECORD_STOP: stops streaming (the radar keeps chirping; stop it separately).
    RecordStop => RecordStop
);

/// READ_FPGA_VERSION: the version comes back in the status word.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ReadFpgaVersion;

impl Command for ReadFpgaVersion {
    const CODE: CommandCode = CommandCode::ReadFpgaVersion;
    type Response = FpgaVersion;
    fn decode_response(&self, status: u16) -> Result<FpgaVersion, u16> {
        Ok(FpgaVersion::from_status(status))
    }
}

/// The FPGA version decoded from a READ_FPGA_VERSION status word: major in bits 0–6, minor in bits
/// 7–13, bit 14 set in playback mode (TI DCA1000 CLI `rf_api.cpp`; reference note §A.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct FpgaVersion {
    /// Major version.
    pub major: u8,
    /// Minor version.
    pub minor: u8,
    /// Whether the FPGA runs its playback image rather than record.
    pub playback: bool,
}

impl FpgaVersion {
    /// Decodes a status word.
    pub fn from_status(status: u16) -> Self {
        Self {
            major: (status & 0x7F) as u8,
            minor: ((status >> 7) & 0x7F) as u8,
            playback: status & (1 << 14) != 0,
        }
    }

    /// Encodes as a status word (the inverse of [`from_status`](Self::from_status) for bits 0–14).
    pub fn to_status(self) -> u16 {
        u16::from(self.major & 0x7F)
            | (u16::from(self.minor & 0x7F) << 7)
            | (u16::from(self.playback) << 14)
    }
}

impl fmt::Display for FpgaVersion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mode = if self.playback { "Playback" } else { "Record" };
        write!(f, "{}.{} [{mode}]", self.major, self.minor)
    }
}

macro_rules! byte_enum {
    ($(#[$doc:meta])* $name:ident, $field:literal { $($(#[$vdoc:meta])* $variant:ident = $value:literal),+ $(,)? }) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        #[repr(u8)]
        pub enum $name {
            $($(#[$vdoc])* $variant = $value),+
        }

        impl TryFrom<u8> for $name {
            type Error = WireError;
            fn try_from(value: u8) -> Result<Self, WireError> {
                match value {
                    $($value => Ok(Self::$variant),)+
                    other => Err(WireError::BadField { field: $field, value: u16::from(other) }),
                }
            }
        }
    };
}

byte_enum!(
    /// CONFIG_FPGA_GEN log mode.
    LogMode, "log mode" {
        /// Raw LVDS bytes, no headers (what the SDK demo's `lvdsStreamCfg -1 0 1 0` needs).
        Raw = 1,
        /// Multi mode with HSI headers.
        Multi = 2,
    }
);
byte_enum!(
    /// CONFIG_FPGA_GEN LVDS lane mode.
    LvdsLanes, "LVDS mode" {
        /// Four lanes (AR12xx/14xx).
        Four = 1,
        /// Two lanes (16xx/18xx/68xx, including the IWR1843).
        Two = 2,
    }
);
byte_enum!(
    /// CONFIG_FPGA_GEN transfer mode.
    TransferMode, "transfer mode" {
        /// Capture LVDS data.
        Capture = 1,
        /// Play back recorded data.
        Playback = 2,
    }
);
byte_enum!(
    /// CONFIG_FPGA_GEN capture destination.
    CaptureMode, "capture mode" {
        /// Record onto the SD card.
        SdCard = 1,
        /// Stream over Ethernet.
        Ethernet = 2,
    }
);
byte_enum!(
    /// CONFIG_FPGA_GEN ADC sample width.
    DataFormat, "data format" {
        /// 12-bit samples.
        Bits12 = 1,
        /// 14-bit samples.
        Bits14 = 2,
        /// 16-bit samples (the only width the SDK demo streams).
        Bits16 = 3,
    }
);

/// The CONFIG_FPGA_GEN payload, field by field (TI DCA1000 CLI `rf_api.h`; reference note §A.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct FpgaConfig {
    /// Raw or multi mode.
    pub log_mode: LogMode,
    /// LVDS lanes.
    pub lvds_lanes: LvdsLanes,
    /// Capture or playback.
    pub transfer_mode: TransferMode,
    /// SD card or Ethernet.
    pub capture_mode: CaptureMode,
    /// ADC sample width.
    pub data_format: DataFormat,
    /// The "LVDS timeout" timer byte; TI always sends 30 and documents no unit.
    pub timer: u8,
}

impl Default for FpgaConfig {
    /// Raw mode, 2 lanes, capture, Ethernet, 16 bit, timer 30: `01 02 01 02 03 1E`, what the TI CLI and
    /// every Linux tool send for an IWR1843.
    fn default() -> Self {
        Self {
            log_mode: LogMode::Raw,
            lvds_lanes: LvdsLanes::Two,
            transfer_mode: TransferMode::Capture,
            capture_mode: CaptureMode::Ethernet,
            data_format: DataFormat::Bits16,
            timer: 30,
        }
    }
}

impl FpgaConfig {
    /// The six payload bytes.
    pub fn to_bytes(&self) -> [u8; 6] {
        [
            self.log_mode as u8,
            self.lvds_lanes as u8,
            self.transfer_mode as u8,
            self.capture_mode as u8,
            self.data_format as u8,
            self.timer,
        ]
    }

    /// Parses the six payload bytes.
    ///
    /// # Errors
    ///
    /// [`WireError`] for a short payload or a value outside a field's enumeration.
    pub fn from_bytes(payload: &[u8]) -> Result<Self, WireError> {
        let [log, lanes, transfer, capture, format, timer, ..] = *payload else {
            return Err(WireError::Truncated {
                what: "CONFIG_FPGA_GEN payload",
                len: payload.len(),
                need: 6,
            });
        };
        Ok(Self {
            log_mode: log.try_into()?,
            lvds_lanes: lanes.try_into()?,
            transfer_mode: transfer.try_into()?,
            capture_mode: capture.try_into()?,
            data_format: format.try_into()?,
            timer,
        })
    }
}

/// CONFIG_FPGA_GEN.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ConfigureFpga(pub FpgaConfig);

impl Command for ConfigureFpga {
    const CODE: CommandCode = CommandCode::ConfigFpga;
    type Response = ();
    fn encode_payload(&self, buf: &mut [u8]) -> Result<usize, WireError> {
        put(buf, &self.0.to_bytes())
    }
    fn decode_response(&self, status: u16) -> Result<(), u16> {
        success_or_status(status)
    }
}

/// The CONFIG_PACKET_DATA payload: packet size and the delay between packets in 8 ns FPGA ticks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct PacketConfig {
    /// Packet size the host asks for, bytes. The FPGA keeps 1456-byte payloads whatever is sent; TI's
    /// CLI sends 1470.
    pub packet_size_bytes: u16,
    /// Delay between packets in FPGA clock ticks of 8 ns.
    pub delay_ticks: u16,
}

impl PacketConfig {
    /// TI's packet size (TI DCA1000 CLI `cli_control_main.cpp`).
    pub const TI_PACKET_SIZE_BYTES: u16 = 1470;
    /// FPGA clock period, ns (TI CLI converts µs × 1000 / 8).
    pub const TICK_NS: u32 = 8;
    /// Smallest delay TI's CLI accepts, µs.
    pub const MIN_DELAY_US: u32 = 5;
    /// Largest delay TI's CLI accepts, µs.
    pub const MAX_DELAY_US: u32 = 500;

    /// TI's packet size with a delay of `delay_us` microseconds.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidConfig`] outside 5–500 µs.
    pub fn with_delay_us(delay_us: u32) -> Result<Self, Error> {
        if !(Self::MIN_DELAY_US..=Self::MAX_DELAY_US).contains(&delay_us) {
            return Err(Error::InvalidConfig {
                what: "packet delay",
                message: format!(
                    "{delay_us} µs is outside the card's {}–{} µs",
                    Self::MIN_DELAY_US,
                    Self::MAX_DELAY_US
                ),
            });
        }
        let ticks = delay_us * 1000 / Self::TICK_NS;
        // 500 µs is 62 500 ticks, inside u16.
        Ok(Self { packet_size_bytes: Self::TI_PACKET_SIZE_BYTES, delay_ticks: ticks as u16 })
    }

    /// The delay, µs.
    pub fn delay_us(&self) -> f64 {
        f64::from(self.delay_ticks) * f64::from(Self::TICK_NS) / 1000.0
    }

    /// The six payload bytes: size, delay, and a zero word.
    pub fn to_bytes(&self) -> [u8; 6] {
        let [s0, s1] = self.packet_size_bytes.to_le_bytes();
        let [d0, d1] = self.delay_ticks.to_le_bytes();
        [s0, s1, d0, d1, 0, 0]
    }

    /// Parses a payload of at least four bytes (mmwave-capture-std sends only two words).
    ///
    /// # Errors
    ///
    /// [`WireError::Truncated`] for fewer than four bytes.
    pub fn from_bytes(payload: &[u8]) -> Result<Self, WireError> {
        let [s0, s1, d0, d1, ..] = *payload else {
            return Err(WireError::Truncated {
                what: "CONFIG_PACKET_DATA payload",
                len: payload.len(),
                need: 4,
            });
        };
        Ok(Self {
            packet_size_bytes: u16::from_le_bytes([s0, s1]),
            delay_ticks: u16::from_le_bytes([d0, d1]),
        })
    }
}

impl Default for PacketConfig {
    /// 1470 bytes, 25 µs (the TI CLI's JSON examples).
    fn default() -> Self {
        Self { packet_size_bytes: Self::TI_PACKET_SIZE_BYTES, delay_ticks: 25 * 1000 / 8 }
    }
}

/// CONFIG_PACKET_DATA.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ConfigurePackets(pub PacketConfig);

impl Command for ConfigurePackets {
    const CODE: CommandCode = CommandCode::ConfigPackets;
    type Response = ();
    fn encode_payload(&self, buf: &mut [u8]) -> Result<usize, WireError> {
        put(buf, &self.0.to_bytes())
    }
    fn decode_response(&self, status: u16) -> Result<(), u16> {
        success_or_status(status)
    }
}

/// What CONFIG_EEPROM writes into the card. Addresses and the MAC travel byte-reversed (TI
/// DCA1000 CLI `rf_api.cpp`; reference note §A.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct EepromConfig {
    /// The host's address the card will send to.
    pub host_ip: Ipv4Addr,
    /// The card's own address.
    pub card_ip: Ipv4Addr,
    /// The card's MAC address.
    pub card_mac: [u8; 6],
    /// The config port.
    pub config_port: u16,
    /// The data port.
    pub data_port: u16,
}

impl EepromConfig {
    /// The 18 payload bytes.
    pub fn to_bytes(&self) -> [u8; 18] {
        let mut out = [0u8; 18];
        let mut host = self.host_ip.octets();
        host.reverse();
        let mut card = self.card_ip.octets();
        card.reverse();
        let mut mac = self.card_mac;
        mac.reverse();
        out[0..4].copy_from_slice(&host);
        out[4..8].copy_from_slice(&card);
        out[8..14].copy_from_slice(&mac);
        out[14..16].copy_from_slice(&self.config_port.to_le_bytes());
        out[16..18].copy_from_slice(&self.data_port.to_le_bytes());
        out
    }

    /// Parses the 18 payload bytes.
    ///
    /// # Errors
    ///
    /// [`WireError::Truncated`] for a short payload.
    pub fn from_bytes(payload: &[u8]) -> Result<Self, WireError> {
        let Some(p) = payload.get(..18) else {
            return Err(WireError::Truncated {
                what: "CONFIG_EEPROM payload",
                len: payload.len(),
                need: 18,
            });
        };
        let ip = |b: &[u8]| Ipv4Addr::new(b[3], b[2], b[1], b[0]);
        let mut card_mac = [0u8; 6];
        card_mac.copy_from_slice(&p[8..14]);
        card_mac.reverse();
        Ok(Self {
            host_ip: ip(&p[0..4]),
            card_ip: ip(&p[4..8]),
            card_mac,
            config_port: u16::from_le_bytes([p[14], p[15]]),
            data_port: u16::from_le_bytes([p[16], p[17]]),
        })
    }
}

/// CONFIG_EEPROM. Only [`Dca1000::write_eeprom`](crate::Dca1000::write_eeprom) sends it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConfigureEeprom(pub EepromConfig);

impl Command for ConfigureEeprom {
    const CODE: CommandCode = CommandCode::ConfigEeprom;
    type Response = ();
    fn encode_payload(&self, buf: &mut [u8]) -> Result<usize, WireError> {
        put(buf, &self.0.to_bytes())
    }
    fn decode_response(&self, status: u16) -> Result<(), u16> {
        success_or_status(status)
    }
}

/// One bit of the card's unsolicited status (TI `rf_api.h` `SYS_ASYNC_STATUS`, decoded in
/// `configdatarecv.cpp`; reference note §A.5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AsyncEvent {
    /// Bit 0: no LVDS data arrived.
    NoLvdsData,
    /// Bit 1: no HSI header found (multi mode).
    NoHeader,
    /// Bit 2: EEPROM failure.
    EepromFailure,
    /// Bit 3: an SD card was inserted.
    SdCardDetected,
    /// Bit 4: the SD card was removed.
    SdCardRemoved,
    /// Bit 5: the SD card is full.
    SdCardFull,
    /// Bit 6: the mode configuration failed.
    ModeConfigFailure,
    /// Bit 7: the on-board DDR buffer is full (data lost on the card).
    DdrFull,
    /// Bit 8: the recording completed.
    RecordCompleted,
    /// Bit 9: the LVDS buffer is full (data lost on the card).
    LvdsBufferFull,
    /// Bit 10: playback completed.
    PlaybackCompleted,
    /// Bit 11: playback out of sequence.
    PlaybackOutOfSequence,
}

impl AsyncEvent {
    /// Every event, in bit order.
    pub const ALL: [Self; 12] = [
        Self::NoLvdsData,
        Self::NoHeader,
        Self::EepromFailure,
        Self::SdCardDetected,
        Self::SdCardRemoved,
        Self::SdCardFull,
        Self::ModeConfigFailure,
        Self::DdrFull,
        Self::RecordCompleted,
        Self::LvdsBufferFull,
        Self::PlaybackCompleted,
        Self::PlaybackOutOfSequence,
    ];

    /// The event's bit index.
    pub fn bit(self) -> u8 {
        self as u8
    }

    /// TI's name.
    pub fn ti_name(self) -> &'static str {
        match self {
            Self::NoLvdsData => "NO_LVDS_DATA",
            Self::NoHeader => "NO_HEADER",
            Self::EepromFailure => "EEPROM_FAILURE",
            Self::SdCardDetected => "SD_CARD_DETECTED",
            Self::SdCardRemoved => "SD_CARD_REMOVED",
            Self::SdCardFull => "SD_CARD_FULL",
            Self::ModeConfigFailure => "MODE_CONFIG_FAILURE",
            Self::DdrFull => "DDR_FULL",
            Self::RecordCompleted => "REC_COMPLETED",
            Self::LvdsBufferFull => "LVDS_BUFFER_FULL",
            Self::PlaybackCompleted => "PLAYBACK_COMPLETED",
            Self::PlaybackOutOfSequence => "PLAYBACK_OUT_OF_SEQ",
        }
    }

    /// Whether the event means data was lost on the card.
    pub fn is_data_loss(self) -> bool {
        matches!(self, Self::NoLvdsData | Self::DdrFull | Self::LvdsBufferFull)
    }
}

/// The status bitmask of an unsolicited SYSTEM_ERROR (0x0A) packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct AsyncStatus(pub u16);

impl AsyncStatus {
    /// The status the card sends when a recording ends (bit 8).
    pub const RECORD_COMPLETED: Self = Self(1 << 8);

    /// Whether `event`'s bit is set.
    pub fn contains(self, event: AsyncEvent) -> bool {
        self.0 & (1 << event.bit()) != 0
    }

    /// The events whose bits are set, in bit order.
    pub fn events(self) -> impl Iterator<Item = AsyncEvent> {
        AsyncEvent::ALL.into_iter().filter(move |e| self.contains(*e))
    }

    /// Bits 12–15, which TI defines no meaning for.
    pub fn unknown_bits(self) -> u16 {
        self.0 & 0xF000
    }
}

impl fmt::Display for AsyncStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:#06x}", self.0)?;
        let mut sep = " (";
        for event in self.events() {
            write!(f, "{sep}{}", event.ti_name())?;
            sep = ", ";
        }
        if self.unknown_bits() != 0 {
            write!(f, "{sep}unknown bits {:#06x}", self.unknown_bits())?;
            sep = ", ";
        }
        if sep == ", " { f.write_str(")") } else { Ok(()) }
    }
}
