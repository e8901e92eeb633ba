//! From data packets to frames, by byte count: the pure state machine at the heart of every capture
//! path (live UDP, pcap, mmWave Studio raw files).
//!
//! A frame is the byte range `[k·F, (k+1)·F)` of the stream, F the frame's wire size, measured from the
//! stream origin. Packet indices are never used to place data: the FPGA's byte count is the only
//! position, so a short packet or a lost one can never shift later frames.
//!
//! # Stream origin
//!
//! The card's counters persist from power-on or the last RESET_FPGA, so a capture's first byte count
//! need not be 0. [`StreamOrigin::FirstPacket`] (the default) takes the smallest byte count among the
//! first [`ORIGIN_SETTLE_PACKETS`] packets as the start of frame 0: with RECORD_START sent before the
//! radar starts (TI's order), that is where the radar's first frame began, whatever earlier captures
//! left in the counters. xwr instead rounds the first byte count down to a multiple of the frame size
//! (`bc − bc mod F`), which is right only if every earlier capture on that card ended on a frame
//! boundary; it silently misaligns after a capture stopped mid-frame, so we do not use it. Looking at
//! several packets rather than one survives a reordered first packet; a lost first packet cannot be
//! detected by any rule, which is why [`StreamOrigin::ByteCount`]`(0)` is the better choice right after
//! RESET_FPGA, which zeroes the counters.
//!
//! # Implausible packets and resynchronisation
//!
//! A datagram on the data port is not trusted just because it parses: one packet whose byte count says
//! 10¹² would otherwise move the stream ~447,000 frames ahead and make every real packet after it late.
//! A packet that starts more than [`AssemblerConfig::max_ahead_bytes`] past the end of the stream so far,
//! or ends further behind it than the reorder window and the open frames reach, does not move the stream:
//! it is held, and dropped and counted ([`AssemblerStats::implausible_packets`]) as soon as a plausible
//! packet brings new data. Only when [`AssemblerConfig::resync_packets`] consecutive held packets agree
//! with each other (each within [`RESYNC_AGREE_BYTES`] of the others) does the stream move there, and the
//! held packets are placed:
//! - ahead: the bytes in between were lost (a burst the kernel dropped): the origin stays, and the jump is
//!   a gap like any other (wholly missing frames zero-filled, or skipped beyond `max_missing_frames`);
//! - behind, to a byte count inside the first [`AssemblerConfig::max_ahead_bytes`] of the counter: the card
//!   restarted its counters (RESET_FPGA, a power cycle). The frame in progress is closed with its missing
//!   part zero-filled, and the new count starts the next frame.
//!
//! Each accepted move is counted in [`AssemblerStats::resyncs`] and listed (the first
//! [`MAX_RESYNC_EVENTS`]) with its gap. During the first [`ORIGIN_SETTLE_PACKETS`] packets the origin is
//! taken from the largest group of agreeing packets, so a stray first packet cannot place it either.

use std::{collections::VecDeque, ops::Range};

use serde::{Deserialize, Serialize};

/// Packets looked at before [`StreamOrigin::FirstPacket`] fixes the origin.
pub const ORIGIN_SETTLE_PACKETS: usize = 8;

/// Held (implausible) packets agree with each other when each starts within this many bytes of the
/// range the others cover: four full packets, so reordering inside the new stream still agrees.
pub const RESYNC_AGREE_BYTES: u64 = 4 * crate::wire::MAX_DATA_PAYLOAD_BYTES as u64;

/// Resynchronisations listed in [`AssemblerStats::resync_events`] (all are counted).
pub const MAX_RESYNC_EVENTS: usize = 16;

/// Where frame 0 starts in the card's byte count.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StreamOrigin {
    /// The smallest byte count among the first [`ORIGIN_SETTLE_PACKETS`] packets.
    #[default]
    FirstPacket,
    /// A known byte count (0 after RESET_FPGA).
    ByteCount(u64),
    /// After RESET_FPGA the card counts from 0, but a card that kept counting across captures does not.
    /// Take 0 when the smallest byte count among the first [`ORIGIN_SETTLE_PACKETS`] packets lies inside
    /// the first frame (a fresh count: losing the very first packets then does not misalign anything),
    /// and that smallest byte count otherwise (the stream starts where the radar started).
    AfterReset,
}

