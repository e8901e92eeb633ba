//! The control client against the emulator: command order, errors, timeouts.

use std::{net::SocketAddr, time::Duration};

use dca1000::{
    Dca1000, Error,
    emulator::{Dca1000Emulator, EmulatorConfig, PatternSource},
    wire::{AsyncEvent, Command, CommandCode, FpgaConfig, PacketConfig},
};
use radar_hal::ErrorKind;

use crate::util::{LOCALHOST, SEED, SMALL, client_config};

fn emulator(tweak: impl FnOnce(&mut EmulatorConfig)) -> Dca1000Emulator {
    let mut config = EmulatorConfig::loopback(SocketAddr::new(LOCALHOST, 9));
    tweak(&mut config);
    Dca1000Emulator::spawn(config, Box::new(PatternSource::new(SMALL, Some(1), SEED)))
        .expect("spawn the emulator")
}

#[test]
fn bring_up_sends_ti_order_with_resets_and_reads_version_2_8() {
    let emu = emulator(|_| {});
    let mut card = Dca1000::open(client_config(emu.config_addr())).unwrap();
    let packets = PacketConfig::with_delay_us(25).unwrap();
    let version = card.bring_up(&FpgaConfig::default(), &packets).unwrap();
    assert_eq!((version.major, version.minor, version.playback), (2, 8, false));
    let report = emu.shutdown();
    // SYSTEM_CONNECT, RESET_AR_DEV, RESET_FPGA, SYSTEM_CONNECT (alive), READ_FPGA_VERSION,
    // CONFIG_FPGA_GEN, SYSTEM_CONNECT (alive), CONFIG_PACKET_DATA.
    assert_eq!(report.commands, vec![0x09, 0x02, 0x01, 0x09, 0x0E, 0x03, 0x09, 0x0B]);
    assert_eq!(report.fpga_config, Some(FpgaConfig::default()));
    assert_eq!(report.packet_config.map(|p| p.delay_ticks), Some(3125));
    assert!(report.eeprom_writes.is_empty(), "bring-up never touches the EEPROM");
}

#[test]
fn client_binds_the_configured_port_and_reports_it() {
    let emu = emulator(|_| {});
    let probe = std::net::UdpSocket::bind((LOCALHOST, 0)).unwrap();
    let port = probe.local_addr().unwrap().port();
    drop(probe);
    let mut config = client_config(emu.config_addr());
    config.host_config_port = port;
    let mut card = Dca1000::open(config.clone()).unwrap();
    assert_eq!(card.local_addr().unwrap().port(), port);
    card.system_connect().unwrap();
    let err = Dca1000::open(config).unwrap_err();
    assert!(
        matches!(err, Error::Bind { .. }) && err.to_string().contains(&port.to_string()),
        "{err}"
    );
}

#[test]
fn unreachable_card_fails_with_a_timeout_naming_address_port_and_command() {
    let probe = std::net::UdpSocket::bind((LOCALHOST, 0)).unwrap();
    let nobody = probe.local_addr().unwrap();
    drop(probe);
    let mut card = Dca1000::open(client_config(nobody)).unwrap();
    let err = card.bring_up(&FpgaConfig::default(), &PacketConfig::default()).unwrap_err();
    let text = err.to_string();
    assert!(text.contains(&nobody.to_string()) && text.contains("SYSTEM_CONNECT"), "{text}");
    assert!(matches!(err, Error::Timeout { attempts: 3, .. }));
    assert_eq!(radar_hal::Error::from(err).kind(), ErrorKind::Timeout);
}

#[test]
fn card_that_stops_answering_fails_the_next_command_by_name() {
    let emu = emulator(|c| c.faults.deaf_after_commands = Some(2));
    let mut card = Dca1000::open(client_config(emu.config_addr())).unwrap();
    card.system_connect().unwrap();
    card.read_fpga_version().unwrap();
    let err = card.record_start().unwrap_err();
    assert!(
        err.to_string().contains("RECORD_START")
            && err.to_string().contains(&emu.config_addr().to_string()),
        "{err}"
    );
    assert_eq!(emu.shutdown().ignored_commands, 3, "three attempts were sent and ignored");
}

/// PLAYBACK_START, which the emulated record-mode FPGA refuses.
struct PlaybackStart;

impl Command for PlaybackStart {
    const CODE: CommandCode = CommandCode::PlaybackStart;
    type Response = ();
    fn decode_response(&self, status: u16) -> Result<(), u16> {
        if status == 0 { Ok(()) } else { Err(status) }
    }
}

