//! Issue 16: a capture does not trust every datagram. The real `radartrack capture` against the DCA1000
//! emulator on loopback (card 127.0.0.2, host 127.0.0.1) while other senders (127.0.0.3) and the card
//! itself put wrong packets on the wire.

use std::{
    fs,
    net::{SocketAddr, UdpSocket},
    path::{Path, PathBuf},
    sync::{
        Arc,
        atomic::{AtomicBool, Ordering},
    },
    thread::JoinHandle,
    time::Duration,
};

use dca1000::{
    emulator::{Injection, PatternSource, Restart},
    wire::{DataRepr, MAX_DATA_PAYLOAD_BYTES, ResponseRepr},
};
use radar_hal::IqOrder;

use crate::{
    capture::{Rig, capture_args, rig, small_config},
    util::{run, stderr},
};

/// SplitMix64, so every run sends the same datagrams.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
}

/// A thread sending datagrams from `from` to `to` every 2 ms until stopped (at most `limit`), each made by
/// `make`; returns how many it sent.
struct Sender {
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<u64>>,
}

impl Sender {
    fn spawn(
        from: [u8; 4],
        to: SocketAddr,
        limit: u64,
        mut make: impl FnMut(u64) -> Vec<u8> + Send + 'static,
    ) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let socket = UdpSocket::bind(SocketAddr::from((from, 0))).unwrap();
        let handle = std::thread::spawn(move || {
            let mut sent = 0;
            while !flag.load(Ordering::SeqCst) && sent < limit {
                if socket.send_to(&make(sent), to).is_ok() {
                    sent += 1;
                }
                std::thread::sleep(Duration::from_millis(2));
            }
            sent
        });
        Self { stop, handle: Some(handle) }
    }

    fn finish(mut self) -> u64 {
        self.stop.store(true, Ordering::SeqCst);
        self.handle.take().unwrap().join().unwrap()
    }
}

fn capture(rig: &Rig, extra: &[&str]) -> (tempfile::TempDir, PathBuf, std::process::Output) {
    let out_dir = tempfile::tempdir().unwrap();
    let out = out_dir.path().join("cap");
    let ports = [rig.config_port.to_string(), rig.data_port.to_string()];
    let mut args = capture_args(out.to_str().unwrap(), rig.cfg_path.to_str().unwrap(), &ports);
    args.extend(extra);
    let res = run(&args);
    (out_dir, out, res)
}

fn capture_toml(dir: &Path) -> toml::Table {
    let text = fs::read_to_string(dir.join("capture.toml")).unwrap();
    text.parse().unwrap_or_else(|e| panic!("capture.toml does not parse: {e}\n{text}"))
}

/// `statistics.<path>` of capture.toml as an integer (0 when absent).
fn stat(toml: &toml::Table, path: &str) -> i64 {
    let mut value = &toml["statistics"];
    for key in path.split('.') {
        match value.get(key) {
            Some(v) => value = v,
            None => return 0,
        }
    }
    value.as_integer().unwrap_or_else(|| panic!("statistics.{path} is not an integer: {value}"))
}

