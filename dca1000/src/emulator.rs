//! `Dca1000Emulator`: the card's FPGA on loopback UDP, with seeded fault injection.
//!
//! It answers every command as the real card does (8-byte replies from its config socket, version 2.8
//! in READ_FPGA_VERSION's status), and after RECORD_START streams the frames of any
//! [`FrameSource`] as data packets: 1456-byte payloads cut from one continuous byte stream across
//! frames (so frame boundaries fall inside packets, as on the card), the last packet of the stream
//! short, then the unsolicited SYSTEM_ERROR (0x0A) with REC_COMPLETED. Data packets come from its data
//! socket ([`EmulatorConfig::data_bind_addr`]); bind it to the card's address, as on the real card. Replies go to the address the
//! command came from; the real card sends them to its configured host port, which is the same port
//! because the client binds it.

mod pattern;

use std::{
    net::{SocketAddr, UdpSocket},
    ops::Range,
    sync::{
        Arc, Condvar, Mutex, PoisonError,
        atomic::{AtomicBool, Ordering},
    },
    thread::JoinHandle,
    time::{Duration, Instant},
};

use radar_hal::{AdcFrame, ErrorKind, FrameSource, IqOrder};

use crate::{
    Error,
    wire::{
        AsyncStatus, CommandCode, CommandPacket, DATA_HEADER_BYTES, DataRepr, EepromConfig,
        FpgaConfig, FpgaVersion, MAX_BYTE_COUNT, MAX_DATA_PAYLOAD_BYTES, PacketConfig,
        ResponseRepr,
    },
};

pub use self::pattern::PatternSource;

/// How fast the emulator sends data packets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Pacing {
    /// As fast as the host can send.
    Unpaced,
    /// This gap between packet starts.
    PacketDelay(Duration),
    /// The delay the host configured with CONFIG_PACKET_DATA (unpaced until it does).
    #[default]
    FromCard,
}

/// A pause in the data stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stall {
    /// Packets sent before the pause.
    pub after_packets: u64,
    /// How long nothing is sent.
    pub duration: Duration,
}

/// Bogus data packets the card itself sends, from its data socket, between real ones: what a confused
/// FPGA or a sender spoofing the card's address would put on the wire.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Injection {
    /// Real packets sent before the burst.
    pub after_packets: u64,
    /// Each bogus packet's byte count, relative to the real stream's next byte count (so negative
    /// values point back into the stream); each carries 1456 bytes of 0xEE.
    pub offsets: Vec<i64>,
}

/// The card restarts its counters mid-stream (a RESET_FPGA or a power glitch while the radar streams):
/// the rest of frame `in_frame` after its first `after_bytes` bytes is lost, and the next frame starts
/// at byte count 0, sequence number 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Restart {
    /// The frame (of the recording) the restart cuts.
    pub in_frame: u64,
    /// Bytes of that frame sent before the restart.
    pub after_bytes: usize,
}

/// Faults to inject, each drawn from one seeded generator so a run can be repeated exactly.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Faults {
    /// Seed of the generator.
    pub seed: u64,
    /// Probability that a packet is not sent.
    pub loss: f64,
    /// Probability that a packet is held back and sent after the next one.
    pub reorder: f64,
    /// Probability that a packet is sent twice.
    pub duplicate: f64,
    /// Byte count of the first packet of every recording (a card that kept counting).
    pub counter_offset_bytes: u64,
    /// One pause in the stream.
    pub stall: Option<Stall>,
    /// Stop answering commands after this many.
    pub deaf_after_commands: Option<u64>,
    /// Bogus data packets sent from the card's own data socket.
    pub injections: Vec<Injection>,
    /// A counter restart mid-stream.
    pub restart: Option<Restart>,
}

