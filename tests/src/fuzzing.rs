//! Fuzzing entry points: each takes arbitrary bytes and panics only on a bug.
//!
//! The cargo-fuzz targets in `fuzz/` call these functions, and the `fuzz_replay` end-to-end test runs
//! every committed corpus file through them, so CI checks the corpora without a fuzzer. Errors on bad
//! input are expected and ignored; a panic, a broken round trip or a broken invariant is a finding.

#![allow(
    clippy::expect_used,
    clippy::panic,
    reason = "a panic is how a fuzz entry point reports a finding to the fuzzer"
)]

use std::{fs, ops::Range, path::Path};

use dca1000::{
    AssemblerConfig, FrameAssembler, StreamOrigin,
    format::{CaptureDirReader, PcapFrameReader, PcapUdpReader, RawStreamReader, StudioRawReader},
    wire::{
        AsyncStatus, CommandPacket, CommandRepr, DataPacket, DataRepr, EepromConfig, FpgaConfig,
        MAX_BYTE_COUNT, MAX_DATA_PAYLOAD_BYTES, PacketConfig, ResponsePacket, ResponseRepr,
    },
};
use iwr1843_config::{CfgFile, Firmware, Profile, from_radar_config, to_radar_config, validate};
use radar_hal::{AdcFrame, FrameSource, RadarConfig};

/// `.cfg` parsing: parse, print, parse again must give the same file (and the printed text must be
/// the input, byte for byte, as [`CfgFile`] documents); validation for both firmwares and the
/// conversion to a [`RadarConfig`] must not panic, and a converted configuration must convert back.
pub fn cfg_parse(data: &[u8]) {
    let Ok(cfg) = CfgFile::parse_bytes(data) else {
        return;
    };
    let text = cfg.to_string();
    let again = CfgFile::parse(&text);
    assert_eq!(again.as_ref(), Ok(&cfg), "parse ∘ display is not the identity for {text:?}");
    assert!(
        text.as_bytes() == data,
        "display does not give back the parsed text: {:?} became {text:?}",
        String::from_utf8_lossy(data)
    );
    for firmware in Firmware::ALL {
        let _ = validate(&cfg, firmware);
        let (kept, _dropped) = cfg.for_firmware(firmware);
        let _ = CfgFile::parse(&kept.to_string());
    }
    let Ok(config) = to_radar_config(&cfg) else {
        return;
    };
    check_radar_config_round_trip(&config);
}

/// A [`RadarConfig`] converted to a `.cfg` must print to text that parses back to the same file and
/// converts back to the same frame shape.
fn check_radar_config_round_trip(config: &RadarConfig) {
    for firmware in Firmware::ALL {
        let Ok(cfg) = from_radar_config(config, firmware) else {
            continue;
        };
        let text = cfg.to_string();
        let reparsed = CfgFile::parse(&text);
        assert_eq!(
            reparsed.as_ref(),
            Ok(&cfg),
            "generated {firmware} cfg does not parse back: {text:?}"
        );
        let _ = validate(&cfg, firmware);
        match to_radar_config(&cfg) {
            Ok(back) => {
                assert_eq!(back.layout(), config.layout(), "layout changed through {text:?}");
                assert_eq!(back.iq_order, config.iq_order, "I/Q order changed through {text:?}");
            }
            Err(err) => panic!("generated {firmware} cfg does not convert back ({err}): {text:?}"),
        }
    }
}

/// TOML profiles: parse; print and parse again must print the same; a profile that converts gives a
/// self-consistent [`RadarConfig`], and a profile whose `.cfg` passes validation converts back to the
/// same frame shape.
pub fn profile_toml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(profile) = Profile::from_toml(text) else {
        return;
    };
    if let Ok(printed) = profile.to_toml() {
        match Profile::from_toml(&printed) {
            Ok(back) => assert_eq!(
                back.to_toml().as_deref(),
                Ok(printed.as_str()),
                "to_toml ∘ from_toml is not stable"
            ),
            Err(err) => panic!("a printed profile does not parse back ({err}): {printed:?}"),
        }
    }
    let config = profile.to_radar_config();
    if let Ok(config) = &config
        && let Err(err) = config.check()
    {
        panic!("profile {profile:?} gives an inconsistent configuration ({err}): {config:?}");
    }
    if let Ok(cfg) = profile.to_cfg() {
        let text = cfg.to_string();
        assert_eq!(CfgFile::parse(&text).as_ref(), Ok(&cfg), "profile cfg does not parse back");
        let Ok(config) = config else {
            panic!("to_cfg succeeded where to_radar_config failed for {profile:?}");
        };
        match to_radar_config(&cfg) {
            Ok(back) => {
                assert_eq!(back.layout(), config.layout(), "layout changed through {text:?}")
            }
            Err(err) => panic!("profile cfg does not convert back ({err}): {text:?}"),
        }
    }
}

