#![expect(
    clippy::single_range_in_vec_init,
    reason = "lists of byte ranges that happen to hold one"
)]

use proptest::prelude::*;

use super::*;

/// A deterministic stream byte: never 0, so zero-fill is visible.
fn stream_byte(offset: u64) -> u8 {
    (offset % 251) as u8 + 1
}

/// Packets of `packet_bytes` covering `total` stream bytes starting at byte count `origin`.
fn packets(origin: u64, total: u64, packet_bytes: u64) -> Vec<(u32, u64, Vec<u8>)> {
    let mut out = Vec::new();
    let mut s = 0;
    let mut seq = 1;
    while s < total {
        let len = packet_bytes.min(total - s);
        out.push((seq, origin + s, (s..s + len).map(stream_byte).collect()));
        s += len;
        seq += 1;
    }
    out
}

fn run(
    config: AssemblerConfig,
    input: &[(u32, u64, Vec<u8>)],
    emit_partial: bool,
) -> (Vec<AssembledFrame>, AssemblerStats) {
    let mut asm = FrameAssembler::new(config);
    let mut frames = Vec::new();
    for (seq, bc, payload) in input {
        asm.push(*seq, *bc, payload);
        while let Some(f) = asm.pop_frame() {
            frames.push(f);
        }
    }
    asm.finish(emit_partial);
    while let Some(f) = asm.pop_frame() {
        frames.push(f);
    }
    (frames, asm.stats().clone())
}

fn expected_frame(index: u64, frame_bytes: usize, zero: &[Range<usize>]) -> Vec<u8> {
    let base = index * frame_bytes as u64;
    let mut bytes: Vec<u8> = (base..base + frame_bytes as u64).map(stream_byte).collect();
    for r in zero {
        bytes[r.clone()].fill(0);
    }
    bytes
}

#[test]
fn in_order_stream_gives_byte_exact_frames() {
    // 1000-byte frames from 1456-byte packets: boundaries fall inside packets.
    let input = packets(0, 10_000, 1456);
    let (frames, stats) = run(AssemblerConfig::new(1000), &input, false);
    assert_eq!(frames.len(), 10);
    for (i, f) in frames.iter().enumerate() {
        assert_eq!(f.index, i as u64);
        assert!(f.is_complete());
        assert_eq!(f.bytes, expected_frame(i as u64, 1000, &[]));
    }
    assert_eq!(
        (stats.frames_complete, stats.gaps, stats.duplicate_packets, stats.late_packets),
        (10, 0, 0, 0)
    );
}

#[test]
fn lost_packet_is_zero_filled_and_recorded_and_the_next_frame_is_intact() {
    let mut input = packets(0, 6000, 500);
    let lost = input.remove(3); // bytes 1500..2000: frame 1 (1000..2000) bytes 500..1000
    assert_eq!(lost.1, 1500);
    let (frames, stats) = run(AssemblerConfig::new(1000), &input, false);
    assert_eq!(frames.len(), 6);
    assert_eq!(frames[1].zero_filled, vec![500..1000]);
    assert_eq!(frames[1].bytes, expected_frame(1, 1000, &[500..1000]));
    assert!(frames[2].is_complete());
    assert_eq!(frames[2].bytes, expected_frame(2, 1000, &[]));
    assert_eq!((stats.gaps, stats.zero_filled_bytes, stats.frames_incomplete), (1, 500, 1));
}

#[test]
fn loss_across_a_frame_boundary_is_split_between_the_frames() {
    let mut input = packets(0, 4000, 300);
    let lost = input.remove(3); // bytes 900..1200
    assert_eq!(lost.1, 900);
    let (frames, _) = run(AssemblerConfig::new(1000), &input, false);
    assert_eq!(frames[0].zero_filled, vec![900..1000]);
    assert_eq!(frames[1].zero_filled, vec![0..200]);
    assert_eq!(frames[1].bytes, expected_frame(1, 1000, &[0..200]));
}

