//! Client ↔ emulator ↔ capture on loopback: byte-exact frames, and exactly flagged losses.

use std::{ops::Range, time::Duration};

use dca1000::{
    Error, StreamOrigin,
    emulator::{Pacing, Stall},
    format::{CaptureDirReader, CaptureInfo, CaptureWriter, RawFrameSource as _},
};
use radar_hal::{AdcFrame, FrameSource as _, IqOrder, RadarConfig};

use crate::util::{SMALL, rig};

/// Reads frames until the stream ends (after `stop`) and returns (meta, bytes) for each.
fn drain(rig: &mut crate::util::Rig, expect: u64) -> Vec<(radar_hal::FrameMeta, Vec<u8>)> {
    let mut out = Vec::new();
    let mut bytes = Vec::new();
    while (out.len() as u64) < expect {
        match rig.capture.read_raw_frame(&mut bytes) {
            Ok(meta) => out.push((meta, bytes.clone())),
            Err(Error::FrameTimeout { .. }) => break,
            Err(e) => panic!("capture failed: {e}"),
        }
    }
    out
}

/// Waits for the emulator to finish streaming and the capture to have taken every datagram sent.
fn wait_received(rig: &crate::util::Rig) {
    assert!(rig.emulator.wait_idle(Duration::from_secs(20)), "the emulator finished streaming");
    let sent = rig.emulator.report().packets_sent;
    for _ in 0..200 {
        if rig.capture.stats().datagrams >= sent {
            return;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    panic!("the capture received {} of {sent} datagrams", rig.capture.stats().datagrams);
}

/// Waits for the emulator to finish streaming, stops the capture and reads every frame it produced.
fn drain_after_stop(rig: &mut crate::util::Rig) -> Vec<(radar_hal::FrameMeta, Vec<u8>)> {
    wait_received(rig);
    rig.capture.stop();
    let mut out = Vec::new();
    let mut bytes = Vec::new();
    loop {
        match rig.capture.read_raw_frame(&mut bytes) {
            Ok(meta) => out.push((meta, bytes.clone())),
            Err(Error::EndOfStream) => return out,
            Err(e) => panic!("capture failed: {e}"),
        }
    }
}

/// The emulator's dropped stream ranges that fall in frame `index`, as offsets in the frame.
fn lost_in_frame(dropped: &[Range<u64>], index: u64, frame_bytes: u64) -> Vec<Range<usize>> {
    let (start, end) = (index * frame_bytes, (index + 1) * frame_bytes);
    let mut out: Vec<Range<usize>> = Vec::new();
    for r in dropped {
        let (s, e) = (r.start.max(start), r.end.min(end));
        if s < e {
            let local = (s - start) as usize..(e - start) as usize;
            match out.last_mut() {
                Some(last) if last.end == local.start => last.end = local.end,
                _ => out.push(local),
            }
        }
    }
    out
}

#[test]
fn capture_of_n_frames_is_byte_exact() {
    let mut rig = rig(SMALL, 40, |_| {}, |_| {});
    rig.start();
    let frames = drain(&mut rig, 40);
    assert_eq!(frames.len(), 40);
    for (i, (meta, bytes)) in frames.iter().enumerate() {
        assert_eq!(meta.index, i as u64);
        assert!(meta.is_complete(), "frame {i} {:?}", meta.zero_filled);
        assert_eq!(bytes, &rig.source.frame_bytes(i as u64, IqOrder::QFirst), "frame {i}");
    }
    assert!(rig.emulator.wait_idle(Duration::from_secs(5)));
    rig.card.record_stop().unwrap();
    rig.capture.stop();
    let stats = rig.capture.stats();
    assert_eq!(stats.assembler.frames_complete, 40);
    assert_eq!(
        (stats.assembler.gaps, stats.assembler.late_packets, stats.malformed_datagrams),
        (0, 0, 0)
    );
    assert_eq!(stats.assembler.stream_bytes, 40 * SMALL.frame_bytes() as u64);
    let report = rig.emulator.shutdown();
    assert_eq!(report.first_byte_counts, vec![0], "RESET_FPGA zeroed the counters");
    assert_eq!(report.completions_sent, 1);
}

#[test]
fn decoded_frames_equal_the_source_frames() {
    let mut rig = rig(SMALL, 5, |_| {}, |_| {});
    rig.start();
    let mut frame = AdcFrame::new(SMALL);
    let mut expect = AdcFrame::new(SMALL);
    for i in 0..5 {
        let meta = rig.capture.read_frame(&mut frame).unwrap();
        rig.source.fill(i, &mut expect);
        assert_eq!((meta.index, frame.samples()), (i, expect.samples()));
    }
}

#[test]
fn one_percent_loss_and_reordering_flag_exactly_the_lost_ranges() {
    let frames = 300;
    let mut rig = rig(
        SMALL,
        frames,
        |c| {
            c.faults.seed = 42;
            c.faults.loss = 0.01;
            c.faults.reorder = 0.01;
        },
        |_| {},
    );
    rig.start();
    let got = drain_after_stop(&mut rig);
    let report = rig.emulator.shutdown();
    assert!(
        report.dropped.len() >= 5 && report.reordered_packets >= 5,
        "the faults happened: {report:?}"
    );
    assert_eq!(got.len() as u64, frames, "frame count");
    let f = SMALL.frame_bytes() as u64;
    let mut lossy = 0;
    for (meta, bytes) in &got {
        let lost = lost_in_frame(&report.dropped, meta.index, f);
        assert_eq!(meta.zero_filled, lost, "frame {}", meta.index);
        let mut expect = rig.source.frame_bytes(meta.index, IqOrder::QFirst);
        for r in &lost {
            expect[r.clone()].fill(0);
        }
        assert_eq!(bytes, &expect, "frame {}", meta.index);
        lossy += usize::from(!lost.is_empty());
    }
    let stats = rig.capture.stats();
    assert_eq!(stats.assembler.frames_incomplete, lossy as u64);
    let dropped_bytes: u64 = report.dropped.iter().map(|r| r.end - r.start).sum();
    assert_eq!(stats.assembler.zero_filled_bytes, dropped_bytes);
    assert_eq!(stats.assembler.late_packets, 0);
}

#[test]
fn duplicates_are_dropped_and_counted() {
    let mut rig = rig(SMALL, 60, |c| (c.faults.seed, c.faults.duplicate) = (7, 0.05), |_| {});
    rig.start();
    let got = drain_after_stop(&mut rig);
    assert_eq!(got.len(), 60);
    for (meta, bytes) in &got {
        assert_eq!(bytes, &rig.source.frame_bytes(meta.index, IqOrder::QFirst));
    }
    let report = rig.emulator.shutdown();
    assert!(report.duplicated_packets > 0);
    assert_eq!(rig.capture.stats().assembler.duplicate_packets, report.duplicated_packets);
}

#[test]
fn counter_offset_is_aligned_to_the_first_packet() {
    let offset = 2_211_840_000 + 777; // not a frame multiple: xwr's modulo rule would misalign
    let mut rig = rig(
        SMALL,
        20,
        |c| c.faults.counter_offset_bytes = offset,
        |c| c.assembler.origin = StreamOrigin::FirstPacket,
    );
    rig.start();
    let got = drain(&mut rig, 20);
    assert_eq!(got.len(), 20);
    for (i, (meta, bytes)) in got.iter().enumerate() {
        assert_eq!(meta.index, i as u64);
        assert_eq!(bytes, &rig.source.frame_bytes(i as u64, IqOrder::QFirst), "frame {i}");
    }
    assert_eq!(rig.capture.stats().assembler.origin_byte_count, Some(offset));
}

#[test]
fn stalled_card_resumes_without_misaligning_frames() {
    let stall = Stall { after_packets: 10, duration: Duration::from_millis(400) };
    let mut rig = rig(SMALL, 12, |c| c.faults.stall = Some(stall), |_| {});
    rig.start();
    let got = drain(&mut rig, 12);
    assert_eq!(got.len(), 12);
    for (meta, bytes) in &got {
        assert!(meta.is_complete());
        assert_eq!(bytes, &rig.source.frame_bytes(meta.index, IqOrder::QFirst));
    }
    assert_eq!(rig.emulator.report().stalls, 1);
}

#[test]
fn slow_consumer_is_told_by_index_gaps_and_statistics() {
    let frames = 50;
    let mut rig = rig(
        SMALL,
        frames,
        |c| c.pacing = Pacing::PacketDelay(Duration::from_micros(5)),
        |c| c.queue_frames = 2,
    );
    rig.start();
    wait_received(&rig);
    rig.capture.stop();
    let mut indices = Vec::new();
    let mut bytes = Vec::new();
    loop {
        match rig.capture.read_raw_frame(&mut bytes) {
            Ok(meta) => {
                assert_eq!(bytes, rig.source.frame_bytes(meta.index, IqOrder::QFirst));
                indices.push(meta.index);
            }
            Err(Error::EndOfStream) => break,
            Err(e) => panic!("{e}"),
        }
    }
    let stats = rig.capture.stats();
    assert_eq!(indices, vec![frames - 2, frames - 1], "only the newest frames are kept");
    assert_eq!(stats.frames_dropped_overflow, frames - 2);
    assert_eq!(stats.frames_delivered + stats.frames_dropped_overflow, frames);
}

#[test]
fn capture_written_to_disk_reads_back_byte_exact() {
    let mut rig = rig(SMALL, 10, |_| {}, |_| {});
    let dir = tempfile::tempdir().unwrap();
    let mut radar = RadarConfig::radartrack();
    (radar.loops_per_frame, radar.samples_per_chirp) = (SMALL.loops, SMALL.samples);
    assert_eq!(radar.layout(), SMALL);
    let mut info = CaptureInfo::for_config(&radar, "dca1000 tests");
    info.card_addr = Some(rig.emulator.config_addr().to_string());
    let mut writer = CaptureWriter::create(dir.path(), "sensorStart\n", info).unwrap();
    rig.start();
    for (meta, bytes) in drain(&mut rig, 10) {
        writer.write_frame(&bytes, &meta).unwrap();
    }
    rig.capture.stop();
    writer.finish(&rig.capture.stats()).unwrap();
    let toml = std::fs::read_to_string(dir.path().join("capture.toml")).unwrap();
    assert!(toml.contains("frames_complete = 10"), "{toml}");
    let mut reader = CaptureDirReader::open(dir.path(), &radar).unwrap();
    let mut bytes = Vec::new();
    for i in 0..10 {
        let meta = reader.read_raw_frame(&mut bytes).unwrap();
        assert!(meta.is_complete());
        assert_eq!(bytes, rig.source.frame_bytes(i, IqOrder::QFirst));
    }
}

#[test]
fn simulated_radar_frames_arrive_sample_exact() {
    use radar_hal::sim::{Scene, SimRadar};

    let mut radar = RadarConfig::radartrack();
    radar.loops_per_frame = 8; // 3 × 4 × 256 × 8 samples: 98,304 bytes, 67.5 packets per frame
    let scene = Scene::builtin("corridor").expect("built-in scene");
    let sim = SimRadar::new(radar.clone(), scene.clone(), 11).unwrap().with_frame_limit(6);
    let mut reference = SimRadar::new(radar.clone(), scene, 11).unwrap();
    let layout = radar.layout();
    let mut config = dca1000::CaptureConfig::new("127.0.0.1:0".parse().unwrap(), &radar)
        .with_origin(StreamOrigin::ByteCount(0));
    config.queue_frames = 64;
    let mut capture = dca1000::DcaCapture::open(config).unwrap();
    let mut emulator_config = dca1000::emulator::EmulatorConfig::loopback(capture.local_addr());
    emulator_config.pacing = Pacing::PacketDelay(Duration::from_micros(10));
    let emulator =
        dca1000::emulator::Dca1000Emulator::spawn(emulator_config, Box::new(sim)).unwrap();
    let mut card =
        dca1000::Dca1000::open(dca1000::Dca1000Config::loopback(emulator.config_addr())).unwrap();
    card.bring_up(&dca1000::wire::FpgaConfig::default(), &dca1000::wire::PacketConfig::default())
        .unwrap();
    card.record_start().unwrap();
    let mut frame = AdcFrame::new(layout);
    let mut expect = AdcFrame::new(layout);
    for i in 0..6 {
        let meta = capture.read_frame(&mut frame).unwrap();
        reference.synthesize(i, &mut expect);
        assert_eq!(meta.index, i);
        assert!(meta.is_complete());
        assert!(frame.samples() == expect.samples(), "frame {i} differs from the simulation");
    }
    card.record_stop().unwrap();
}