/// DCA1000 wire packets: every view that checks out re-emits through its `Repr` to the same bytes and
/// parses back to the same fields; the typed payloads round-trip too.
pub fn dca_packet(data: &[u8]) {
    if let Ok(packet) = DataPacket::new_checked(data) {
        let repr = DataRepr::parse(&packet);
        let mut buf = vec![0u8; data.len()];
        let len = repr.emit(packet.payload(), &mut buf);
        assert_eq!(len, Ok(data.len()), "data packet re-emits to another length");
        assert_eq!(buf, data, "data packet re-emits to other bytes");
        match DataPacket::new_checked(&buf[..]) {
            Ok(back) => assert_eq!(DataRepr::parse(&back), repr),
            Err(err) => panic!("a re-emitted data packet does not check ({err})"),
        }
        assert!(repr.byte_count <= MAX_BYTE_COUNT);
        assert!(packet.payload().len() <= MAX_DATA_PAYLOAD_BYTES);
    }
    if let Ok(packet) = ResponsePacket::new_checked(data) {
        let repr = ResponseRepr::parse(&packet);
        let bytes = repr.to_bytes();
        assert_eq!(&bytes[..], &data[..bytes.len()], "response re-emits to other bytes");
        match ResponsePacket::new_checked(&bytes[..]) {
            Ok(back) => assert_eq!(ResponseRepr::parse(&back), repr),
            Err(err) => panic!("a re-emitted response does not check ({err})"),
        }
        let _ = packet.code();
        let status = AsyncStatus(repr.status);
        let _ = (status.events().count(), status.unknown_bits());
    }
    if let Ok(packet) = CommandPacket::new_checked(data) {
        let repr = CommandRepr::parse(&packet);
        let mut buf = vec![0u8; repr.buffer_len()];
        let len = repr.emit(&mut buf);
        assert_eq!(len, Ok(packet.total_len()), "command re-emits to another length");
        assert_eq!(&buf[..], &data[..packet.total_len()], "command re-emits to other bytes");
        match CommandPacket::new_checked(&buf[..]) {
            Ok(back) => assert_eq!(CommandRepr::parse(&back), repr),
            Err(err) => panic!("a re-emitted command does not check ({err})"),
        }
        let _ = packet.code();
        typed_payloads(repr.payload);
    }
    typed_payloads(data);
}

/// The typed command payloads: parse → bytes gives back what was parsed.
fn typed_payloads(payload: &[u8]) {
    if let Ok(fpga) = FpgaConfig::from_bytes(payload) {
        assert_eq!(&fpga.to_bytes()[..], &payload[..6], "FPGA config round trip");
    }
    if let Ok(packets) = PacketConfig::from_bytes(payload) {
        assert_eq!(&packets.to_bytes()[..4], &payload[..4], "packet config round trip");
        assert_eq!(PacketConfig::from_bytes(&packets.to_bytes()), Ok(packets));
    }
    if let Ok(eeprom) = EepromConfig::from_bytes(payload) {
        assert_eq!(&eeprom.to_bytes()[..], &payload[..18], "EEPROM config round trip");
    }
}

/// Frame sizes the assembler target picks from.
const ASSEMBLER_FRAME_BYTES: [usize; 8] = [0, 1, 7, 48, 100, 1456, 1460, 3000];

/// The payload byte at absolute stream position `pos`: never zero, so a zero-filled byte and a
/// received one can always be told apart.
fn stream_byte(pos: u64) -> u8 {
    (pos.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 56) as u8 | 1
}

struct Cursor<'a>(&'a [u8]);