#[test]
fn reordered_packets_are_placed_and_counted() {
    let mut input = packets(0, 5000, 250);
    input.swap(5, 6);
    input.swap(12, 14);
    let (frames, stats) = run(AssemblerConfig::new(1000), &input, false);
    assert_eq!(frames.len(), 5);
    for f in &frames {
        assert_eq!(f.bytes, expected_frame(f.index, 1000, &[]));
    }
    // Packet 5 arrives after 6; 13 and 12 both arrive after 14.
    assert_eq!(stats.out_of_order_packets, 3);
    assert_eq!(stats.late_packets, 0);
}

#[test]
fn duplicates_are_dropped_and_counted() {
    let mut input = packets(0, 3000, 500);
    let dup = input[2].clone();
    input.insert(3, dup.clone());
    input.push(dup); // long after its frame closed
    let (frames, stats) = run(AssemblerConfig::new(1000), &input, false);
    assert_eq!(frames.len(), 3);
    assert!(frames.iter().all(AssembledFrame::is_complete));
    assert_eq!(stats.duplicate_packets, 2);
    assert_eq!(stats.duplicate_bytes, 1000);
}

#[test]
fn packet_for_a_closed_frame_is_late() {
    let mut input = packets(0, 8000, 500);
    let late = input.remove(1); // frame 0, bytes 500..1000
    input.push(late);
    let (frames, stats) = run(AssemblerConfig::new(1000), &input, false);
    assert_eq!(frames.len(), 8);
    assert_eq!(frames[0].zero_filled, vec![500..1000]);
    assert_eq!((stats.late_packets, stats.late_bytes), (1, 500));
}

#[test]
fn late_packet_is_placed_while_its_frame_is_open() {
    let mut input = packets(0, 8000, 500);
    let late = input.remove(1);
    input.insert(4, late); // arrives while frame 0 is still open (3 frames window)
    let mut config = AssemblerConfig::new(1000);
    config.reorder_window_bytes = 4000;
    let (frames, stats) = run(config, &input, false);
    assert!(frames.iter().all(AssembledFrame::is_complete));
    assert_eq!((stats.late_packets, stats.out_of_order_packets), (0, 1));
}

#[test]
fn counter_origin_not_at_zero_is_aligned_to_the_first_packet() {
    let origin = 2_211_840_000 + 123; // the card kept counting; not a frame multiple
    let input = packets(origin, 5000, 1456);
    let (frames, stats) = run(AssemblerConfig::new(1000), &input, false);
    assert_eq!(stats.origin_byte_count, Some(origin));
    assert_eq!(frames.len(), 5);
    for f in &frames {
        assert_eq!(f.bytes, expected_frame(f.index, 1000, &[]));
    }
}

#[test]
fn reordered_first_packet_does_not_shift_the_origin() {
    let mut input = packets(77_000, 5000, 500);
    input.swap(0, 1);
    let (frames, stats) = run(AssemblerConfig::new(1000), &input, false);
    assert_eq!(stats.origin_byte_count, Some(77_000));
    assert!(frames.iter().all(|f| f.bytes == expected_frame(f.index, 1000, &[])));
}

#[test]
fn wholly_missing_frames_are_emitted_zero_filled_so_the_count_is_right() {
    let input: Vec<_> =
        packets(0, 6000, 500).into_iter().filter(|p| !(2000..4000).contains(&p.1)).collect();
    let (frames, stats) = run(AssemblerConfig::new(1000), &input, false);
    assert_eq!(frames.iter().map(|f| f.index).collect::<Vec<_>>(), vec![0, 1, 2, 3, 4, 5]);
    assert_eq!(frames[2].zero_filled, vec![0..1000]);
    assert_eq!(frames[3].zero_filled, vec![0..1000]);
    assert_eq!(stats.frames_incomplete, 2);
}

#[test]
fn one_far_ahead_packet_does_not_move_the_stream() {
    // The stray datagram of issue 16: byte count 10^12 in the middle of a stream.
    let mut input = packets(0, 8000, 500);
    input.insert(5, (5, 1_000_000_000_000, vec![1; 1456]));
    let (frames, stats) = run(AssemblerConfig::new(1000), &input, false);
    assert_eq!(frames.iter().map(|f| f.index).collect::<Vec<_>>(), (0..8).collect::<Vec<_>>());
    assert!(frames.iter().all(|f| f.bytes == expected_frame(f.index, 1000, &[])));
    assert_eq!((stats.implausible_packets, stats.implausible_bytes), (1, 1456));
    assert_eq!((stats.late_packets, stats.frames_skipped, stats.resyncs), (0, 0, 0));
    assert_eq!(stats.bytes, stats.placed_bytes + stats.implausible_bytes);
}