/// How the emulator is set up.
///
/// To run it beside a client that keeps TI's ports (host config port 4096 on 127.0.0.1), give it
/// another loopback address with the same port, e.g. `127.0.0.2:4096`: all of 127/8 is loopback on
/// Linux, so both can bind port 4096.
#[derive(Debug, Clone, PartialEq)]
pub struct EmulatorConfig {
    /// Address of its config socket (port 0 for a free one).
    pub config_addr: SocketAddr,
    /// Address its data socket binds (port 0 for a free one).
    pub data_bind_addr: SocketAddr,
    /// Where data packets go: the host's data address.
    pub data_dest: SocketAddr,
    /// I/Q order used to turn frames into wire bytes.
    pub iq_order: IqOrder,
    /// Packet pacing.
    pub pacing: Pacing,
    /// Start frames at this period (none: back to back).
    pub frame_period: Option<Duration>,
    /// Frames per recording at most.
    pub frame_limit: Option<u64>,
    /// Faults to inject.
    pub faults: Faults,
    /// The version it reports.
    pub version: FpgaVersion,
}

impl EmulatorConfig {
    /// On 127.0.0.1 with free ports, sending data to `data_dest`, SDK (Q-first) layout, the delay the
    /// host configures, no faults, version 2.8.
    pub fn loopback(data_dest: SocketAddr) -> Self {
        let any = SocketAddr::from(([127, 0, 0, 1], 0));
        Self {
            config_addr: any,
            data_bind_addr: any,
            data_dest,
            iq_order: IqOrder::QFirst,
            pacing: Pacing::FromCard,
            frame_period: None,
            frame_limit: None,
            faults: Faults::default(),
            version: FpgaVersion { major: 2, minor: 8, playback: false },
        }
    }
}

/// What the emulator did, exactly, so tests can compare.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EmulatorReport {
    /// Command codes received and answered, in order (raw codes, unknown ones included).
    pub commands: Vec<u16>,
    /// Commands ignored because of [`Faults::deaf_after_commands`] or a malformed packet.
    pub ignored_commands: u64,
    /// The last FPGA configuration received.
    pub fpga_config: Option<FpgaConfig>,
    /// The last packet configuration received.
    pub packet_config: Option<PacketConfig>,
    /// EEPROM writes received.
    pub eeprom_writes: Vec<EepromConfig>,
    /// Recordings started.
    pub recordings: u64,
    /// Frames read from the source and streamed.
    pub frames_sent: u64,
    /// Stream bytes generated (dropped ones included).
    pub stream_bytes: u64,
    /// Datagrams sent (duplicates included).
    pub packets_sent: u64,
    /// Byte count of each recording's first packet.
    pub first_byte_counts: Vec<u64>,
    /// Dropped byte ranges, as offsets from the start of the recording's stream.
    pub dropped: Vec<Range<u64>>,
    /// Packets held back and sent after their successor.
    pub reordered_packets: u64,
    /// Packets sent twice.
    pub duplicated_packets: u64,
    /// Stalls performed.
    pub stalls: u64,
    /// Bogus packets injected ([`Faults::injections`]).
    pub injected_packets: u64,
    /// Counter restarts performed ([`Faults::restart`]).
    pub restarts: u64,
    /// REC_COMPLETED status packets sent.
    pub completions_sent: u64,
    /// Whether a recording is streaming now.
    pub streaming: bool,
}

struct Shared {
    config: EmulatorConfig,
    shutdown: AtomicBool,
    record_stop: AtomicBool,
    report: Mutex<EmulatorReport>,
    idle: Condvar,
    source: Mutex<Option<Box<dyn FrameSource>>>,
    /// Next byte count and sequence number (the card's counters persist across recordings).
    counters: Mutex<(u64, u32)>,
    host: Mutex<Option<SocketAddr>>,
    delay: Mutex<Option<Duration>>,
}

impl Shared {
    fn report(&self) -> std::sync::MutexGuard<'_, EmulatorReport> {
        self.report.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// The emulated card. Dropping it stops its threads.
///
/// # Examples
///
/// See the crate documentation.
pub struct Dca1000Emulator {
    config_addr: SocketAddr,
    data_addr: SocketAddr,
    shared: Arc<Shared>,
    control: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for Dca1000Emulator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Dca1000Emulator")
            .field("config_addr", &self.config_addr)
            .finish_non_exhaustive()
    }
}