impl Cursor<'_> {
    fn byte(&mut self) -> u8 {
        let (first, rest) = self.0.split_first().map_or((0, &[][..]), |(f, r)| (*f, r));
        self.0 = rest;
        first
    }
    fn u24(&mut self) -> u64 {
        u64::from(self.byte()) | u64::from(self.byte()) << 8 | u64::from(self.byte()) << 16
    }
}

/// The frame assembler fed an arbitrary packet sequence: every frame has exactly the frame size,
/// frame indices only grow, zero-filled ranges are sorted, disjoint and inside the frame, every other
/// byte is the stream byte of its card byte count (`first_byte_count` + offset, which a counter restart
/// moves), and the byte accounts balance.
///
/// Input: a header (frame size, window, reorder depth, missing-frame limit, origin, byte-count base,
/// flags; then the implausibility bound and the resynchronisation count), then records: a sequence
/// byte, a byte count and a payload length. The byte count is 24 bits added to the base, or, when the
/// sequence byte's top bit is set, any 48-bit value: byte counts are not bounded, so one record can
/// jump anywhere in the counter, as a stray datagram can.
pub fn frame_assembler(data: &[u8]) {
    let mut input = Cursor(data);
    let h0 = input.byte();
    let h1 = input.byte();
    let frame_bytes = ASSEMBLER_FRAME_BYTES[usize::from(h0 & 7)];
    let open_frames = usize::from((h0 >> 3) & 3) + usize::from(h0 & 0x20 == 0);
    let reorder_window_bytes = [0, 48, 4 * 1456, 64 * 1456][usize::from(h1 & 3)];
    let max_missing_frames = [0, 2, 64, 1000][usize::from((h1 >> 2) & 3)];
    let base =
        [0, 1 << 20, MAX_BYTE_COUNT - (1 << 16), MAX_BYTE_COUNT - 40][usize::from((h1 >> 4) & 3)];
    let emit_partial_last = h1 & 0x40 != 0;
    let recycle = h1 & 0x80 != 0;
    let origin = if h0 & 0x40 != 0 {
        StreamOrigin::ByteCount((base + input.u24()) & MAX_BYTE_COUNT)
    } else {
        StreamOrigin::FirstPacket
    };
    let high_bits = h0 & 0x80 != 0;
    let h2 = input.byte();
    let defaults = AssemblerConfig::new(frame_bytes);
    let max_ahead_bytes =
        [defaults.max_ahead_bytes, 0, 1456, 4 * frame_bytes as u64][usize::from(h2 & 3)];
    let resync_packets = [defaults.resync_packets, 1, 2, 3][usize::from((h2 >> 2) & 3)];
    let config = AssemblerConfig {
        frame_bytes,
        open_frames,
        reorder_window_bytes,
        max_missing_frames,
        origin,
        max_ahead_bytes,
        resync_packets,
    };
    let mut asm = FrameAssembler::new(config);
    let f = asm.config().frame_bytes;
    assert_eq!(f, frame_bytes.max(1), "frame size not kept");

    let mut frames = Vec::new();
    let mut pushed_packets = 0u64;
    let mut pushed_bytes = 0u64;
    let mut payload = Vec::with_capacity(MAX_DATA_PAYLOAD_BYTES);
    let pop_all = |asm: &mut FrameAssembler, frames: &mut Vec<(u64, Vec<Range<usize>>, bool)>| {
        while let Some(frame) = asm.pop_frame() {
            assert_eq!(frame.bytes.len(), f, "frame {} has the wrong size", frame.index);
            assert!(
                asm.stats().origin_byte_count.is_some(),
                "frame {} emitted before the origin was fixed",
                frame.index
            );
            let mut pos = 0;
            for gap in &frame.zero_filled {
                assert!(
                    gap.start >= pos && gap.start < gap.end && gap.end <= f,
                    "bad gap {gap:?} in frame {} of {f} bytes: {:?}",
                    frame.index,
                    frame.zero_filled
                );
                pos = gap.end;
            }
            let mut gaps = frame.zero_filled.iter().peekable();
            for (i, &b) in frame.bytes.iter().enumerate() {
                while gaps.peek().is_some_and(|g| g.end <= i) {
                    gaps.next();
                }
                let in_gap = gaps.peek().is_some_and(|g| g.start <= i);
                let want = if in_gap {
                    0
                } else {
                    stream_byte(frame.first_byte_count.wrapping_add(i as u64))
                };
                assert_eq!(b, want, "frame {} byte {i} (in a gap: {in_gap})", frame.index);
            }
            frames.push((frame.index, frame.zero_filled.clone(), frame.is_complete()));
            assert_eq!(frame.is_complete(), frame.zero_filled.is_empty());
            if recycle {
                let mut buf = frame.bytes;
                buf.fill(0xEE);
                asm.recycle(buf);
            }
        }
    };
    while !input.0.is_empty() {
        let seq_byte = input.byte();
        let seq = u32::from(seq_byte);
        let mut byte_count = if seq_byte & 0x80 != 0 {
            (input.u24() | input.u24() << 24) & MAX_BYTE_COUNT
        } else {
            (base + input.u24()) & MAX_BYTE_COUNT
        };
        let len_code = input.byte();
        let len = if len_code & 0x80 != 0 {
            usize::from(len_code & 0x7f) * 12
        } else {
            usize::from(len_code)
        };
        let len = len.min(MAX_DATA_PAYLOAD_BYTES);
        payload.clear();
        payload.extend((0..len as u64).map(|j| stream_byte(byte_count + j)));
        if high_bits {
            byte_count |= 0xABCD << 48;
        }
        asm.push(seq, byte_count, &payload);
        pushed_packets += 1;
        pushed_bytes += len as u64;
        pop_all(&mut asm, &mut frames);
    }
    asm.finish(emit_partial_last);
    pop_all(&mut asm, &mut frames);

    check_assembler_accounts(&asm, &frames, pushed_packets, pushed_bytes, emit_partial_last);
}