#[test]
fn a_burst_of_backward_counts_is_dropped_and_counted() {
    let mut input = packets(0, 400_000, 1000);
    // 20 packets far behind, each far from the others, in one burst: nothing agrees.
    for i in 0..20u64 {
        input.insert(300, (0, 10_000 + i * 9_000, vec![2; 1000]));
    }
    let (frames, stats) = run(AssemblerConfig::new(1000), &input, false);
    assert_eq!(frames.len(), 400);
    assert!(frames.iter().all(|f| f.bytes == expected_frame(f.index, 1000, &[])));
    assert_eq!((stats.implausible_packets, stats.resyncs, stats.late_packets), (20, 0, 0));
}

#[test]
fn agreeing_packets_far_ahead_move_the_stream_and_the_jump_is_a_gap() {
    // The kernel dropped 500 frames' worth: the stream goes on from there, same origin.
    let input: Vec<_> =
        packets(0, 510_000, 500).into_iter().filter(|p| !(5000..505_000).contains(&p.1)).collect();
    let (frames, stats) = run(AssemblerConfig::new(1000), &input, false);
    assert_eq!(stats.resyncs, 1);
    assert_eq!(stats.resync_gap_bytes, 500_000);
    assert_eq!(stats.resync_events[0].to_byte_count, 505_000);
    assert!(!stats.resync_events[0].restart);
    let after: Vec<_> = frames.iter().filter(|f| f.index >= 505).collect();
    assert_eq!(after.len(), 5);
    assert!(after.iter().all(|f| f.bytes == expected_frame(f.index, 1000, &[])));
    assert_eq!(stats.frames_skipped, 500, "{stats:?}");
    assert_eq!(stats.implausible_packets, 0, "the agreeing packets were placed, not dropped");
}

#[test]
fn a_counter_restart_is_confirmed_then_followed_frame_aligned() {
    // Frames 0..300 and 600 bytes of frame 300, then the card restarts counting from 0 on a new frame.
    // (A restart within the first few frames looks like duplicates and cannot be told.)
    let mut input = packets(0, 300_600, 200);
    let restarted: Vec<_> = packets(0, 4000, 200);
    input.extend(restarted);
    let (frames, stats) = run(AssemblerConfig::new(1000), &input, false);
    assert_eq!(stats.resyncs, 1, "{stats:?}");
    let event = &stats.resync_events[0];
    assert!(event.restart);
    assert_eq!((event.frame, event.to_byte_count, event.gap_bytes), (301, 0, 400));
    assert_eq!(frames.len(), 305);
    assert_eq!(frames[300].zero_filled, vec![600..1000], "the cut frame keeps what came");
    assert_eq!(frames[300].bytes, expected_frame(300, 1000, &[600..1000]));
    for (k, f) in frames[301..].iter().enumerate() {
        assert_eq!(f.index, 301 + k as u64);
        assert_eq!(f.first_byte_count, k as u64 * 1000);
        assert_eq!(f.bytes, expected_frame(k as u64, 1000, &[]), "new frame {k} aligned");
    }
    assert_eq!(stats.implausible_packets, 0);
}

#[test]
fn a_stray_first_packet_does_not_place_the_origin() {
    let mut input = packets(0, 5000, 500);
    input.insert(0, (9, 1 << 40, vec![3; 500]));
    let (frames, stats) = run(AssemblerConfig::new(1000), &input, false);
    assert_eq!(stats.origin_byte_count, Some(0));
    assert_eq!(frames.len(), 5);
    assert!(frames.iter().all(|f| f.bytes == expected_frame(f.index, 1000, &[])));
    assert_eq!(stats.implausible_packets, 1);
}

