//! The control client: commands to the card's config port, with timeouts and typed answers.

use std::{
    collections::VecDeque,
    net::{IpAddr, Ipv4Addr, SocketAddr, UdpSocket},
    time::{Duration, Instant},
};

use socket2::{Domain, Protocol, Socket, Type};

use crate::{
    Error,
    wire::{
        AsyncStatus, Command, CommandCode, ConfigureEeprom, ConfigureFpga, ConfigurePackets,
        EepromConfig, FpgaConfig, FpgaVersion, PacketConfig, ReadFpgaVersion, RecordStart,
        RecordStop, ResetFpga, ResetRadar, ResponsePacket, SystemConnect,
    },
};

/// Where the card and the host are, and how patient to be.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Dca1000Config {
    /// The host's address on the card's network.
    pub host_ip: IpAddr,
    /// The card's address.
    pub card_ip: IpAddr,
    /// The host's config port. The real card sends every reply to this port (from its own port 1024),
    /// whatever port the request came from, so the client binds exactly this port; 0 binds any free
    /// port (tests, the emulator).
    pub host_config_port: u16,
    /// The card's config port.
    pub card_config_port: u16,
    /// The port the card's replies come from: the real FPGA answers from port 1024 (reference note §A.1),
    /// the emulator from its config port. `None` learns it from the first reply from the card's address
    /// that answers the command sent; after that, replies from any other port are ignored.
    pub card_reply_port: Option<u16>,
    /// The host's data port, where the card streams.
    pub host_data_port: u16,
    /// How long to wait for each reply.
    pub command_timeout: Duration,
    /// How many times a command is sent before giving up.
    pub command_attempts: u32,
    /// The wait after RESET_AR_DEV and RESET_FPGA in [`Dca1000::bring_up`] (the radar reboots).
    pub reset_settle: Duration,
    /// SYSTEM_CONNECT polls after a reset or CONFIG_FPGA_GEN, while the FPGA ignores requests.
    pub alive_polls: u32,
}

impl Default for Dca1000Config {
    /// TI's addresses and ports (DCA1000 user guide and CLI `defines.h`; reference note §A.1): host
    /// 192.168.33.30, card 192.168.33.180, config port 4096 on both sides, data port 4098. One second
    /// per reply, three attempts, 2.5 s after a reset (the wait reported to make studio_cli firmware
    /// stream reliably; raw-capture-firmware note §1).
    fn default() -> Self {
        Self {
            host_ip: IpAddr::V4(Ipv4Addr::new(192, 168, 33, 30)),
            card_ip: IpAddr::V4(Ipv4Addr::new(192, 168, 33, 180)),
            host_config_port: 4096,
            card_config_port: 4096,
            card_reply_port: None,
            host_data_port: 4098,
            command_timeout: Duration::from_secs(1),
            command_attempts: 3,
            reset_settle: Duration::from_millis(2500),
            alive_polls: 30,
        }
    }
}

impl Dca1000Config {
    /// A card (or [`Dca1000Emulator`](crate::Dca1000Emulator)) at `card` on this host: host address
    /// 127.0.0.1, free host ports, and no wait after resets (an emulator needs none).
    pub fn loopback(card: SocketAddr) -> Self {
        Self {
            host_ip: IpAddr::V4(Ipv4Addr::LOCALHOST),
            card_ip: card.ip(),
            host_config_port: 0,
            card_config_port: card.port(),
            card_reply_port: Some(card.port()),
            host_data_port: 0,
            reset_settle: Duration::ZERO,
            ..Self::default()
        }
    }

    /// The card's config address.
    pub fn card_addr(&self) -> SocketAddr {
        SocketAddr::new(self.card_ip, self.card_config_port)
    }

    /// The host's config address the client binds.
    pub fn host_config_addr(&self) -> SocketAddr {
        SocketAddr::new(self.host_ip, self.host_config_port)
    }

    /// The host's data address the capture binds.
    pub fn host_data_addr(&self) -> SocketAddr {
        SocketAddr::new(self.host_ip, self.host_data_port)
    }
}

