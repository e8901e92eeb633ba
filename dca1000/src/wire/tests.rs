use proptest::prelude::*;

use super::*;
use crate::{WireError, format::PcapUdpReader, testutil::fixture};

/// RECORD_START as the reference note spells it out.
static RECORD_START_BYTES: [u8; 8] = [0x5A, 0xA5, 0x05, 0x00, 0x00, 0x00, 0xAA, 0xEE];
/// CONFIG_FPGA_GEN for an IWR1843: raw, 2 lanes, capture, Ethernet, 16 bit, timer 30.
static CONFIG_FPGA_BYTES: [u8; 14] =
    [0x5A, 0xA5, 0x03, 0x00, 0x06, 0x00, 1, 2, 1, 2, 3, 30, 0xAA, 0xEE];

fn udp_payloads(name: &str) -> Vec<crate::format::UdpDatagram> {
    let mut reader = PcapUdpReader::open(fixture(name)).unwrap();
    let mut out = Vec::new();
    while let Some(d) = reader.next_datagram().unwrap() {
        out.push(d);
    }
    out
}

#[test]
fn record_start_encodes_to_the_reference_bytes() {
    let mut buf = [0u8; 32];
    let len = RecordStart.encode(&mut buf).unwrap();
    assert_eq!(&buf[..len], &RECORD_START_BYTES);
    let len = ConfigureFpga(FpgaConfig::default()).encode(&mut buf).unwrap();
    assert_eq!(&buf[..len], &CONFIG_FPGA_BYTES);
    let packet = CommandPacket::new_checked(&CONFIG_FPGA_BYTES[..]).unwrap();
    assert_eq!(packet.code().unwrap(), CommandCode::ConfigFpga);
    assert_eq!(FpgaConfig::from_bytes(packet.payload()).unwrap(), FpgaConfig::default());
}

#[test]
fn test_cmd_pcap_holds_ten_valid_responses_with_version_2_8() {
    let datagrams = udp_payloads("dca1000/test_cmd.pcap");
    assert_eq!(datagrams.len(), 10);
    let mut version = None;
    for d in &datagrams {
        assert_eq!(
            d.payload.len(),
            RESPONSE_BYTES,
            "UDP payload is 8 bytes; Ethernet padding is not part of it"
        );
        assert_eq!(d.dst.port(), 4096);
        let packet = ResponsePacket::new_checked(&d.payload[..]).unwrap();
        let repr = ResponseRepr::parse(&packet);
        assert_eq!(repr.to_bytes()[..], d.payload[..], "response rebuilds byte for byte");
        if packet.code().unwrap() == CommandCode::ReadFpgaVersion {
            version = Some(ReadFpgaVersion.decode_response(packet.status()).unwrap());
        }
    }
    let version = version.expect("a READ_FPGA_VERSION response");
    assert_eq!(version, FpgaVersion { major: 2, minor: 8, playback: false });
    assert_eq!(version.to_string(), "2.8 [Record]");
    assert_eq!(version.to_status(), 0x0402);
}

#[test]
fn test_one_frame_pcap_decodes_to_the_documented_packets() {
    let datagrams = udp_payloads("dca1000/test_one_frame.pcap");
    let control: Vec<_> = datagrams.iter().filter(|d| d.dst.port() == 4096).collect();
    let codes: Vec<(CommandCode, u16)> = control
        .iter()
        .map(|d| {
            let p = ResponsePacket::new_checked(&d.payload[..]).unwrap();
            assert_eq!(d.src.port(), 1024, "the card answers from port 1024");
            (p.code().unwrap(), p.status())
        })
        .collect();
    assert_eq!(
        codes,
        vec![
            (CommandCode::SystemConnect, 0),
            (CommandCode::ResetFpga, 0),
            (CommandCode::ConfigFpga, 0),
            (CommandCode::ConfigPackets, 0),
            (CommandCode::RecordStart, 0),
            (CommandCode::AsyncStatus, 0x0100),
        ]
    );
    let status = AsyncStatus(codes[5].1);
    assert_eq!(status.events().collect::<Vec<_>>(), vec![AsyncEvent::RecordCompleted]);
    assert_eq!(status.to_string(), "0x0100 (REC_COMPLETED)");

    let data: Vec<_> = datagrams.iter().filter(|d| d.dst.port() == 4098).collect();
    assert_eq!(data.len(), 12);
    for (i, d) in data.iter().enumerate() {
        let p = DataPacket::new_checked(&d.payload[..]).unwrap();
        assert_eq!(p.seq(), i as u32 + 1);
        assert_eq!(p.byte_count(), i as u64 * 1456);
        assert_eq!(p.payload().len(), if i == 11 { 368 } else { 1456 });
        // Rebuilding the packet from its parsed fields gives the same bytes.
        let mut buf = [0u8; 1466];
        let len = DataRepr::parse(&p).emit(p.payload(), &mut buf).unwrap();
        assert_eq!(&buf[..len], &d.payload[..]);
    }
}