impl Dca1000Emulator {
    /// Binds the sockets and starts answering; `source` provides the frames to stream.
    ///
    /// # Errors
    ///
    /// [`Error::Bind`] when a socket cannot be bound.
    pub fn spawn(config: EmulatorConfig, source: Box<dyn FrameSource>) -> Result<Self, Error> {
        let bind =
            |addr: SocketAddr| UdpSocket::bind(addr).map_err(|source| Error::Bind { addr, source });
        let control_socket = bind(config.config_addr)?;
        let data_socket = bind(config.data_bind_addr)?;
        let local =
            |s: &UdpSocket, addr| s.local_addr().map_err(|source| Error::Bind { addr, source });
        let config_addr = local(&control_socket, config.config_addr)?;
        let data_addr = local(&data_socket, config.data_bind_addr)?;
        let offset = config.faults.counter_offset_bytes;
        let shared = Arc::new(Shared {
            counters: Mutex::new((offset, seq_for(offset))),
            config,
            shutdown: AtomicBool::new(false),
            record_stop: AtomicBool::new(false),
            report: Mutex::new(EmulatorReport::default()),
            idle: Condvar::new(),
            source: Mutex::new(Some(source)),
            host: Mutex::new(None),
            delay: Mutex::new(None),
        });
        let thread_shared = Arc::clone(&shared);
        let control = std::thread::Builder::new()
            .name("dca1000-emulator".into())
            .spawn(move || control_loop(&thread_shared, &control_socket, data_socket))
            .map_err(|source| Error::Bind { addr: config_addr, source })?;
        Ok(Self { config_addr, data_addr, shared, control: Some(control) })
    }

    /// The address the host sends commands to.
    pub fn config_addr(&self) -> SocketAddr {
        self.config_addr
    }

    /// The address data packets come from.
    pub fn data_addr(&self) -> SocketAddr {
        self.data_addr
    }

    /// A snapshot of what it did so far.
    pub fn report(&self) -> EmulatorReport {
        self.shared.report().clone()
    }

    /// Waits until no recording is streaming (one has finished, or none started) or `timeout` passes;
    /// returns whether it is idle.
    pub fn wait_idle(&self, timeout: Duration) -> bool {
        let guard = self.shared.report();
        let (guard, _) = self
            .shared
            .idle
            .wait_timeout_while(guard, timeout, |r| r.streaming)
            .unwrap_or_else(PoisonError::into_inner);
        !guard.streaming
    }

    /// Stops everything and returns the final report.
    pub fn shutdown(mut self) -> EmulatorReport {
        self.stop();
        self.report()
    }

    fn stop(&mut self) {
        self.shared.record_stop.store(true, Ordering::SeqCst);
        self.shared.shutdown.store(true, Ordering::SeqCst);
        if let Some(handle) = self.control.take() {
            let _ = handle.join();
        }
    }
}

impl Drop for Dca1000Emulator {
    fn drop(&mut self) {
        self.stop();
    }
}

fn seq_for(byte_count: u64) -> u32 {
    (byte_count / MAX_DATA_PAYLOAD_BYTES as u64) as u32 + 1
}

fn control_loop(shared: &Arc<Shared>, socket: &UdpSocket, data_socket: UdpSocket) {
    let data_socket = Arc::new(data_socket);
    let mut streamer: Option<JoinHandle<()>> = None;
    if let Err(e) = socket.set_read_timeout(Some(Duration::from_millis(20))) {
        tracing::warn!("emulator cannot set a read timeout: {e}");
        return;
    }
    let mut buf = [0u8; 1500];
    let mut received = 0u64;
    while !shared.shutdown.load(Ordering::SeqCst) {
        let (n, from) = match socket.recv_from(&mut buf) {
            Ok(got) => got,
            Err(_) => continue,
        };
        received += 1;
        if shared.config.faults.deaf_after_commands.is_some_and(|limit| received > limit) {
            shared.report().ignored_commands += 1;
            continue;
        }
        let Ok(packet) = CommandPacket::new_checked(&buf[..n]) else {
            shared.report().ignored_commands += 1;
            continue;
        };
        *shared.host.lock().unwrap_or_else(PoisonError::into_inner) = Some(from);
        let code = packet.code_raw();
        let status = answer(shared, &packet, &data_socket, socket, &mut streamer);
        shared.report().commands.push(code);
        let reply = ResponseRepr { code, status }.to_bytes();
        if let Err(e) = socket.send_to(&reply, from) {
            tracing::debug!("emulator reply to {from} failed: {e}");
        }
    }
    if let Some(handle) = streamer.take() {
        let _ = handle.join();
    }
}