#[test]
fn replayed_old_data_is_not_taken_for_a_restart() {
    // Eight agreeing packets from the middle of the past stream: not near zero, so not a restart.
    let mut input = packets(0, 305_000, 1000);
    let replay: Vec<_> = input[100..108].to_vec();
    input.splice(300..300, replay);
    let (frames, stats) = run(AssemblerConfig::new(1000), &input, false);
    assert_eq!((stats.resyncs, stats.implausible_packets), (0, 8));
    assert_eq!(frames.len(), 305);
    for f in &frames {
        assert_eq!(
            f.bytes,
            expected_frame(f.index, 1000, &[]),
            "frame {} {:?}",
            f.index,
            f.zero_filled
        );
    }
}

#[test]
fn trailing_partial_frame_is_dropped_or_emitted_on_request() {
    let input = packets(0, 2500, 500);
    let (frames, stats) = run(AssemblerConfig::new(1000), &input, false);
    assert_eq!(frames.len(), 2);
    assert_eq!((stats.trailing_partial_frames, stats.trailing_partial_bytes), (1, 500));
    let (frames, _) = run(AssemblerConfig::new(1000), &input, true);
    assert_eq!(frames.len(), 3);
    assert_eq!(frames[2].zero_filled, vec![500..1000]);
}

#[test]
fn frames_close_without_waiting_for_the_window_once_complete() {
    let mut asm =
        FrameAssembler::new(AssemblerConfig::new(1000).with_origin(StreamOrigin::ByteCount(0)));
    for (seq, bc, p) in packets(0, 1000, 500) {
        asm.push(seq, bc, &p);
    }
    assert_eq!(asm.ready_frames(), 1, "a complete frame is ready at its last byte");
}

/// One step of a random packet schedule.
#[derive(Debug, Clone)]
enum Fate {
    Deliver,
    Drop,
    Duplicate,
    SwapWithNext,
}

fn fate() -> impl Strategy<Value = Fate> {
    prop_oneof![
        20 => Just(Fate::Deliver),
        2 => Just(Fate::Drop),
        1 => Just(Fate::Duplicate),
        1 => Just(Fate::SwapWithNext),
    ]
}

proptest! {
    #[test]
    fn byte_accounting_adds_up_and_frames_have_the_layout_size(
        frame_bytes in 1usize..3000,
        packet_bytes in 1u64..1500,
        total in 0u64..20_000,
        origin in 0u64..1_000_000,
        fates in proptest::collection::vec(fate(), 0..200),
        emit_partial: bool,
    ) {
        let mut input = packets(origin, total, packet_bytes);
        let mut sent = Vec::new();
        let mut i = 0;
        while i < input.len() {
            match fates.get(i).cloned().unwrap_or(Fate::Deliver) {
                Fate::Deliver => sent.push(input[i].clone()),
                Fate::Drop => {}
                Fate::Duplicate => { sent.push(input[i].clone()); sent.push(input[i].clone()); }
                Fate::SwapWithNext if i + 1 < input.len() => { input.swap(i, i + 1); sent.push(input[i].clone()); }
                Fate::SwapWithNext => sent.push(input[i].clone()),
            }
            i += 1;
        }
        let (frames, st) = run(AssemblerConfig::new(frame_bytes), &sent, emit_partial);
        prop_assert_eq!(st.bytes, st.placed_bytes + st.duplicate_bytes + st.late_bytes + st.implausible_bytes);
        let emitted = frames.len() as u64;
        prop_assert_eq!(emitted, st.frames_complete + st.frames_incomplete);
        prop_assert_eq!(emitted * frame_bytes as u64, st.placed_bytes - st.trailing_partial_bytes + st.zero_filled_bytes);
        for f in &frames {
            prop_assert_eq!(f.bytes.len(), frame_bytes);
        }
        for pair in frames.windows(2) {
            prop_assert!(pair[0].index < pair[1].index);
        }
        // With the origin fixed by a delivered first packet, every received byte is where it belongs.
        if sent.first().map(|p| p.1) == Some(origin) {
            for f in &frames {
                let expect = expected_frame(f.index, frame_bytes, &f.zero_filled);
                prop_assert_eq!(&f.bytes, &expect);
            }
        }
    }

    #[test]
    fn dropped_ranges_are_exactly_the_zero_filled_ranges(
        drops in proptest::collection::vec(any::<bool>(), 40),
    ) {
        let input = packets(0, 40 * 300, 300);
        let mut dropped = Vec::new();
        let sent: Vec<_> = input.into_iter().zip(&drops).filter_map(|(p, &d)| {
            if d { dropped.push(p.1..p.1 + 300); None } else { Some(p) }
        }).collect();
        let config = AssemblerConfig::new(1000).with_origin(StreamOrigin::ByteCount(0));
        let (frames, _) = run(config, &sent, true);
        let mut filled: Vec<Range<u64>> = Vec::new();
        for f in &frames {
            for r in &f.zero_filled {
                let abs = f.index * 1000 + r.start as u64..f.index * 1000 + r.end as u64;
                match filled.last_mut() {
                    Some(last) if last.end == abs.start => last.end = abs.end,
                    _ => filled.push(abs),
                }
            }
        }
        let mut merged: Vec<Range<u64>> = Vec::new();
        for r in dropped {
            match merged.last_mut() {
                Some(last) if last.end == r.start => last.end = r.end,
                _ => merged.push(r),
            }
        }
        // The stream ends at the last delivered byte; drops after it are not "in" any frame.
        let last_frame_end = frames.last().map_or(0, |f| (f.index + 1) * 1000);
        let merged: Vec<_> = merged.into_iter().filter(|r| r.start < last_frame_end)
            .map(|r| r.start..r.end.min(last_frame_end)).collect();
        prop_assert_eq!(filled, merged);
    }
}