/// A DCA1000EVM controlled over UDP.
///
/// Every command waits up to [`Dca1000Config::command_timeout`] for its reply and is sent up to
/// [`Dca1000Config::command_attempts`] times; the errors name the card's address and the command.
/// Unsolicited status packets (SYSTEM_ERROR, 0x0A) that arrive meanwhile are kept for
/// [`take_async_statuses`](Self::take_async_statuses).
///
/// Only a reply from the card's address (and reply port) whose command code is the request's completes
/// a command: datagrams from anywhere else, and stale replies to other commands, are counted
/// ([`ignored_replies`](Self::ignored_replies)) and ignored.
#[derive(Debug)]
pub struct Dca1000 {
    socket: UdpSocket,
    config: Dca1000Config,
    async_statuses: VecDeque<AsyncStatus>,
    ignored: IgnoredReplies,
    reply_port: Option<u16>,
}

/// Datagrams the control client ignored while waiting for replies.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct IgnoredReplies {
    /// From another address or port than the card's.
    pub foreign: u64,
    /// From the card, but not a response packet.
    pub malformed: u64,
    /// From the card, answering another command than the one waited for (stale or spoofed).
    pub mismatched: u64,
}

impl Dca1000 {
    /// Binds the host config port. Sends nothing.
    ///
    /// # Errors
    ///
    /// [`Error::Bind`] when the port is taken or the address is not this host's.
    pub fn open(config: Dca1000Config) -> Result<Self, Error> {
        let addr = config.host_config_addr();
        let bind_err = |source| Error::Bind { addr, source };
        let socket = Socket::new(Domain::for_address(addr), Type::DGRAM, Some(Protocol::UDP))
            .map_err(bind_err)?;
        socket.bind(&addr.into()).map_err(bind_err)?;
        let socket: UdpSocket = socket.into();
        let reply_port = config.card_reply_port;
        Ok(Self {
            socket,
            config,
            async_statuses: VecDeque::new(),
            ignored: IgnoredReplies::default(),
            reply_port,
        })
    }

    /// The datagrams ignored so far.
    pub fn ignored_replies(&self) -> IgnoredReplies {
        self.ignored
    }

    /// The configuration.
    pub fn config(&self) -> &Dca1000Config {
        &self.config
    }

    /// The local address bound (its port is the real one when 0 was asked for).
    ///
    /// # Errors
    ///
    /// [`Error::Io`] if the OS cannot say.
    pub fn local_addr(&self) -> Result<SocketAddr, Error> {
        self.socket.local_addr().map_err(|source| self.io("local address", source))
    }

    /// Sends `command` and decodes its reply.
    ///
    /// # Errors
    ///
    /// [`Error::Timeout`] when no reply came, [`Error::CommandFailed`] for a failure status,
    /// [`Error::Io`] when sending fails.
    pub fn execute<C: Command>(&mut self, command: &C) -> Result<C::Response, Error> {
        self.execute_attempts(command, self.config.command_attempts.max(1))
    }

    fn execute_attempts<C: Command>(
        &mut self,
        command: &C,
        attempts: u32,
    ) -> Result<C::Response, Error> {
        let mut buf = [0u8; 64];
        let len = command.encode(&mut buf)?;
        let card = self.config.card_addr();
        for attempt in 1..=attempts {
            tracing::trace!(%card, command = %C::CODE, attempt, "sending");
            self.socket.send_to(&buf[..len], card).map_err(|source| self.io("send", source))?;
            if let Some(status) = self.wait_reply(C::CODE, self.config.command_timeout)? {
                return command.decode_response(status).map_err(|status| Error::CommandFailed {
                    card,
                    command: C::CODE,
                    status,
                });
            }
        }
        Err(Error::Timeout {
            card,
            command: C::CODE,
            timeout: self.config.command_timeout,
            attempts,
        })
    }