/// How the assembler groups packets into frames.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AssemblerConfig {
    /// Wire bytes of one frame.
    pub frame_bytes: usize,
    /// Frames kept open for late packets (at least 1).
    pub open_frames: usize,
    /// A frame closes once data this far past its end has arrived, even if its neighbours are open:
    /// the reordering depth tolerated, in bytes.
    pub reorder_window_bytes: u64,
    /// A jump of more wholly missing frames than this is skipped (the frame index jumps) rather than
    /// emitted as zero-filled frames; it bounds the work a corrupt byte count can cause.
    pub max_missing_frames: u64,
    /// Where frame 0 starts.
    pub origin: StreamOrigin,
    /// A packet starting further than this past the end of the stream so far is implausible.
    pub max_ahead_bytes: u64,
    /// Consecutive agreeing implausible packets that move the stream (a resynchronisation); at least 1.
    pub resync_packets: usize,
}

impl AssemblerConfig {
    /// Defaults for frames of `frame_bytes`: 3 open frames, 64 packets of reordering, 64 missing frames,
    /// a packet more than 4 frames (at least 64 full packets) ahead implausible, 8 agreeing packets to
    /// resynchronise.
    pub fn new(frame_bytes: usize) -> Self {
        let packets_64 = 64 * crate::wire::MAX_DATA_PAYLOAD_BYTES as u64;
        Self {
            frame_bytes,
            open_frames: 3,
            reorder_window_bytes: packets_64,
            max_missing_frames: 64,
            origin: StreamOrigin::FirstPacket,
            max_ahead_bytes: (4 * frame_bytes as u64).max(packets_64),
            resync_packets: ORIGIN_SETTLE_PACKETS,
        }
    }

    /// The same with `origin`.
    pub fn with_origin(mut self, origin: StreamOrigin) -> Self {
        self.origin = origin;
        self
    }
}

/// One frame out of the assembler.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AssembledFrame {
    /// Frame number since the stream origin.
    pub index: u64,
    /// The card's byte count of the frame's first byte (48-bit counter, not wrapped).
    pub first_byte_count: u64,
    /// The frame's wire bytes (exactly `frame_bytes`), zero where nothing arrived.
    pub bytes: Vec<u8>,
    /// Byte ranges of `bytes` that were zero-filled, sorted; empty for a complete frame.
    pub zero_filled: Vec<Range<usize>>,
}

impl AssembledFrame {
    /// Whether every byte arrived.
    pub fn is_complete(&self) -> bool {
        self.zero_filled.is_empty()
    }
}

/// One accepted resynchronisation of the stream.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ResyncEvent {
    /// The first frame index at the new position.
    pub frame: u64,
    /// The end of the stream before the move, in the card's byte count.
    pub from_byte_count: u64,
    /// The byte count the agreeing packets started at.
    pub to_byte_count: u64,
    /// Whether the card restarted its counter (the count went back), rather than skipping ahead.
    pub restart: bool,
    /// Stream bytes lost by the move: the jump ahead, or the rest of the frame a restart cut.
    pub gap_bytes: u64,
}