#[test]
fn views_reject_bad_packets_without_panicking() {
    assert!(matches!(
        CommandPacket::new_checked(&[0x5A, 0xA5][..]),
        Err(WireError::Truncated { .. })
    ));
    assert!(matches!(
        CommandPacket::new_checked(&[0, 0, 5, 0, 0, 0, 0xAA, 0xEE][..]),
        Err(WireError::BadHeader { found: 0, .. })
    ));
    assert!(matches!(
        CommandPacket::new_checked(&[0x5A, 0xA5, 5, 0, 4, 0, 0xAA, 0xEE][..]),
        Err(WireError::Truncated { need: 12, .. })
    ));
    assert!(matches!(
        ResponsePacket::new_checked(&[0x5A, 0xA5, 5, 0, 0, 0, 0, 0][..]),
        Err(WireError::BadFooter { .. })
    ));
    assert!(matches!(DataPacket::new_checked(&[0u8; 9][..]), Err(WireError::Truncated { .. })));
    assert!(matches!(
        DataPacket::new_checked(&[0u8; 1467][..]),
        Err(WireError::PayloadTooLong { .. })
    ));
    assert_eq!(CommandCode::try_from(0x42), Err(WireError::UnknownCommand(0x42)));
}

#[test]
fn packet_delay_converts_to_8_ns_ticks_and_is_range_checked() {
    assert_eq!(PacketConfig::with_delay_us(5).unwrap().delay_ticks, 625);
    assert_eq!(PacketConfig::with_delay_us(25).unwrap().delay_ticks, 3125);
    assert_eq!(PacketConfig::with_delay_us(500).unwrap().delay_ticks, 62_500);
    let err = PacketConfig::with_delay_us(4).unwrap_err();
    assert!(err.to_string().contains("4 µs") && err.to_string().contains("5–500"), "{err}");
    assert!(PacketConfig::with_delay_us(501).is_err());
    let p = PacketConfig::with_delay_us(10).unwrap();
    assert_eq!(p.to_bytes(), [0xBE, 0x05, 0xE2, 0x04, 0, 0]);
    assert_eq!(PacketConfig::from_bytes(&p.to_bytes()).unwrap(), p);
}

#[test]
fn async_status_decodes_every_bit() {
    for event in AsyncEvent::ALL {
        let status = AsyncStatus(1 << event.bit());
        assert_eq!(status.events().collect::<Vec<_>>(), vec![event]);
    }
    let status = AsyncStatus(0b11 | 0x8000);
    assert_eq!(status.to_string(), "0x8003 (NO_LVDS_DATA, NO_HEADER, unknown bits 0x8000)");
    assert_eq!(AsyncStatus(0).to_string(), "0x0000");
}

#[test]
fn eeprom_payload_reverses_addresses() {
    let cfg = EepromConfig {
        host_ip: [192, 168, 33, 30].into(),
        card_ip: [192, 168, 33, 180].into(),
        card_mac: [0x12, 0x34, 0x56, 0x78, 0x90, 0x12],
        config_port: 4096,
        data_port: 4098,
    };
    let bytes = cfg.to_bytes();
    assert_eq!(&bytes[..8], &[30, 33, 168, 192, 180, 33, 168, 192]);
    assert_eq!(&bytes[8..14], &[0x12, 0x90, 0x78, 0x56, 0x34, 0x12]);
    assert_eq!(EepromConfig::from_bytes(&bytes).unwrap(), cfg);
}

proptest! {
    #[test]
    fn command_build_then_parse_is_identity(code: u16, payload in proptest::collection::vec(any::<u8>(), 0..=MAX_COMMAND_PAYLOAD_BYTES)) {
        let mut buf = vec![0u8; 600];
        let repr = CommandRepr { code, payload: &payload };
        let len = repr.emit(&mut buf).unwrap();
        let packet = CommandPacket::new_checked(&buf[..len]).unwrap();
        prop_assert_eq!(CommandRepr::parse(&packet), repr);
    }

    #[test]
    fn response_build_then_parse_is_identity(code: u16, status: u16) {
        let repr = ResponseRepr { code, status };
        let bytes = repr.to_bytes();
        prop_assert_eq!(ResponseRepr::parse(&ResponsePacket::new_checked(&bytes[..]).unwrap()), repr);
    }

    #[test]
    fn data_build_then_parse_is_identity(seq: u32, byte_count in 0..=MAX_BYTE_COUNT, payload in proptest::collection::vec(any::<u8>(), 0..=MAX_DATA_PAYLOAD_BYTES)) {
        let mut buf = vec![0u8; 1466];
        let repr = DataRepr { seq, byte_count };
        let len = repr.emit(&payload, &mut buf).unwrap();
        let packet = DataPacket::new_checked(&buf[..len]).unwrap();
        prop_assert_eq!(DataRepr::parse(&packet), repr);
        prop_assert_eq!(packet.payload(), &payload[..]);
    }

    #[test]
    fn version_status_round_trips(major in 0u8..128, minor in 0u8..128, playback: bool) {
        let v = FpgaVersion { major, minor, playback };
        prop_assert_eq!(FpgaVersion::from_status(v.to_status()), v);
    }

    #[test]
    fn parsers_never_panic_on_random_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..1600)) {
        if let Ok(p) = CommandPacket::new_checked(&bytes[..]) { let _ = (p.code(), p.payload()); }
        if let Ok(p) = ResponsePacket::new_checked(&bytes[..]) { let _ = (p.code(), p.status()); }
        if let Ok(p) = DataPacket::new_checked(&bytes[..]) { let _ = (p.seq(), p.byte_count(), p.payload()); }
        let _ = FpgaConfig::from_bytes(&bytes);
        let _ = PacketConfig::from_bytes(&bytes);
        let _ = EepromConfig::from_bytes(&bytes);
    }
}