/// The frames of a capture directory: (rows of frames.csv, rows of gaps.csv, adc_data.bin), after checking
/// that frames.csv lists exactly the frames on disk, in order, and agrees with gaps.csv.
fn read_capture(dir: &Path) -> (Vec<Vec<u64>>, Vec<Vec<usize>>, Vec<u8>) {
    let fb = small_config().frame_bytes();
    let frames: Vec<Vec<u64>> = fs::read_to_string(dir.join("frames.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|f| f.parse::<f64>().unwrap() as u64).collect())
        .collect();
    let gaps: Vec<Vec<usize>> = fs::read_to_string(dir.join("gaps.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|f| f.parse().unwrap()).collect())
        .collect();
    let bytes = fs::read(dir.join("adc_data.bin")).unwrap();
    assert_eq!(bytes.len(), frames.len() * fb, "frames.csv lists exactly the frames on disk");
    for (i, row) in frames.iter().enumerate() {
        assert_eq!(row[0], i as u64, "rows in order");
        let filled: usize = gaps.iter().filter(|g| g[0] == i).map(|g| g[2] - g[1]).sum();
        assert_eq!(row[3], filled as u64, "frame {i}: frames.csv agrees with gaps.csv");
        assert_eq!(row[2] == 1, filled == 0, "frame {i}: complete exactly when nothing is filled");
    }
    (frames, gaps, bytes)
}

fn assert_byte_exact(bytes: &[u8], frames: u64) {
    let config = small_config();
    let pattern = PatternSource::new(config.layout(), None, 11);
    assert_eq!(bytes.len() as u64, frames * config.frame_bytes() as u64, "every frame present");
    for (i, chunk) in bytes.chunks_exact(config.frame_bytes()).enumerate() {
        assert_eq!(chunk, pattern.frame_bytes(i as u64, IqOrder::QFirst).as_slice(), "frame {i}");
    }
}

#[test]
fn foreign_datagrams_on_the_data_port_are_counted_and_change_nothing() {
    let rig = rig(60, |_| {});
    let to = SocketAddr::from(([127, 0, 0, 1], rig.data_port));
    // Half shaped as data packets with wild byte counts (10^12 first, as in the issue), half random bytes.
    let mut rng = Rng(16);
    let sender = Sender::spawn([127, 0, 0, 3], to, 5000, move |i| {
        if i % 2 == 0 {
            let byte_count = if i == 0 { 1_000_000_000_000 } else { rng.next() & ((1 << 48) - 1) };
            let repr = DataRepr { seq: 5, byte_count };
            let mut buf = vec![0u8; 10 + MAX_DATA_PAYLOAD_BYTES];
            let payload = [0xEE; MAX_DATA_PAYLOAD_BYTES];
            let n = repr.emit(&payload, &mut buf).unwrap();
            buf.truncate(n);
            buf
        } else {
            let len = (rng.next() % 9001) as usize;
            (0..len).map(|_| rng.next() as u8).collect()
        }
    });
    std::thread::sleep(Duration::from_millis(100));
    let (_d, out, res) = capture(&rig, &["--frames", "50"]);
    let sent = sender.finish();
    assert!(res.status.success(), "{}", stderr(&res));
    let (frames, gaps, bytes) = read_capture(&out);
    assert_eq!(frames.len(), 50);
    assert!(gaps.is_empty(), "nothing zero-filled: {gaps:?}");
    assert_byte_exact(&bytes, 50);
    let toml = capture_toml(&out);
    assert_eq!(toml["status"].as_str(), Some("complete"), "{toml}");
    let foreign = stat(&toml, "card.foreign_datagrams");
    assert!(foreign > 50 && foreign as u64 <= sent, "{foreign} of {sent} counted: {toml}");
    assert_eq!(stat(&toml, "card.assembler.implausible_packets"), 0, "none reached the assembler");
    assert!(stderr(&res).contains("127.0.0.3"), "the warning names the sender: {}", stderr(&res));
    assert!(
        stderr(&res).matches("not the capture card").count() <= 2,
        "one rate-limited warning, not one per datagram: {}",
        stderr(&res)
    );
}

#[test]
fn implausible_packets_from_the_card_itself_are_dropped_and_counted() {
    // Behind the stream by more than the reorder window and the three open frames (191,488 bytes here),
    // each far from the others: nothing for a resynchronisation to agree on.
    let backwards: Vec<i64> = (0..12).map(|k| -200_000 - k * 10_000).collect();
    let rig = rig(60, |e| {
        e.faults.injections = vec![
            Injection { after_packets: 100, offsets: vec![1_000_000_000_000] },
            Injection { after_packets: 400, offsets: backwards },
        ];
    });
    let (_d, out, res) = capture(&rig, &["--frames", "40"]);
    assert!(res.status.success(), "{}", stderr(&res));
    assert_eq!(rig.emulator.shutdown().injected_packets, 13);
    let (frames, gaps, bytes) = read_capture(&out);
    assert_eq!(frames.len(), 40);
    assert!(gaps.is_empty(), "{gaps:?}");
    assert_byte_exact(&bytes, 40);
    let toml = capture_toml(&out);
    assert_eq!(stat(&toml, "card.assembler.implausible_packets"), 13, "{toml}");
    assert_eq!(stat(&toml, "card.assembler.implausible_bytes"), 13 * 1456);
    assert_eq!(stat(&toml, "card.assembler.resyncs"), 0);
    assert_eq!(stat(&toml, "card.assembler.late_packets"), 0);
    assert_eq!(stat(&toml, "card.assembler.frames_skipped"), 0);
    assert_eq!(toml["status"].as_str(), Some("complete"), "{toml}");
}

#[test]
fn a_card_that_restarts_its_counter_is_followed_with_a_gap_of_the_right_size() {
    let frame_bytes = small_config().frame_bytes();
    let rig = rig(60, |e| e.faults.restart = Some(Restart { in_frame: 20, after_bytes: 10_000 }));
    let (_d, out, res) = capture(&rig, &["--frames", "30"]);
    assert!(res.status.success(), "{}", stderr(&res));
    assert_eq!(rig.emulator.shutdown().restarts, 1);
    let (frames, gaps, bytes) = read_capture(&out);
    assert_eq!(frames.len(), 30);
    assert_eq!(gaps, vec![vec![20, 10_000, frame_bytes]], "the cut frame's rest, and only that");
    let config = small_config();
    let pattern = PatternSource::new(config.layout(), None, 11);
    for (i, chunk) in bytes.chunks_exact(frame_bytes).enumerate() {
        let mut want = pattern.frame_bytes(i as u64, IqOrder::QFirst);
        if i == 20 {
            want[10_000..].fill(0);
        }
        assert_eq!(chunk, want.as_slice(), "frame {i} (frames after the restart aligned)");
    }
    let toml = capture_toml(&out);
    assert_eq!(stat(&toml, "card.assembler.resyncs"), 1, "{toml}");
    assert_eq!(stat(&toml, "card.assembler.resync_gap_bytes"), (frame_bytes - 10_000) as i64);
    assert_eq!(toml["status"].as_str(), Some("incomplete"), "{toml}");
    let reason = toml["reason"].as_str().unwrap();
    assert!(reason.contains("1 of 30 frames incomplete") && reason.contains("moved 1"), "{reason}");
}

#[test]
fn a_spoofed_control_reply_from_another_address_is_ignored() {
    let rig = rig(30, |_| {});
    // Every command "fails" (status 1) from 127.0.0.3, many times before the card's true answer: a
    // client that took it would give up on the first command.
    let to = SocketAddr::from(([127, 0, 0, 1], rig.config_port));
    let spoofer = Sender::spawn([127, 0, 0, 3], to, 5000, |i| {
        ResponseRepr { code: (i % 14 + 1) as u16, status: 1 }.to_bytes().to_vec()
    });
    std::thread::sleep(Duration::from_millis(100));
    let (_d, out, res) = capture(&rig, &["--frames", "10"]);
    let spoofed = spoofer.finish();
    assert!(res.status.success(), "{}", stderr(&res));
    let (frames, _, bytes) = read_capture(&out);
    assert_eq!(frames.len(), 10);
    assert_byte_exact(&bytes, 10);
    let toml = capture_toml(&out);
    let ignored = stat(&toml, "control_ignored.foreign");
    assert!(ignored > 0 && ignored as u64 <= spoofed, "{ignored} of {spoofed}: {toml}");
    assert!(stderr(&res).contains("127.0.0.3"), "{}", stderr(&res));
}

#[test]
fn a_card_that_goes_away_fails_the_capture_with_consistent_files() {
    // 15 frames (0.3 s), then the card streams no more while a 4 s capture was asked for.
    let rig = rig(15, |_| {});
    let (_d, out, res) = capture(&rig, &["--duration", "4"]);
    assert_eq!(res.status.code(), Some(1), "{}", stderr(&res));
    assert!(stderr(&res).contains("went away"), "{}", stderr(&res));
    let (frames, _, bytes) = read_capture(&out);
    assert_eq!(frames.len(), 15);
    assert_byte_exact(&bytes, 15);
    let toml = capture_toml(&out);
    assert_eq!(toml["status"].as_str(), Some("failed"), "{toml}");
    assert!(toml["reason"].as_str().unwrap().contains("went away"), "{toml}");
    assert_eq!(stat(&toml, "written.frames"), 15);
    assert_eq!(toml["frames"].as_integer(), Some(15));
    assert!(rig.emulator.shutdown().commands.contains(&0x06), "the card is stopped");
}

/// A pcap (Ethernet, microsecond timestamps) of UDP datagrams `(source address, payload)` to port 4098.
fn write_pcap(path: &Path, datagrams: &[([u8; 4], Vec<u8>)]) {
    let mut out = Vec::new();
    out.extend(0xA1B2_C3D4u32.to_le_bytes());
    out.extend(2u16.to_le_bytes());
    out.extend(4u16.to_le_bytes());
    out.extend([0u8; 8]);
    out.extend(65_535u32.to_le_bytes());
    out.extend(1u32.to_le_bytes()); // Ethernet
    for (i, (src, payload)) in datagrams.iter().enumerate() {
        let udp_len = 8 + payload.len();
        let ip_len = 20 + udp_len;
        let mut frame = vec![0u8; 12];
        frame.extend([0x08, 0x00]);
        frame.extend([0x45, 0]);
        frame.extend((ip_len as u16).to_be_bytes());
        frame.extend([0, 0, 0, 0, 64, 17, 0, 0]);
        frame.extend(src);
        frame.extend([192, 168, 33, 30]);
        frame.extend(1024u16.to_be_bytes());
        frame.extend(4098u16.to_be_bytes());
        frame.extend((udp_len as u16).to_be_bytes());
        frame.extend([0, 0]);
        frame.extend(payload);
        out.extend(1_000u32.to_le_bytes());
        out.extend((i as u32).to_le_bytes());
        out.extend((frame.len() as u32).to_le_bytes());
        out.extend((frame.len() as u32).to_le_bytes());
        out.extend(frame);
    }
    fs::write(path, out).unwrap();
}

/// Data packets carrying `frames` frames of the pattern with `seed`, from byte count 0.
fn pattern_packets(seed: u64, frames: u64) -> Vec<Vec<u8>> {
    let pattern = PatternSource::new(small_config().layout(), None, seed);
    let stream: Vec<u8> =
        (0..frames).flat_map(|i| pattern.frame_bytes(i, IqOrder::QFirst)).collect();
    stream
        .chunks(MAX_DATA_PAYLOAD_BYTES)
        .enumerate()
        .map(|(k, chunk)| {
            let repr =
                DataRepr { seq: k as u32 + 1, byte_count: (k * MAX_DATA_PAYLOAD_BYTES) as u64 };
            let mut buf = vec![0u8; 10 + chunk.len()];
            repr.emit(chunk, &mut buf).unwrap();
            buf
        })
        .collect()
}

#[test]
fn a_pcap_with_two_senders_is_read_from_the_card_that_dca_ip_selects() {
    // Two cards on one LAN stream to the same port with the same byte counts, packet by packet.
    let (a, b) = ([192, 168, 33, 180], [192, 168, 33, 181]);
    let datagrams: Vec<_> = pattern_packets(11, 5)
        .into_iter()
        .zip(pattern_packets(12, 5))
        .flat_map(|(pa, pb)| [(a, pa), (b, pb)])
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let pcap = dir.path().join("two.pcap");
    write_pcap(&pcap, &datagrams);
    let cfg = dir.path().join("small.cfg");
    fs::write(&cfg, crate::capture::SMALL_CFG).unwrap();
    let config = small_config();
    for (ip, seed, dca_ip) in
        [(a, 11, None), (a, 11, Some("192.168.33.180")), (b, 12, Some("192.168.33.181"))]
    {
        let out = dir.path().join(format!("conv-{seed}-{}", dca_ip.is_some()));
        let mut args = vec!["convert", pcap.to_str().unwrap(), "--out", out.to_str().unwrap()];
        args.extend(["--cfg", cfg.to_str().unwrap()]);
        if let Some(dca_ip) = dca_ip {
            args.extend(["--dca-ip", dca_ip]);
        }
        let res = run(&args);
        assert!(res.status.success(), "{}", stderr(&res));
        let other = if ip == a { "192.168.33.181" } else { "192.168.33.180" };
        assert!(stderr(&res).contains(other), "the other sender is named: {}", stderr(&res));
        let bytes = fs::read(out.join("adc_data.bin")).unwrap();
        let pattern = PatternSource::new(config.layout(), None, seed);
        assert_eq!(bytes.len(), 5 * config.frame_bytes(), "{dca_ip:?}");
        for (i, chunk) in bytes.chunks_exact(config.frame_bytes()).enumerate() {
            let want = pattern.frame_bytes(i as u64, IqOrder::QFirst);
            assert_eq!(chunk, want.as_slice(), "frame {i} of {ip:?} ({dca_ip:?})");
        }
    }
}

#[test]
fn run_takes_only_the_cards_datagrams_too() {
    let rig = rig(40, |_| {});
    let cli = iwr1843_config::emulator::CliEmulator::builder(iwr1843_config::Firmware::StudioCli)
        .build()
        .unwrap();
    let to = SocketAddr::from(([127, 0, 0, 1], rig.data_port));
    let sender = Sender::spawn([127, 0, 0, 3], to, 5000, |i| {
        let repr = DataRepr { seq: 5, byte_count: 1_000_000_000_000 + i * 1456 };
        let mut buf = vec![0u8; 10 + MAX_DATA_PAYLOAD_BYTES];
        repr.emit(&[0xEE; MAX_DATA_PAYLOAD_BYTES], &mut buf).unwrap();
        buf
    });
    std::thread::sleep(Duration::from_millis(100));
    let dir = tempfile::tempdir().unwrap();
    let (record, est) = (dir.path().join("raw"), dir.path().join("est.csv"));
    let mut args = crate::capture::run_args(&rig, cli.path(), &record, &est);
    args.extend(["--frames", "20", "--no-dashboard"].map(String::from));
    let res = crate::util::radartrack().args(&args).output().unwrap();
    sender.finish();
    assert!(res.status.success(), "{}", stderr(&res));
    let (frames, gaps, bytes) = read_capture(&record);
    assert_eq!((frames.len(), gaps.len()), (20, 0));
    assert_byte_exact(&bytes, 20);
    let toml = capture_toml(&record);
    assert_eq!(toml["status"].as_str(), Some("complete"), "{toml}");
    assert!(stat(&toml, "card.foreign_datagrams") > 0, "{toml}");
    assert_eq!(fs::read_to_string(&est).unwrap().lines().count(), 21, "an estimate per frame");
}