/// Counters of everything the assembler saw.
///
/// After [`FrameAssembler::finish`] the accounts balance:
/// `bytes = placed_bytes + duplicate_bytes + late_bytes + implausible_bytes` and
/// `(frames_complete + frames_incomplete) × F = placed_bytes − trailing_partial_bytes + zero_filled_bytes`.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct AssemblerStats {
    /// Packets pushed.
    pub packets: u64,
    /// Payload bytes pushed.
    pub bytes: u64,
    /// Payload bytes written into a frame.
    pub placed_bytes: u64,
    /// Packets that carried only bytes already received.
    pub duplicate_packets: u64,
    /// Bytes received twice.
    pub duplicate_bytes: u64,
    /// Packets (or parts) that arrived after their frame was closed, or before the origin; dropped.
    pub late_packets: u64,
    /// Bytes dropped as late.
    pub late_bytes: u64,
    /// Packets whose byte count jumped implausibly far ahead or behind and that no resynchronisation
    /// confirmed; dropped.
    pub implausible_packets: u64,
    /// Bytes of those packets.
    pub implausible_bytes: u64,
    /// Accepted resynchronisations (the stream moved after agreeing packets).
    pub resyncs: u64,
    /// Stream bytes lost by resynchronisations.
    pub resync_gap_bytes: u64,
    /// The first [`MAX_RESYNC_EVENTS`] resynchronisations.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub resync_events: Vec<ResyncEvent>,
    /// Packets placed behind data that had already arrived (reordered but in time).
    pub out_of_order_packets: u64,
    /// Zero-filled ranges in emitted frames.
    pub gaps: u64,
    /// Zero-filled bytes in emitted frames.
    pub zero_filled_bytes: u64,
    /// Frames emitted with every byte.
    pub frames_complete: u64,
    /// Frames emitted with zero-filled ranges.
    pub frames_incomplete: u64,
    /// Wholly missing frames skipped by a jump larger than `max_missing_frames` (not emitted).
    pub frames_skipped: u64,
    /// A last frame whose end never arrived, dropped by [`FrameAssembler::finish`]`(false)`.
    pub trailing_partial_frames: u64,
    /// Bytes of that frame.
    pub trailing_partial_bytes: u64,
    /// The byte count taken as the stream origin, once fixed.
    pub origin_byte_count: Option<u64>,
    /// Stream bytes the card says it sent (highest byte count + length − origin).
    pub stream_bytes: u64,
}

#[derive(Debug)]
struct OpenFrame {
    index: u64,
    first_byte_count: u64,
    buf: Vec<u8>,
    /// Received ranges, sorted, disjoint and not touching.
    covered: Vec<Range<usize>>,
    covered_bytes: usize,
}

#[derive(Debug, Default, Clone, Copy)]
struct Outcome {
    new: u64,
    duplicate: u64,
    late: u64,
}

/// The packet → frame state machine. It never touches a socket or a clock.
///
/// # Examples
///
/// ```
/// use dca1000::{AssemblerConfig, FrameAssembler, StreamOrigin};
///
/// let mut asm = FrameAssembler::new(AssemblerConfig::new(8).with_origin(StreamOrigin::ByteCount(0)));
/// asm.push(1, 0, &[1, 2, 3, 4, 5, 6]);
/// asm.push(3, 10, &[3, 4, 5, 6]); // bytes 6..10 never came
/// asm.finish(true);
/// let frame0 = asm.pop_frame().expect("frame 0");
/// assert_eq!(frame0.zero_filled, vec![6..8]);
/// let frame1 = asm.pop_frame().expect("frame 1");
/// assert_eq!((frame1.bytes.as_slice(), frame1.zero_filled.as_slice()), (&[0, 0, 3, 4, 5, 6, 0, 0][..], &[0..2, 6..8][..]));
/// ```
#[derive(Debug)]
pub struct FrameAssembler {
    config: AssemblerConfig,
    /// The byte count at stream offset `origin_offset`.
    origin: Option<u64>,
    /// Stream offset of `origin` (non-zero after a counter restart).
    origin_offset: u64,
    settle: Vec<(u64, Vec<u8>)>,
    /// Implausible packets held until they are confirmed or refuted.
    held: Vec<(u64, Vec<u8>)>,
    open: VecDeque<OpenFrame>,
    /// Index of `open.front()`, or of the next frame to open when none is.
    next_index: u64,
    highest_end: u64,
    /// Zero-filled ranges of recently closed frames, to tell a duplicate from a late packet.
    recent: VecDeque<(u64, Vec<Range<usize>>)>,
    ready: VecDeque<AssembledFrame>,
    pool: Vec<Vec<u8>>,
    stats: AssemblerStats,
}