/// The frame order and every account of [`AssemblerStats`](dca1000::AssemblerStats) against what was pushed
/// and what came out.
fn check_assembler_accounts(
    asm: &FrameAssembler,
    frames: &[(u64, Vec<Range<usize>>, bool)],
    pushed_packets: u64,
    pushed_bytes: u64,
    emit_partial_last: bool,
) {
    let f = asm.config().frame_bytes;
    for pair in frames.windows(2) {
        assert!(pair[0].0 < pair[1].0, "frame {} emitted after frame {}", pair[1].0, pair[0].0);
    }
    let s = asm.stats();
    assert_eq!(s.packets, pushed_packets, "packets counted");
    assert_eq!(s.bytes, pushed_bytes, "bytes counted");
    assert_eq!(
        s.bytes,
        s.placed_bytes + s.duplicate_bytes + s.late_bytes + s.implausible_bytes,
        "byte accounts: {s:?}"
    );
    assert!(s.resync_events.len() as u64 <= s.resyncs, "resync events listed: {s:?}");
    let complete = frames.iter().filter(|fr| fr.2).count() as u64;
    assert_eq!(s.frames_complete, complete, "complete frames: {s:?}");
    assert_eq!(s.frames_incomplete, frames.len() as u64 - complete, "incomplete frames: {s:?}");
    let zero_filled: u64 =
        frames.iter().flat_map(|fr| fr.1.iter()).map(|g| (g.end - g.start) as u64).sum();
    assert_eq!(s.zero_filled_bytes, zero_filled, "zero-filled bytes: {s:?}");
    assert_eq!(s.gaps, frames.iter().map(|fr| fr.1.len() as u64).sum::<u64>(), "gaps: {s:?}");
    assert_eq!(
        frames.len() as u64 * f as u64,
        s.placed_bytes - s.trailing_partial_bytes + s.zero_filled_bytes,
        "frame accounts: {s:?}"
    );
    if emit_partial_last {
        assert_eq!(s.trailing_partial_frames, 0, "a partial last frame was dropped: {s:?}");
    }
}

/// A small configuration for the capture readers: 2 loops × 1 TX × 3 RX × 2 samples = 48 bytes.
fn small_config() -> RadarConfig {
    RadarConfig {
        samples_per_chirp: 2,
        tx_of_slot: vec![0],
        rx_channels: vec![0, 1, 2],
        loops_per_frame: 2,
        ..RadarConfig::radartrack()
    }
}

/// Frames read before a reader is declared hung; no input this harness writes holds this many.
fn frame_limit(input_len: usize) -> usize {
    1000 + input_len * 70
}