fn answer(
    shared: &Arc<Shared>,
    packet: &CommandPacket<&[u8]>,
    data_socket: &Arc<UdpSocket>,
    control_socket: &UdpSocket,
    streamer: &mut Option<JoinHandle<()>>,
) -> u16 {
    let Ok(code) = packet.code() else {
        return 1;
    };
    match code {
        CommandCode::ResetFpga => {
            let offset = shared.config.faults.counter_offset_bytes;
            *shared.counters.lock().unwrap_or_else(PoisonError::into_inner) =
                (offset, seq_for(offset));
            0
        }
        CommandCode::ResetRadar | CommandCode::SystemConnect | CommandCode::AsyncStatus => 0,
        CommandCode::ConfigFpga => match FpgaConfig::from_bytes(packet.payload()) {
            Ok(config) => {
                shared.report().fpga_config = Some(config);
                0
            }
            Err(_) => 1,
        },
        CommandCode::ConfigPackets => match PacketConfig::from_bytes(packet.payload()) {
            Ok(config) => {
                shared.report().packet_config = Some(config);
                *shared.delay.lock().unwrap_or_else(PoisonError::into_inner) =
                    Some(Duration::from_nanos(
                        u64::from(config.delay_ticks) * u64::from(PacketConfig::TICK_NS),
                    ));
                0
            }
            Err(_) => 1,
        },
        CommandCode::ConfigEeprom => match EepromConfig::from_bytes(packet.payload()) {
            Ok(config) => {
                shared.report().eeprom_writes.push(config);
                0
            }
            Err(_) => 1,
        },
        CommandCode::ReadFpgaVersion => shared.config.version.to_status(),
        CommandCode::RecordStart => {
            if streamer.as_ref().is_some_and(|h| !h.is_finished()) {
                return 0;
            }
            if let Some(old) = streamer.take() {
                let _ = old.join();
            }
            shared.record_stop.store(false, Ordering::SeqCst);
            shared.report().streaming = true;
            let (thread_shared, data, control) =
                (Arc::clone(shared), Arc::clone(data_socket), control_socket.try_clone());
            let Ok(control) = control else {
                shared.report().streaming = false;
                return 1;
            };
            let spawned = std::thread::Builder::new()
                .name("dca1000-emulator-data".into())
                .spawn(move || stream_recording(&thread_shared, &data, &control));
            match spawned {
                Ok(handle) => {
                    *streamer = Some(handle);
                    0
                }
                Err(_) => {
                    shared.report().streaming = false;
                    1
                }
            }
        }
        CommandCode::RecordStop => {
            shared.record_stop.store(true, Ordering::SeqCst);
            0
        }
        _ => 1,
    }
}

/// SplitMix64: small, seeded, good enough to schedule faults.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn chance(&mut self, p: f64) -> bool {
        p > 0.0 && ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64) < p
    }
}

/// The data path of one recording.
struct Streamer<'a> {
    shared: &'a Shared,
    socket: &'a UdpSocket,
    dest: SocketAddr,
    rng: Rng,
    held: Option<(usize, [u8; DATA_HEADER_BYTES + MAX_DATA_PAYLOAD_BYTES])>,
    byte_count: u64,
    seq: u32,
    /// Offset in the recording's stream of the next packet (it runs on across a counter restart).
    stream_pos: u64,
    packets_generated: u64,
    injections_done: usize,
    stalled: bool,
    delay: Option<Duration>,
    next_send: Instant,
    unpublished_packets: u64,
}