impl FrameAssembler {
    /// An assembler for `config`. A zero `frame_bytes` is treated as 1, `open_frames` and
    /// `resync_packets` as at least 1.
    pub fn new(mut config: AssemblerConfig) -> Self {
        config.frame_bytes = config.frame_bytes.max(1);
        config.open_frames = config.open_frames.max(1);
        config.resync_packets = config.resync_packets.max(1);
        let origin = match config.origin {
            StreamOrigin::ByteCount(bc) => Some(bc),
            StreamOrigin::FirstPacket | StreamOrigin::AfterReset => None,
        };
        let stats = AssemblerStats { origin_byte_count: origin, ..AssemblerStats::default() };
        Self {
            config,
            origin,
            origin_offset: 0,
            settle: Vec::new(),
            held: Vec::new(),
            open: VecDeque::new(),
            next_index: 0,
            highest_end: 0,
            recent: VecDeque::new(),
            ready: VecDeque::new(),
            pool: Vec::new(),
            stats,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &AssemblerConfig {
        &self.config
    }

    /// The counters so far.
    pub fn stats(&self) -> &AssemblerStats {
        &self.stats
    }

    /// Feeds one data packet: its sequence number (informational), byte count (48 bits, as on the
    /// wire; higher bits are ignored) and payload.
    pub fn push(&mut self, seq: u32, byte_count: u64, payload: &[u8]) {
        let _ = seq;
        let byte_count = byte_count & crate::wire::MAX_BYTE_COUNT;
        self.stats.packets += 1;
        self.stats.bytes += payload.len() as u64;
        match self.origin {
            Some(_) => self.accept(byte_count, payload),
            None => {
                self.settle.push((byte_count, payload.to_vec()));
                if self.settle.len() >= ORIGIN_SETTLE_PACKETS {
                    self.fix_origin();
                }
            }
        }
    }

    /// Ends the stream: closes every open frame. The last frame, if its end never arrived, is emitted
    /// zero-filled when `emit_partial_last` is true and dropped and counted otherwise.
    pub fn finish(&mut self, emit_partial_last: bool) {
        if self.origin.is_none() {
            self.fix_origin();
        }
        self.refute_held();
        while let Some(back) = self.open.back() {
            let f = self.config.frame_bytes;
            let reaches_end = back.covered.last().is_some_and(|r| r.end == f);
            if self.open.len() == 1 && !reaches_end && !emit_partial_last {
                if let Some(frame) = self.open.pop_back() {
                    self.stats.trailing_partial_frames += 1;
                    self.stats.trailing_partial_bytes += frame.covered_bytes as u64;
                    self.next_index = frame.index + 1;
                    self.recycle(frame.buf);
                }
                break;
            }
            self.close_front();
        }
    }

    /// The next finished frame, oldest first.
    pub fn pop_frame(&mut self) -> Option<AssembledFrame> {
        self.ready.pop_front()
    }

    /// Finished frames waiting to be popped.
    pub fn ready_frames(&self) -> usize {
        self.ready.len()
    }

    /// Gives a frame buffer back for reuse, so steady-state assembly does not allocate.
    pub fn recycle(&mut self, mut buf: Vec<u8>) {
        if self.pool.len() < self.config.open_frames + 2 {
            buf.resize(self.config.frame_bytes, 0);
            self.pool.push(buf);
        }
    }

    fn fix_origin(&mut self) {
        let settle = std::mem::take(&mut self.settle);
        // The smallest byte count of the largest group of packets that lie within `max_ahead_bytes` of
        // each other: a stray packet among the first ones can neither place the origin nor hide it.
        let mut counts: Vec<u64> = settle.iter().map(|(bc, _)| *bc).collect();
        counts.sort_unstable();
        let mut best: Option<(usize, u64)> = None;
        for (i, &low) in counts.iter().enumerate() {
            let members = counts[i..]
                .iter()
                .take_while(|&&bc| bc - low <= self.config.max_ahead_bytes)
                .count();
            if best.is_none_or(|(n, _)| members > n) {
                best = Some((members, low));
            }
        }
        let Some((_, mut origin)) = best else {
            return;
        };
        if self.config.origin == StreamOrigin::AfterReset && origin < self.config.frame_bytes as u64
        {
            origin = 0;
        }
        self.origin = Some(origin);
        self.stats.origin_byte_count = Some(origin);
        for (bc, payload) in settle {
            self.accept(bc, &payload);
        }
    }

    /// The stream offset of byte count `bc` under the current mapping (negative before the origin).
    fn position(&self, bc: u64) -> i128 {
        let origin = self.origin.unwrap_or(0);
        i128::from(bc) - i128::from(origin) + i128::from(self.origin_offset)
    }

    /// How far behind the end of the stream a packet may end and still be late rather than implausible.
    fn behind_limit(&self) -> u64 {
        let open = (self.config.open_frames as u64).saturating_mul(self.config.frame_bytes as u64);
        self.config.reorder_window_bytes.saturating_add(open)
    }

    /// Places a plausible packet, or holds an implausible one.
    fn accept(&mut self, byte_count: u64, payload: &[u8]) {
        if payload.is_empty() {
            return;
        }
        let pos = self.position(byte_count);
        let end = pos + payload.len() as i128;
        let highest = i128::from(self.highest_end);
        let ahead = pos > highest + i128::from(self.config.max_ahead_bytes);
        let behind = end + i128::from(self.behind_limit()) < highest;
        if ahead || behind {
            self.hold(byte_count, payload);
            return;
        }
        let new = self.place(byte_count, payload);
        if new > 0 {
            // The stream goes on where it was: whatever was held disagreed with it.
            self.refute_held();
        }
    }

    /// Drops the held packets as implausible.
    fn refute_held(&mut self) {
        for (_, payload) in self.held.drain(..) {
            self.stats.implausible_packets += 1;
            self.stats.implausible_bytes += payload.len() as u64;
        }
    }

    fn hold(&mut self, byte_count: u64, payload: &[u8]) {
        let agrees = {
            let low = self.held.iter().map(|(bc, _)| *bc).min();
            let high = self.held.iter().map(|(bc, p)| bc + p.len() as u64).max();
            match (low, high) {
                (Some(low), Some(high)) => {
                    byte_count.saturating_add(RESYNC_AGREE_BYTES) >= low
                        && byte_count <= high.saturating_add(RESYNC_AGREE_BYTES)
                }
                _ => true,
            }
        };
        if !agrees {
            self.refute_held();
        }
        self.held.push((byte_count, payload.to_vec()));
        if self.held.len() >= self.config.resync_packets {
            self.resync();
        }
    }

    /// Moves the stream to where the held packets agree it is, then places them.
    fn resync(&mut self) {
        let Some(low) = self.held.iter().map(|(bc, _)| *bc).min() else {
            return;
        };
        let f = self.config.frame_bytes as u64;
        let from_byte_count = self.byte_count_at(self.highest_end);
        let pos = self.position(low);
        let event = if pos > i128::from(self.highest_end) {
            // Ahead: the same counter, the bytes in between lost.
            let gap = u64::try_from(pos - i128::from(self.highest_end)).unwrap_or(u64::MAX);
            ResyncEvent {
                frame: u64::try_from(pos).unwrap_or(u64::MAX) / f,
                from_byte_count,
                to_byte_count: low,
                restart: false,
                gap_bytes: gap,
            }
        } else if low < self.config.max_ahead_bytes {
            // Back near zero: the card restarted its counter. Close the frames in progress (their missing
            // parts zero-filled) and start the next frame at the new count.
            let cut_before = self.stats.zero_filled_bytes;
            while !self.open.is_empty() {
                self.close_front();
            }
            let cut = self.stats.zero_filled_bytes - cut_before;
            let origin = if low < f { 0 } else { low };
            self.origin = Some(origin);
            self.origin_offset = self.next_index.saturating_mul(f);
            self.highest_end = self.origin_offset + low.saturating_sub(origin);
            ResyncEvent {
                frame: self.next_index,
                from_byte_count,
                to_byte_count: low,
                restart: true,
                gap_bytes: cut,
            }
        } else {
            // Back into the middle of the stream: old data replayed, not a restart.
            self.refute_held();
            return;
        };
        tracing::debug!(?event, "the stream resynchronised");
        self.stats.resyncs += 1;
        self.stats.resync_gap_bytes = self.stats.resync_gap_bytes.saturating_add(event.gap_bytes);
        if self.stats.resync_events.len() < MAX_RESYNC_EVENTS {
            self.stats.resync_events.push(event);
        }
        let mut held = std::mem::take(&mut self.held);
        held.sort_by_key(|(bc, _)| *bc);
        for (bc, payload) in held {
            self.place(bc, &payload);
        }
    }

    /// The card's byte count at stream offset `offset` under the current mapping.
    fn byte_count_at(&self, offset: u64) -> u64 {
        self.origin.unwrap_or(0).wrapping_add(offset).wrapping_sub(self.origin_offset)
    }

    /// Places a packet at its position under the current mapping; returns the new bytes it brought.
    fn place(&mut self, byte_count: u64, payload: &[u8]) -> u64 {
        if payload.is_empty() {
            return 0;
        }
        let mut outcome = Outcome::default();
        let mut data = payload;
        let pos = self.position(byte_count);
        if pos < 0 {
            let before = usize::try_from(-pos).unwrap_or(usize::MAX).min(data.len());
            outcome.late += before as u64;
            data = &data[before..];
        }
        let f = self.config.frame_bytes as u64;
        let mut s = u64::try_from(pos.max(0)).unwrap_or(u64::MAX);
        let behind = s < self.highest_end;
        let end = s + data.len() as u64;
        while !data.is_empty() {
            let frame_idx = s / f;
            let local = (s % f) as usize;
            let take = (self.config.frame_bytes - local).min(data.len());
            let part = self.place_chunk(frame_idx, local, &data[..take]);
            outcome.new += part.new;
            outcome.duplicate += part.duplicate;
            outcome.late += part.late;
            data = &data[take..];
            s += take as u64;
        }
        self.highest_end = self.highest_end.max(end);
        self.stats.stream_bytes = self.highest_end;
        self.stats.placed_bytes += outcome.new;
        self.stats.duplicate_bytes += outcome.duplicate;
        self.stats.late_bytes += outcome.late;
        if outcome.late > 0 {
            self.stats.late_packets += 1;
        } else if outcome.new == 0 {
            self.stats.duplicate_packets += 1;
        } else if behind {
            self.stats.out_of_order_packets += 1;
        }
        self.close_due();
        outcome.new
    }

    fn place_chunk(&mut self, frame_idx: u64, local: usize, data: &[u8]) -> Outcome {
        let range = local..local + data.len();
        if frame_idx < self.next_index {
            // Its frame is closed: a duplicate if that region had arrived, late if it was zero-filled.
            let len = data.len() as u64;
            let was_received =
                self.recent.iter().find(|(idx, _)| *idx == frame_idx).is_some_and(|(_, gaps)| {
                    !gaps.iter().any(|g| g.start < range.end && range.start < g.end)
                });
            return if was_received {
                Outcome { duplicate: len, ..Outcome::default() }
            } else {
                Outcome { late: len, ..Outcome::default() }
            };
        }
        self.open_through(frame_idx);
        let Some(slot) =
            frame_idx.checked_sub(self.next_index).and_then(|i| usize::try_from(i).ok())
        else {
            return Outcome { late: data.len() as u64, ..Outcome::default() };
        };
        let Some(frame) = self.open.get_mut(slot) else {
            return Outcome { late: data.len() as u64, ..Outcome::default() };
        };
        let new = insert_range(frame, range, data);
        Outcome { new: new as u64, duplicate: (data.len() - new) as u64, late: 0 }
    }

    /// Makes `frame_idx` open, closing the oldest frames to keep the window and skipping a jump larger
    /// than `max_missing_frames`.
    fn open_through(&mut self, frame_idx: u64) {
        let first_unopened = self.next_index + self.open.len() as u64;
        if frame_idx < first_unopened {
            return;
        }
        let window = self.config.open_frames as u64;
        if frame_idx - first_unopened > self.config.max_missing_frames.saturating_add(window) {
            while !self.open.is_empty() {
                self.close_front();
            }
            let skipped = frame_idx - self.next_index;
            self.stats.frames_skipped += skipped;
            self.next_index = frame_idx;
        }
        loop {
            let next = self.next_index + self.open.len() as u64;
            if next > frame_idx {
                break;
            }
            let buf = self.pool.pop().unwrap_or_else(|| vec![0; self.config.frame_bytes]);
            let first_byte_count =
                self.byte_count_at(next.saturating_mul(self.config.frame_bytes as u64));
            self.open.push_back(OpenFrame {
                index: next,
                first_byte_count,
                buf,
                covered: Vec::new(),
                covered_bytes: 0,
            });
            while self.open.len() > self.config.open_frames {
                self.close_front();
            }
        }
    }

    fn close_due(&mut self) {
        let f = self.config.frame_bytes as u64;
        while let Some(front) = self.open.front() {
            let complete = front.covered_bytes == self.config.frame_bytes;
            let end = (front.index + 1) * f;
            let overtaken =
                self.highest_end >= end.saturating_add(self.config.reorder_window_bytes);
            if complete || overtaken {
                self.close_front();
            } else {
                break;
            }
        }
    }

    fn close_front(&mut self) {
        let Some(mut frame) = self.open.pop_front() else {
            return;
        };
        self.next_index = frame.index + 1;
        let gaps = complement(&frame.covered, self.config.frame_bytes);
        for gap in &gaps {
            frame.buf[gap.clone()].fill(0);
        }
        let zero_filled: u64 = gaps.iter().map(|g| (g.end - g.start) as u64).sum();
        self.stats.zero_filled_bytes += zero_filled;
        self.stats.gaps += gaps.len() as u64;
        if gaps.is_empty() {
            self.stats.frames_complete += 1;
        } else {
            self.stats.frames_incomplete += 1;
        }
        self.recent.push_back((frame.index, gaps.clone()));
        while self.recent.len() > self.config.open_frames.max(2) {
            self.recent.pop_front();
        }
        self.ready.push_back(AssembledFrame {
            index: frame.index,
            first_byte_count: frame.first_byte_count,
            bytes: frame.buf,
            zero_filled: gaps,
        });
    }
}

/// Writes the parts of `range` not yet covered and merges it into the coverage; returns new bytes.
fn insert_range(frame: &mut OpenFrame, range: Range<usize>, data: &[u8]) -> usize {
    let covered = &mut frame.covered;
    let i = covered.partition_point(|c| c.end < range.start);
    let j = covered.partition_point(|c| c.start <= range.end);
    let mut new = 0;
    let mut pos = range.start;
    for c in &covered[i..j] {
        if c.start > pos {
            frame.buf[pos..c.start]
                .copy_from_slice(&data[pos - range.start..c.start - range.start]);
            new += c.start - pos;
        }
        pos = pos.max(c.end);
    }
    if pos < range.end {
        frame.buf[pos..range.end].copy_from_slice(&data[pos - range.start..]);
        new += range.end - pos;
    }
    if i == j {
        covered.insert(i, range);
    } else {
        let merged = covered[i].start.min(range.start)..covered[j - 1].end.max(range.end);
        covered.drain(i + 1..j);
        covered[i] = merged;
    }
    frame.covered_bytes += new;
    new
}

fn complement(covered: &[Range<usize>], len: usize) -> Vec<Range<usize>> {
    let mut gaps = Vec::new();
    let mut pos = 0;
    for c in covered {
        if c.start > pos {
            gaps.push(pos..c.start);
        }
        pos = pos.max(c.end);
    }
    if pos < len {
        gaps.push(pos..len);
    }
    gaps
}

#[cfg(test)]
mod tests;