proptest! {
    /// Arbitrary packets (any byte count, any length, any order): no panic, and the accounts balance.
    #[test]
    fn arbitrary_packets_never_panic_and_accounts_balance(
        frame_bytes in 1usize..5000,
        packets in proptest::collection::vec((any::<u32>(), any::<u64>(), 0usize..1600), 0..60),
        near in proptest::collection::vec((0u64..20_000, 0usize..1600), 0..60),
        emit_partial: bool,
    ) {
        let mut input: Vec<(u32, u64, Vec<u8>)> =
            packets.into_iter().map(|(seq, bc, len)| (seq, bc, vec![0xA5; len])).collect();
        input.extend(near.into_iter().map(|(bc, len)| (0, bc, vec![0x5A; len])));
        let (frames, st) = run(AssemblerConfig::new(frame_bytes), &input, emit_partial);
        prop_assert_eq!(st.bytes, st.placed_bytes + st.duplicate_bytes + st.late_bytes + st.implausible_bytes);
        let emitted = frames.len() as u64;
        prop_assert_eq!(emitted * frame_bytes as u64, st.placed_bytes - st.trailing_partial_bytes + st.zero_filled_bytes);
        prop_assert!(frames.iter().all(|f| f.bytes.len() == frame_bytes));
    }
}

#[test]
fn after_reset_origin_survives_a_lost_first_packet() {
    // Counting from 0 after RESET_FPGA, the first packet lost: FirstPacket would shift every frame by
    // 500 bytes; AfterReset keeps frame 0 at byte 0 and flags only its head.
    let input: Vec<_> = packets(0, 3000, 500).into_iter().skip(1).collect();
    let (frames, _) =
        run(AssemblerConfig::new(1000).with_origin(StreamOrigin::AfterReset), &input, false);
    assert_eq!(frames.len(), 3);
    assert_eq!(frames[0].zero_filled, vec![0..500]);
    assert!(frames[1].zero_filled.is_empty() && frames[2].zero_filled.is_empty());
}

#[test]
fn after_reset_origin_follows_a_card_that_kept_counting() {
    let input = packets(1_519_122 * 1456, 3000, 500);
    let (frames, stats) =
        run(AssemblerConfig::new(1000).with_origin(StreamOrigin::AfterReset), &input, false);
    assert_eq!(stats.origin_byte_count, Some(1_519_122 * 1456));
    assert_eq!(frames.len(), 3);
    assert!(frames.iter().all(|f| f.zero_filled.is_empty()));
}