impl Streamer<'_> {
    fn publish(&mut self) {
        self.shared.report().packets_sent += std::mem::take(&mut self.unpublished_packets);
    }

    fn send_raw(&mut self, bytes: &[u8]) {
        if let Some(delay) = self.delay {
            while Instant::now() < self.next_send {
                std::hint::spin_loop();
            }
            let now = Instant::now();
            // Behind schedule by more than one gap (a stall, a busy host): resume from now.
            let floor = now.checked_sub(delay).unwrap_or(now);
            self.next_send = self.next_send.max(floor) + delay;
        }
        // Loopback sends fail only when the receiver's buffer is full (ENOBUFS/EAGAIN); the card
        // would lose such a packet too, and the receiver sees a gap.
        let _ = self.socket.send_to(bytes, self.dest);
        // Counted locally and published once per frame: a lock per packet would cost more than the send.
        self.unpublished_packets += 1;
    }

    /// Sends the injections due before the next real packet.
    fn inject(&mut self) {
        let injections = &self.shared.config.faults.injections;
        while let Some(injection) = injections.get(self.injections_done) {
            if injection.after_packets > self.packets_generated {
                break;
            }
            self.injections_done += 1;
            let payload = [0xEEu8; MAX_DATA_PAYLOAD_BYTES];
            for &offset in &injection.offsets {
                let byte_count = self.byte_count.wrapping_add_signed(offset) & MAX_BYTE_COUNT;
                let mut buf = [0u8; DATA_HEADER_BYTES + MAX_DATA_PAYLOAD_BYTES];
                let repr = DataRepr { seq: self.seq, byte_count };
                if let Ok(len) = repr.emit(&payload, &mut buf) {
                    self.send_raw(&buf[..len]);
                    self.shared.report().injected_packets += 1;
                }
            }
        }
    }

    /// Loses `lost` stream bytes and restarts the counters at 0.
    fn restart(&mut self, lost: u64) {
        if lost > 0 {
            let rel = self.stream_pos;
            self.shared.report().dropped.push(rel..rel + lost);
        }
        self.stream_pos += lost;
        self.byte_count = 0;
        self.seq = 1;
        self.shared.report().restarts += 1;
    }

    fn packet(&mut self, payload: &[u8]) {
        self.inject();
        let faults = &self.shared.config.faults;
        if let Some(stall) = faults.stall
            && !self.stalled
            && self.packets_generated == stall.after_packets
        {
            self.stalled = true;
            std::thread::sleep(stall.duration);
            self.next_send = Instant::now();
            self.shared.report().stalls += 1;
        }
        self.packets_generated += 1;
        let mut buf = [0u8; DATA_HEADER_BYTES + MAX_DATA_PAYLOAD_BYTES];
        let repr = DataRepr { seq: self.seq, byte_count: self.byte_count };
        let Ok(len) = repr.emit(payload, &mut buf) else { return };
        let rel = self.stream_pos;
        self.seq = self.seq.wrapping_add(1);
        self.byte_count += payload.len() as u64;
        self.stream_pos += payload.len() as u64;
        let (loss, reorder, duplicate) = (faults.loss, faults.reorder, faults.duplicate);
        if self.rng.chance(loss) {
            let mut report = self.shared.report();
            match report.dropped.last_mut() {
                Some(last) if last.end == rel => last.end = rel + payload.len() as u64,
                _ => report.dropped.push(rel..rel + payload.len() as u64),
            }
            return;
        }
        if self.held.is_none() && self.rng.chance(reorder) {
            self.held = Some((len, buf));
            self.shared.report().reordered_packets += 1;
            return;
        }
        self.send_raw(&buf[..len]);
        if self.rng.chance(duplicate) {
            self.send_raw(&buf[..len]);
            self.shared.report().duplicated_packets += 1;
        }
        self.flush_held();
    }

    fn flush_held(&mut self) {
        if let Some((len, held)) = self.held.take() {
            self.send_raw(&held[..len]);
        }
    }
}

fn stream_recording(shared: &Arc<Shared>, socket: &UdpSocket, control: &UdpSocket) {
    let source = shared.source.lock().unwrap_or_else(PoisonError::into_inner).take();
    if let Some(mut source) = source {
        stream_frames(shared, socket, source.as_mut());
        *shared.source.lock().unwrap_or_else(PoisonError::into_inner) = Some(source);
    }
    let host = *shared.host.lock().unwrap_or_else(PoisonError::into_inner);
    if let Some(host) = host {
        let status = ResponseRepr {
            code: CommandCode::AsyncStatus.into(),
            status: AsyncStatus::RECORD_COMPLETED.0,
        };
        if control.send_to(&status.to_bytes(), host).is_ok() {
            shared.report().completions_sent += 1;
        }
    }
    shared.report().streaming = false;
    shared.idle.notify_all();
}