fn drain(what: &str, mut source: impl FrameSource, config: &RadarConfig, input_len: usize) {
    let frame_bytes = config.frame_bytes();
    let mut frame = AdcFrame::new(config.layout());
    for _ in 0..frame_limit(input_len) {
        match source.read_frame(&mut frame) {
            Ok(meta) => {
                assert_eq!(frame.layout(), config.layout(), "{what}: frame of another shape");
                for gap in &meta.zero_filled {
                    assert!(
                        gap.start <= gap.end && gap.end <= frame_bytes,
                        "{what}: frame {} reports zero-filled bytes {gap:?} outside its {frame_bytes} bytes",
                        meta.index
                    );
                }
            }
            Err(_) => return,
        }
    }
    panic!("{what}: more than {} frames out of {input_len} bytes", frame_limit(input_len));
}

/// Splits `data` at the first `marker`: the part before and, if present, the part after.
fn split_at_marker<'a>(data: &'a [u8], marker: &[u8]) -> (&'a [u8], Option<&'a [u8]>) {
    match data.windows(marker.len()).position(|w| w == marker) {
        Some(at) => (&data[..at], Some(&data[at + marker.len()..])),
        None => (data, None),
    }
}

fn write(path: &Path, bytes: &[u8]) {
    if let Err(err) = fs::write(path, bytes) {
        panic!("cannot write the harness file {}: {err}", path.display());
    }
}

/// Every capture-file reader of [`dca1000::format`] on the bytes (a small 48-byte frame layout): they
/// may fail, but must not panic, hang or report zero-filled ranges outside a frame.
///
/// The bytes are the whole file for each packet or stream reader and `adc_data.bin` of a capture
/// directory. Its `frames.csv` is the text after a line `#frames.csv` in the bytes, up to a line
/// `#gaps.csv` (then `gaps.csv`) and `#capture.toml` (then `capture.toml`); without the marker,
/// `frames.csv` is the bytes too.
pub fn capture_readers(data: &[u8]) {
    let dir = match tempfile::tempdir() {
        Ok(dir) => dir,
        Err(err) => panic!("cannot create the harness directory: {err}"),
    };
    let config = small_config();
    let n = data.len();

    let raw = dir.path().join("capture_Raw_0.bin");
    write(&raw, data);
    write(&dir.path().join("capture_Raw_1.bin"), &data[..n / 2]);
    if let Ok(reader) = RawStreamReader::studio_adc_data(&raw, &config) {
        drain("studio adc_data", reader, &config, n);
    }
    for reordered in [false, true] {
        if let Ok(reader) = RawStreamReader::ti_cli(&raw, &config, reordered) {
            drain("TI CLI raw", reader, &config, n);
        }
    }
    if let Ok(reader) = StudioRawReader::open(&raw, &config) {
        drain("studio Raw_0", reader, &config, n);
    }
    if let Ok(reader) = PcapFrameReader::open(&raw, &config, 4098) {
        drain("pcap frames", reader, &config, n);
    }
    if let Ok(mut reader) = PcapUdpReader::open(&raw) {
        let mut hung = true;
        for _ in 0..frame_limit(n) {
            if !matches!(reader.next_datagram(), Ok(Some(_))) {
                hung = false;
                break;
            }
        }
        assert!(!hung, "pcap datagrams: more than {} datagrams out of {n} bytes", frame_limit(n));
    }

    let cap = dir.path().join("capture");
    if let Err(err) = fs::create_dir(&cap) {
        panic!("cannot create the harness capture directory: {err}");
    }
    write(&cap.join("adc_data.bin"), data);
    let (_, after) = split_at_marker(data, b"#frames.csv\n");
    let csvs = after.unwrap_or(data);
    let (csvs, toml) = split_at_marker(csvs, b"#capture.toml\n");
    let (frames_csv, gaps_csv) = split_at_marker(csvs, b"#gaps.csv\n");
    write(&cap.join("frames.csv"), frames_csv);
    if let Some(gaps) = gaps_csv {
        write(&cap.join("gaps.csv"), gaps);
    }
    if let Some(toml) = toml {
        write(&cap.join("capture.toml"), toml);
    }
    if let Ok(reader) = CaptureDirReader::open(&cap, &config) {
        drain("capture directory", reader, &config, n);
    }
}