    /// Waits for the reply to `code`; `None` on timeout.
    fn wait_reply(&mut self, code: CommandCode, timeout: Duration) -> Result<Option<u16>, Error> {
        let deadline = Instant::now() + timeout;
        let mut buf = [0u8; 1500];
        loop {
            let Some(left) =
                deadline.checked_duration_since(Instant::now()).filter(|d| !d.is_zero())
            else {
                return Ok(None);
            };
            self.socket
                .set_read_timeout(Some(left))
                .map_err(|source| self.io("set timeout", source))?;
            let (n, from) = match self.socket.recv_from(&mut buf) {
                Ok(got) => got,
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) =>
                {
                    return Ok(None);
                }
                // A port-unreachable from an earlier send: keep waiting for this one.
                Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => continue,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(source) => return Err(self.io("receive", source)),
            };
            if from.ip() != self.config.card_ip || self.reply_port.is_some_and(|p| p != from.port())
            {
                self.ignored.foreign += 1;
                if self.ignored.foreign == 1 {
                    tracing::warn!(%from, card = %self.config.card_addr(), "ignoring datagrams on the config port from {from}, which is not the capture card");
                } else {
                    tracing::debug!(%from, "ignoring a datagram that is not from the card");
                }
                continue;
            }
            let Ok(packet) = ResponsePacket::new_checked(&buf[..n]) else {
                self.ignored.malformed += 1;
                tracing::debug!(%from, len = n, "ignoring a malformed response");
                continue;
            };
            let got = packet.code_raw();
            if got == u16::from(CommandCode::AsyncStatus) && code != CommandCode::AsyncStatus {
                let status = AsyncStatus(packet.status());
                tracing::debug!(%status, "card status");
                self.async_statuses.push_back(status);
                continue;
            }
            if got != u16::from(code) {
                self.ignored.mismatched += 1;
                tracing::debug!(expected = %code, got, "ignoring a reply to another command");
                continue;
            }
            if self.reply_port.is_none() {
                tracing::debug!(%from, "the card replies from port {}", from.port());
                self.reply_port = Some(from.port());
            }
            return Ok(Some(packet.status()));
        }
    }

    fn io(&self, what: &'static str, source: std::io::Error) -> Error {
        Error::Io { card: self.config.card_addr(), what, source }
    }

    /// SYSTEM_CONNECT: checks the card is there.
    ///
    /// # Errors
    ///
    /// As [`execute`](Self::execute).
    pub fn system_connect(&mut self) -> Result<(), Error> {
        self.execute(&SystemConnect)
    }

    /// RESET_FPGA: re-initialises the FPGA and zeroes its counters.
    ///
    /// # Errors
    ///
    /// As [`execute`](Self::execute).
    pub fn reset_fpga(&mut self) -> Result<(), Error> {
        self.execute(&ResetFpga)
    }

    /// RESET_AR_DEV: resets (reboots) the radar.
    ///
    /// # Errors
    ///
    /// As [`execute`](Self::execute).
    pub fn reset_radar(&mut self) -> Result<(), Error> {
        self.execute(&ResetRadar)
    }

    /// CONFIG_FPGA_GEN with `config`, then waits until the FPGA answers again.
    ///
    /// # Errors
    ///
    /// As [`execute`](Self::execute).
    pub fn configure_fpga(&mut self, config: &FpgaConfig) -> Result<(), Error> {
        self.execute(&ConfigureFpga(*config))?;
        self.wait_alive()
    }

    /// CONFIG_PACKET_DATA with `config` (see [`PacketConfig::with_delay_us`]).
    ///
    /// # Errors
    ///
    /// As [`execute`](Self::execute).
    pub fn configure_packets(&mut self, config: &PacketConfig) -> Result<(), Error> {
        self.execute(&ConfigurePackets(*config))
    }

    /// RECORD_START: the card streams to the data port from now on.
    ///
    /// # Errors
    ///
    /// As [`execute`](Self::execute).
    pub fn record_start(&mut self) -> Result<(), Error> {
        self.execute(&RecordStart)
    }

    /// RECORD_STOP: the card stops streaming (stop the radar too).
    ///
    /// # Errors
    ///
    /// As [`execute`](Self::execute).
    pub fn record_stop(&mut self) -> Result<(), Error> {
        self.execute(&RecordStop)
    }

    /// READ_FPGA_VERSION.
    ///
    /// # Errors
    ///
    /// As [`execute`](Self::execute).
    pub fn read_fpga_version(&mut self) -> Result<FpgaVersion, Error> {
        self.execute(&ReadFpgaVersion)
    }

    /// CONFIG_EEPROM: writes addresses and ports into the card's EEPROM.
    ///
    /// Wrong values make the card unreachable until its SW2.6 switch selects the built-in defaults, so
    /// nothing else in this crate sends this command.
    ///
    /// # Errors
    ///
    /// As [`execute`](Self::execute).
    pub fn write_eeprom(&mut self, config: &EepromConfig) -> Result<(), Error> {
        tracing::warn!(card = %self.config.card_addr(), ?config, "writing the DCA1000 EEPROM");
        self.execute(&ConfigureEeprom(*config))
    }

    /// Polls SYSTEM_CONNECT (one attempt each) until the card answers, up to
    /// [`Dca1000Config::alive_polls`] times.
    ///
    /// # Errors
    ///
    /// [`Error::Timeout`] when it never answers.
    pub fn wait_alive(&mut self) -> Result<(), Error> {
        let polls = self.config.alive_polls.max(1);
        let mut last = None;
        for _ in 0..polls {
            match self.execute_attempts(&SystemConnect, 1) {
                Ok(()) => return Ok(()),
                Err(e @ Error::Timeout { .. }) => last = Some(e),
                Err(e) => return Err(e),
            }
        }
        Err(last.unwrap_or(Error::Timeout {
            card: self.config.card_addr(),
            command: CommandCode::SystemConnect,
            timeout: self.config.command_timeout,
            attempts: polls,
        }))
    }

    /// Brings the card up for a capture, in TI's order (reference note §A.4) with the resets issue 9
    /// asks for before every capture: SYSTEM_CONNECT → RESET_AR_DEV → RESET_FPGA → wait
    /// [`reset_settle`](Dca1000Config::reset_settle) → SYSTEM_CONNECT until alive → READ_FPGA_VERSION →
    /// CONFIG_FPGA_GEN → SYSTEM_CONNECT until alive → CONFIG_PACKET_DATA. Returns the FPGA version.
    ///
    /// Send [`record_start`](Self::record_start) next, then configure and start the radar, so the
    /// stream begins on a frame boundary. RESET_FPGA zeroes the card's counters, so a capture brought
    /// up this way can use [`StreamOrigin::ByteCount`](crate::StreamOrigin::ByteCount)`(0)`.
    ///
    /// # Errors
    ///
    /// The first command that fails; a card that is not there fails on the first SYSTEM_CONNECT
    /// within `command_timeout × command_attempts`.
    pub fn bring_up(
        &mut self,
        fpga: &FpgaConfig,
        packets: &PacketConfig,
    ) -> Result<FpgaVersion, Error> {
        self.system_connect()?;
        self.reset_radar()?;
        self.reset_fpga()?;
        std::thread::sleep(self.config.reset_settle);
        self.wait_alive()?;
        let version = self.read_fpga_version()?;
        tracing::info!(card = %self.config.card_addr(), %version, "DCA1000 FPGA");
        self.configure_fpga(fpga)?;
        self.configure_packets(packets)?;
        Ok(version)
    }

    /// Waits up to `timeout` for an unsolicited status packet (returning one already received first).
    ///
    /// # Errors
    ///
    /// [`Error::Io`] when receiving fails.
    pub fn poll_async_status(&mut self, timeout: Duration) -> Result<Option<AsyncStatus>, Error> {
        if let Some(status) = self.async_statuses.pop_front() {
            return Ok(Some(status));
        }
        Ok(self.wait_reply(CommandCode::AsyncStatus, timeout)?.map(AsyncStatus))
    }

    /// The unsolicited status packets received while waiting for replies, oldest first.
    pub fn take_async_statuses(&mut self) -> Vec<AsyncStatus> {
        self.async_statuses.drain(..).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_tis_addresses_and_ports() {
        let c = Dca1000Config::default();
        assert_eq!(c.card_addr().to_string(), "192.168.33.180:4096");
        assert_eq!(c.host_config_addr().to_string(), "192.168.33.30:4096");
        assert_eq!(c.host_data_addr().to_string(), "192.168.33.30:4098");
    }

    #[test]
    fn binding_an_address_not_on_this_host_names_it() {
        let err = Dca1000::open(Dca1000Config::default()).unwrap_err();
        assert!(
            matches!(err, Error::Bind { .. }) && err.to_string().contains("192.168.33.30:4096"),
            "{err}"
        );
    }
}