fn stream_frames(shared: &Shared, socket: &UdpSocket, source: &mut dyn FrameSource) {
    let config = &shared.config;
    let (byte_count, seq) = *shared.counters.lock().unwrap_or_else(PoisonError::into_inner);
    let delay = match config.pacing {
        Pacing::Unpaced => None,
        Pacing::PacketDelay(d) => Some(d),
        Pacing::FromCard => *shared.delay.lock().unwrap_or_else(PoisonError::into_inner),
    };
    let mut s = Streamer {
        shared,
        socket,
        dest: config.data_dest,
        rng: Rng(config.faults.seed),
        held: None,
        byte_count,
        seq,
        stream_pos: 0,
        packets_generated: 0,
        injections_done: 0,
        stalled: false,
        delay,
        next_send: Instant::now(),
        unpublished_packets: 0,
    };
    {
        let mut report = shared.report();
        report.recordings += 1;
        report.first_byte_counts.push(byte_count);
    }
    let layout = source.layout();
    let mut frame = AdcFrame::new(layout);
    let mut stream: Vec<u8> = Vec::with_capacity(layout.frame_bytes() + MAX_DATA_PAYLOAD_BYTES);
    let started = Instant::now();
    let mut frames = 0u64;
    while !shared.record_stop.load(Ordering::SeqCst)
        && config.frame_limit.is_none_or(|limit| frames < limit)
    {
        if let Some(period) = config.frame_period {
            let due = started + period.saturating_mul(u32::try_from(frames).unwrap_or(u32::MAX));
            while Instant::now() < due && !shared.record_stop.load(Ordering::SeqCst) {
                std::thread::sleep((due - Instant::now()).min(Duration::from_millis(5)));
            }
        }
        match source.read_frame(&mut frame) {
            Ok(_) => {}
            Err(e) if e.kind() == ErrorKind::EndOfStream => break,
            Err(e) => {
                tracing::warn!("emulator source failed: {e}");
                break;
            }
        }
        let start = stream.len();
        stream.resize(start + frame.layout().frame_bytes(), 0);
        if let Err(e) =
            radar_hal::wire::encode(frame.samples(), config.iq_order, &mut stream[start..])
        {
            tracing::warn!("emulator cannot encode a frame: {e}");
            break;
        }
        frames += 1;
        {
            let mut report = shared.report();
            report.frames_sent += 1;
            report.stream_bytes += frame.layout().frame_bytes() as u64;
        }
        let restart = config.faults.restart.filter(|r| r.in_frame + 1 == frames);
        if let Some(restart) = restart {
            // Send what precedes the cut (a short last packet), lose the rest of the frame, restart.
            let frame_bytes = frame.layout().frame_bytes();
            let keep = stream.len() - frame_bytes + restart.after_bytes.min(frame_bytes);
            let lost = (stream.len() - keep) as u64;
            stream.truncate(keep);
            for chunk in stream.chunks(MAX_DATA_PAYLOAD_BYTES) {
                s.packet(chunk);
            }
            s.flush_held();
            stream.clear();
            s.restart(lost);
            s.publish();
            continue;
        }
        let full = stream.len() / MAX_DATA_PAYLOAD_BYTES * MAX_DATA_PAYLOAD_BYTES;
        for chunk in stream[..full].chunks_exact(MAX_DATA_PAYLOAD_BYTES) {
            if shared.record_stop.load(Ordering::SeqCst) {
                break;
            }
            s.packet(chunk);
        }
        s.publish();
        stream.drain(..full);
    }
    if !stream.is_empty() && !shared.record_stop.load(Ordering::SeqCst) {
        let tail = std::mem::take(&mut stream);
        s.packet(&tail);
    }
    s.flush_held();
    s.publish();
    *shared.counters.lock().unwrap_or_else(PoisonError::into_inner) = (s.byte_count, s.seq);
}