#[test]
fn failure_status_names_the_command() {
    let emu = emulator(|_| {});
    let mut card = Dca1000::open(client_config(emu.config_addr())).unwrap();
    let err = card.execute(&PlaybackStart).unwrap_err();
    assert!(matches!(
        err,
        Error::CommandFailed { command: CommandCode::PlaybackStart, status: 1, .. }
    ));
    assert!(
        err.to_string().contains("PLAYBACK_START") && err.to_string().contains("refused"),
        "{err}"
    );
}

#[test]
fn record_completed_status_arrives_after_the_stream() {
    let emu = emulator(|_| {});
    let mut card = Dca1000::open(client_config(emu.config_addr())).unwrap();
    card.record_start().unwrap();
    assert!(emu.wait_idle(Duration::from_secs(5)));
    let status = card.poll_async_status(Duration::from_secs(2)).unwrap().expect("REC_COMPLETED");
    assert_eq!(status.events().collect::<Vec<_>>(), vec![AsyncEvent::RecordCompleted]);
    card.record_stop().unwrap();
}

#[test]
fn eeprom_is_written_only_through_its_own_call() {
    let emu = emulator(|_| {});
    let mut card = Dca1000::open(client_config(emu.config_addr())).unwrap();
    let eeprom = dca1000::wire::EepromConfig {
        host_ip: [192, 168, 33, 30].into(),
        card_ip: [192, 168, 33, 180].into(),
        card_mac: [0x12, 0x34, 0x56, 0x78, 0x90, 0x12],
        config_port: 4096,
        data_port: 4098,
    };
    card.write_eeprom(&eeprom).unwrap();
    assert_eq!(emu.shutdown().eeprom_writes, vec![eeprom]);
}

#[test]
fn packet_delay_outside_the_card_range_is_refused_before_sending() {
    let err = PacketConfig::with_delay_us(1000).unwrap_err();
    assert_eq!(radar_hal::Error::from(err).kind(), ErrorKind::InvalidConfig);
}

#[test]
fn client_and_emulator_share_one_port_number_on_two_loopback_addresses() {
    // What `capture` against `emulate-dca` does with TI's ports: 127.0.0.1:P for the host and
    // 127.0.0.2:P for the card. P is a free port here rather than 4096.
    let probe = std::net::UdpSocket::bind((LOCALHOST, 0)).unwrap();
    let port = probe.local_addr().unwrap().port();
    drop(probe);
    let emu = emulator(|c| c.config_addr = SocketAddr::from(([127, 0, 0, 2], port)));
    let mut config = client_config(emu.config_addr());
    config.host_config_port = port;
    let mut card = Dca1000::open(config).unwrap();
    assert_eq!(card.local_addr().unwrap().port(), emu.config_addr().port());
    assert_eq!(card.read_fpga_version().unwrap().to_string(), "2.8 [Record]");
}

#[test]
fn spoofed_and_stale_replies_never_complete_a_command() {
    // A card that answers nothing; others answer for it: another address, and the card's address from
    // another port than its reply port (a reply, then garbage).
    let emu = emulator(|c| c.faults.deaf_after_commands = Some(0));
    let mut config = client_config(emu.config_addr());
    config.command_timeout = Duration::from_millis(300);
    config.command_attempts = 1;
    let mut card = Dca1000::open(config).unwrap();
    let host = card.local_addr().unwrap();
    let other = std::net::UdpSocket::bind("127.0.0.3:0").unwrap();
    let same_ip = std::net::UdpSocket::bind(SocketAddr::new(emu.config_addr().ip(), 0)).unwrap();
    let ok = |code: CommandCode| dca1000::wire::ResponseRepr { code: code.into(), status: 0 };
    other.send_to(&ok(CommandCode::SystemConnect).to_bytes(), host).unwrap();
    same_ip.send_to(&ok(CommandCode::SystemConnect).to_bytes(), host).unwrap();
    same_ip.send_to(b"not a reply", host).unwrap();
    let err = card.system_connect().unwrap_err();
    assert!(matches!(err, Error::Timeout { command: CommandCode::SystemConnect, .. }), "{err}");
    let ignored = card.ignored_replies();
    assert_eq!((ignored.foreign, ignored.malformed), (3, 0), "{ignored:?}");
    drop(emu);
    // With the card answering, a spoofed reply queued before its answer is passed over for the true one.
    let emu = emulator(|_| {});
    let mut card = Dca1000::open(client_config(emu.config_addr())).unwrap();
    let host = card.local_addr().unwrap();
    card.system_connect().unwrap();
    let fake_card = std::net::UdpSocket::bind("127.0.0.4:0").unwrap();
    fake_card.send_to(&ok(CommandCode::RecordStart).to_bytes(), host).unwrap();
    card.read_fpga_version().unwrap();
    assert_eq!(card.ignored_replies().foreign, 1);
}
