//! The live receive path: a thread that only receives, the [`FrameAssembler`], and a bounded queue to
//! the consumer.
//!
//! The receive thread reads up to 64 datagrams per system call (`recvmmsg`), assembles frames by byte
//! count and hands finished frames to a queue of [`CaptureConfig::queue_frames`] frames. When the
//! consumer falls behind, the oldest queued frame is dropped and counted
//! ([`CaptureStats::frames_dropped_overflow`]); the consumer sees the gap in
//! [`FrameMeta::index`](radar_hal::FrameMeta::index) and in the statistics, rather than being
//! silently starved while the kernel drops packets.
//!
//! Only the card's datagrams are data: the receive thread takes packets from
//! [`CaptureConfig::card_ip`] and the one source port it learns from the card's first data packet
//! (or [`CaptureConfig::card_data_port`]); anything else on the port is counted
//! ([`CaptureStats::foreign_datagrams`]), dropped and reported in a warning naming the sender at most
//! every [`FOREIGN_WARNING_INTERVAL`].

use std::{
    collections::VecDeque,
    io::IoSliceMut,
    net::{IpAddr, SocketAddr, UdpSocket},
    os::fd::AsRawFd as _,
    sync::{
        Arc, Condvar, Mutex, MutexGuard, PoisonError,
        atomic::{AtomicBool, Ordering},
    },
    thread::JoinHandle,
    time::{Duration, Instant, SystemTime, UNIX_EPOCH},
};

use nix::sys::socket::{
    ControlMessageOwned, MsgFlags, MultiHeaders, SockaddrStorage, recvmmsg, setsockopt, sockopt,
};
use radar_hal::{FrameLayout, FrameMeta, IqOrder, RadarConfig};
use serde::{Deserialize, Serialize};
use socket2::{Domain, Protocol, Socket, Type};

use crate::{
    AssembledFrame, AssemblerConfig, AssemblerStats, Error, FrameAssembler,
    format::{RawFrameSource, frame_source_via_raw},
    wire::DataPacket,
};

/// Datagrams per `recvmmsg` call.
const BATCH: usize = 64;
/// Receive buffer per datagram: more than the 1466 bytes of a full data packet.
const DATAGRAM_BYTES: usize = 1536;
/// How often the receive thread looks at its stop flag when no data comes.
const POLL_INTERVAL: Duration = Duration::from_millis(50);
/// The shortest time between two warnings about datagrams from other senders.
pub const FOREIGN_WARNING_INTERVAL: Duration = Duration::from_secs(10);

/// How a capture listens.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CaptureConfig {
    /// The host data address to bind (TI: 192.168.33.30:4098; tests: 127.0.0.1:0).
    pub bind_addr: SocketAddr,
    /// Frame shape.
    pub layout: FrameLayout,
    /// I/Q order for decoding.
    pub iq_order: IqOrder,
    /// Socket receive buffer to ask for, bytes (the kernel caps it at `net.core.rmem_max`).
    pub recv_buffer_bytes: usize,
    /// Frames the queue to the consumer holds before dropping the oldest.
    pub queue_frames: usize,
    /// How long [`read_frame`](radar_hal::FrameSource::read_frame) waits for a frame.
    pub read_timeout: Duration,
    /// Whether the frame in progress when the capture stops is delivered (zero-filled) or dropped.
    pub emit_partial_last_frame: bool,
    /// Assembler settings.
    pub assembler: AssemblerConfig,
    /// The card's address: datagrams from any other are foreign. `None` takes the sender of the first
    /// data packet as the card (and says so in the log).
    pub card_ip: Option<IpAddr>,
    /// The card's data source port; `None` learns it from the card's first data packet.
    pub card_data_port: Option<u16>,
}

impl CaptureConfig {
    /// Frames of `config` on `bind_addr`: a 64 MiB buffer request, 8 queued frames, 2 s read timeout.
    pub fn new(bind_addr: SocketAddr, config: &RadarConfig) -> Self {
        Self::for_layout(bind_addr, config.layout(), config.iq_order)
    }

    /// Frames of `layout` on `bind_addr`.
    pub fn for_layout(bind_addr: SocketAddr, layout: FrameLayout, iq_order: IqOrder) -> Self {
        Self {
            bind_addr,
            layout,
            iq_order,
            recv_buffer_bytes: 64 << 20,
            queue_frames: 8,
            read_timeout: Duration::from_secs(2),
            emit_partial_last_frame: false,
            assembler: AssemblerConfig::new(layout.frame_bytes()),
            card_ip: None,
            card_data_port: None,
        }
    }

    /// The same, taking data only from the card at `card_ip`.
    pub fn from_card(mut self, card_ip: IpAddr) -> Self {
        self.card_ip = Some(card_ip);
        self
    }

    /// The same with the assembler's stream origin set to `origin`.
    pub fn with_origin(mut self, origin: crate::StreamOrigin) -> Self {
        self.assembler.origin = origin;
        self
    }
}

/// Counters of a capture.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct CaptureStats {
    /// The assembler's counters.
    pub assembler: AssemblerStats,
    /// Datagrams received.
    pub datagrams: u64,
    /// Datagrams from the card that were not data packets (too short or too long).
    pub malformed_datagrams: u64,
    /// Datagrams from another address or port than the card's data source; dropped.
    pub foreign_datagrams: u64,
    /// The card's data source address, once known.
    pub card_source: Option<SocketAddr>,
    /// `recvmmsg` calls that returned data.
    pub receive_calls: u64,
    /// Frames handed to the consumer.
    pub frames_delivered: u64,
    /// Frames dropped because the consumer was slower than the radar.
    pub frames_dropped_overflow: u64,
    /// Datagrams the kernel dropped on this socket (`SO_RXQ_OVFL`), as last reported.
    pub kernel_drops: u64,
    /// The receive buffer the kernel granted, bytes.
    pub recv_buffer_bytes: u64,
}

struct Queued {
    frame: AssembledFrame,
    timestamp_s: f64,
    assembled_at: Instant,
}

#[derive(Default)]
struct Queue {
    frames: VecDeque<Queued>,
    free: Vec<Vec<u8>>,
    stats: CaptureStats,
    finished: bool,
    error: Option<String>,
}

struct Shared {
    queue: Mutex<Queue>,
    ready: Condvar,
    stop: AtomicBool,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Queue> {
        self.queue.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// A live DCA1000 capture: implements [`radar_hal::FrameSource`].
///
/// Open it (binding the data port) before RECORD_START. [`stop`](Self::stop) ends it; the frames
/// still queued can then be read until [`Error::EndOfStream`].
pub struct DcaCapture {
    addr: SocketAddr,
    layout: FrameLayout,
    iq_order: IqOrder,
    read_timeout: Duration,
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
    scratch: Vec<u8>,
}

impl std::fmt::Debug for DcaCapture {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DcaCapture")
            .field("addr", &self.addr)
            .field("layout", &self.layout)
            .finish_non_exhaustive()
    }
}

impl DcaCapture {
    /// Binds the data port, sizes its buffer and starts the receive thread.
    ///
    /// # Errors
    ///
    /// [`Error::Bind`] when the address cannot be bound.
    pub fn open(config: CaptureConfig) -> Result<Self, Error> {
        let addr = config.bind_addr;
        let bind_err = |source| Error::Bind { addr, source };
        let socket = Socket::new(Domain::for_address(addr), Type::DGRAM, Some(Protocol::UDP))
            .map_err(bind_err)?;
        if let Err(e) = socket.set_recv_buffer_size(config.recv_buffer_bytes) {
            tracing::warn!("cannot set SO_RCVBUF to {} bytes: {e}", config.recv_buffer_bytes);
        }
        socket.bind(&addr.into()).map_err(bind_err)?;
        socket.set_read_timeout(Some(POLL_INTERVAL)).map_err(bind_err)?;
        let granted = socket.recv_buffer_size().unwrap_or(0);
        let frame_bytes = config.layout.frame_bytes();
        if granted < 2 * frame_bytes {
            tracing::warn!(
                granted,
                wanted = config.recv_buffer_bytes,
                frame_bytes,
                "the kernel granted a {granted}-byte receive buffer, less than two {frame_bytes}-byte frames; \
                 packets will be lost under load. Raise the limit: sudo sysctl -w net.core.rmem_max={}",
                config.recv_buffer_bytes
            );
        }
        let socket: UdpSocket = socket.into();
        if let Err(e) = setsockopt(&socket, sockopt::RxqOvfl, &1) {
            tracing::debug!("SO_RXQ_OVFL unavailable, kernel drops will not be counted: {e}");
        }
        let local = socket.local_addr().map_err(bind_err)?;
        let shared = Arc::new(Shared {
            queue: Mutex::new(Queue::default()),
            ready: Condvar::new(),
            stop: AtomicBool::new(false),
        });
        shared.lock().stats.recv_buffer_bytes = granted as u64;
        let thread_shared = Arc::clone(&shared);
        let rx_config = config.clone();
        let thread = std::thread::Builder::new()
            .name("dca1000-rx".into())
            .spawn(move || receive_loop(&socket, &thread_shared, &rx_config))
            .map_err(bind_err)?;
        Ok(Self {
            addr: local,
            layout: config.layout,
            iq_order: config.iq_order,
            read_timeout: config.read_timeout,
            shared,
            thread: Some(thread),
            scratch: Vec::new(),
        })
    }

    /// The bound data address (its real port when 0 was asked for).
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// The counters so far. Kernel drops are the larger of what `SO_RXQ_OVFL` last reported and the
    /// socket's `drops` column in `/proc/net/udp` (read only while the socket is open).
    pub fn stats(&self) -> CaptureStats {
        let mut stats = self.shared.lock().stats.clone();
        if self.thread.is_some() {
            let table = if self.addr.is_ipv4() { "/proc/net/udp" } else { "/proc/net/udp6" };
            if let Some(drops) = std::fs::read_to_string(table)
                .ok()
                .and_then(|t| proc_udp_drops(&t, self.addr.port()))
            {
                stats.kernel_drops = stats.kernel_drops.max(drops);
            }
        }
        stats
    }

    /// Stops receiving: the receive thread closes its open frames and exits. Frames already queued
    /// stay readable.
    pub fn stop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }

    /// As [`read_raw_frame`](RawFrameSource::read_raw_frame), also returning when the frame was
    /// assembled (its last packet processed), to measure the latency to the consumer.
    ///
    /// # Errors
    ///
    /// As [`read_raw_frame`](RawFrameSource::read_raw_frame).
    pub fn read_raw_frame_at(
        &mut self,
        bytes: &mut Vec<u8>,
    ) -> Result<(FrameMeta, Instant), Error> {
        let deadline = Instant::now() + self.read_timeout;
        let mut queue = self.shared.lock();
        loop {
            if let Some(q) = queue.frames.pop_front() {
                queue.stats.frames_delivered += 1;
                let old = std::mem::replace(bytes, q.frame.bytes);
                if old.capacity() >= self.layout.frame_bytes() {
                    queue.free.push(old);
                }
                let meta = FrameMeta {
                    index: q.frame.index,
                    timestamp_s: q.timestamp_s,
                    zero_filled: q.frame.zero_filled,
                };
                return Ok((meta, q.assembled_at));
            }
            if let Some(message) = &queue.error {
                return Err(Error::Receiver { addr: self.addr, message: message.clone() });
            }
            if queue.finished {
                return Err(Error::EndOfStream);
            }
            let Some(left) = deadline.checked_duration_since(Instant::now()) else {
                return Err(Error::FrameTimeout { addr: self.addr, timeout: self.read_timeout });
            };
            queue = self
                .shared
                .ready
                .wait_timeout(queue, left)
                .unwrap_or_else(PoisonError::into_inner)
                .0;
        }
    }
}

impl Drop for DcaCapture {
    fn drop(&mut self) {
        self.stop();
    }
}

impl RawFrameSource for DcaCapture {
    fn read_raw_frame(&mut self, bytes: &mut Vec<u8>) -> Result<FrameMeta, Error> {
        self.read_raw_frame_at(bytes).map(|(meta, _)| meta)
    }
}

frame_source_via_raw!(DcaCapture);

/// The `drops` column of the `/proc/net/udp` row whose local port is `port`.
fn proc_udp_drops(table: &str, port: u16) -> Option<u64> {
    let want = format!(":{port:04X}");
    table.lines().skip(1).find_map(|line| {
        let fields: Vec<&str> = line.split_whitespace().collect();
        let local = fields.get(1)?;
        if local.ends_with(&want) { fields.last()?.parse().ok() } else { None }
    })
}

fn unix_now_s() -> f64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64())
}

/// Which datagrams are the card's, and what came from elsewhere.
struct SourceFilter {
    card_ip: Option<IpAddr>,
    card_port: Option<u16>,
    last_warning: Option<Instant>,
    foreign_since_warning: u64,
}

impl SourceFilter {
    fn new(config: &CaptureConfig) -> Self {
        Self {
            card_ip: config.card_ip,
            card_port: config.card_data_port,
            last_warning: None,
            foreign_since_warning: 0,
        }
    }

    /// Whether a datagram from `from` that parses as a data packet (`is_data`) is the card's; learns the
    /// card's address and port from its first data packet.
    fn is_card(
        &mut self,
        from: Option<SocketAddr>,
        is_data: bool,
        local: &mut CaptureStats,
    ) -> bool {
        let Some(from) = from else { return false };
        let ip_ok = self.card_ip.is_none_or(|ip| ip == from.ip());
        let port_ok = self.card_port.is_none_or(|port| port == from.port());
        if ip_ok && port_ok && self.card_ip.is_some() && self.card_port.is_some() {
            return true;
        }
        if ip_ok && port_ok && is_data {
            if self.card_ip.is_none() {
                tracing::info!(%from, "taking data packets from {from} (the first sender) as the card's");
            }
            self.card_ip = Some(from.ip());
            self.card_port = Some(from.port());
            local.card_source = Some(from);
            return true;
        }
        local.foreign_datagrams += 1;
        self.foreign_since_warning += 1;
        let now = Instant::now();
        if self.last_warning.is_none_or(|t| now.duration_since(t) >= FOREIGN_WARNING_INTERVAL) {
            self.last_warning = Some(now);
            let card = match (self.card_ip, self.card_port) {
                (Some(ip), Some(port)) => SocketAddr::new(ip, port).to_string(),
                (Some(ip), None) => ip.to_string(),
                _ => "unknown".into(),
            };
            tracing::warn!(
                %from,
                foreign = local.foreign_datagrams,
                "ignoring {} datagram(s) on the data port from {from}, which is not the capture card ({card})",
                std::mem::take(&mut self.foreign_since_warning)
            );
        }
        false
    }
}

fn socket_addr(addr: Option<&SockaddrStorage>) -> Option<SocketAddr> {
    let addr = addr?;
    if let Some(v4) = addr.as_sockaddr_in() {
        return Some(SocketAddr::V4((*v4).into()));
    }
    addr.as_sockaddr_in6().map(|v6| SocketAddr::V6((*v6).into()))
}

fn receive_loop(socket: &UdpSocket, shared: &Shared, config: &CaptureConfig) {
    let mut assembler = FrameAssembler::new(config.assembler.clone());
    let mut bufs: Box<[[u8; DATAGRAM_BYTES]; BATCH]> = Box::new([[0u8; DATAGRAM_BYTES]; BATCH]);
    let mut headers =
        MultiHeaders::<SockaddrStorage>::preallocate(BATCH, Some(nix::cmsg_space!(u32)));
    let fd = socket.as_raw_fd();
    let mut local = CaptureStats { card_source: None, ..CaptureStats::default() };
    let mut filter = SourceFilter::new(config);
    if let (Some(ip), Some(port)) = (config.card_ip, config.card_data_port) {
        local.card_source = Some(SocketAddr::new(ip, port));
    }
    let mut last_overflow_warning: Option<Instant> = None;
    let mut published_datagrams = 0;
    while !shared.stop.load(Ordering::SeqCst) {
        let mut idle = false;
        let mut iovs = bufs.each_mut().map(|b| [IoSliceMut::new(b)]);
        match recvmmsg(fd, &mut headers, iovs.iter_mut(), MsgFlags::MSG_WAITFORONE, None) {
            Ok(messages) => {
                local.receive_calls += 1;
                for message in messages {
                    if let Ok(cmsgs) = message.cmsgs() {
                        for cmsg in cmsgs {
                            if let ControlMessageOwned::RxqOvfl(drops) = cmsg {
                                local.kernel_drops = u64::from(drops);
                            }
                        }
                    }
                    let from = socket_addr(message.address.as_ref());
                    let data = message.iovs().next().unwrap_or(&[]);
                    let data = &data[..message.bytes.min(data.len())];
                    local.datagrams += 1;
                    let packet = DataPacket::new_checked(data);
                    if !filter.is_card(from, packet.is_ok(), &mut local) {
                        continue;
                    }
                    match packet {
                        Ok(packet) => {
                            assembler.push(packet.seq(), packet.byte_count(), packet.payload())
                        }
                        Err(_) => local.malformed_datagrams += 1,
                    }
                }
            }
            Err(nix::errno::Errno::EAGAIN) => idle = true,
            Err(nix::errno::Errno::EINTR) => {}
            Err(e) => {
                let mut queue = shared.lock();
                queue.error = Some(format!("recvmmsg: {e}"));
                queue.finished = true;
                shared.ready.notify_all();
                return;
            }
        }
        // Statistics are published with every frame, every 64 calls when frames are rare, and when
        // the stream goes quiet, so a reader of `stats()` sees every datagram once data stops.
        let quiet_news = idle && local.datagrams != published_datagrams;
        if assembler.ready_frames() > 0 || local.receive_calls.is_multiple_of(64) || quiet_news {
            published_datagrams = local.datagrams;
            publish(
                shared,
                &mut assembler,
                &local,
                config.queue_frames,
                &mut last_overflow_warning,
            );
        }
    }
    assembler.finish(config.emit_partial_last_frame);
    publish(shared, &mut assembler, &local, config.queue_frames, &mut last_overflow_warning);
    let mut queue = shared.lock();
    queue.finished = true;
    shared.ready.notify_all();
}

/// Moves finished frames to the consumer's queue (dropping the oldest when full) and buffers back.
fn publish(
    shared: &Shared,
    assembler: &mut FrameAssembler,
    local: &CaptureStats,
    capacity: usize,
    last_warning: &mut Option<Instant>,
) {
    let mut recycled = Vec::new();
    {
        let mut queue = shared.lock();
        while let Some(frame) = assembler.pop_frame() {
            if frame.zero_filled.iter().map(|r| r.len()).sum::<usize>() > 0 {
                tracing::trace!(index = frame.index, gaps = ?frame.zero_filled, "frame incomplete");
            }
            let now = Instant::now();
            queue.frames.push_back(Queued { frame, timestamp_s: unix_now_s(), assembled_at: now });
            while queue.frames.len() > capacity.max(1) {
                if let Some(old) = queue.frames.pop_front() {
                    queue.stats.frames_dropped_overflow += 1;
                    recycled.push(old.frame.bytes);
                    if last_warning.is_none_or(|t| now.duration_since(t) > Duration::from_secs(10))
                    {
                        *last_warning = Some(now);
                        tracing::warn!(
                            dropped = queue.stats.frames_dropped_overflow,
                            "the consumer is slower than the radar: frame {} dropped from the queue",
                            old.frame.index
                        );
                    }
                }
            }
        }
        recycled.append(&mut queue.free);
        let (delivered, dropped, granted) = (
            queue.stats.frames_delivered,
            queue.stats.frames_dropped_overflow,
            queue.stats.recv_buffer_bytes,
        );
        queue.stats = CaptureStats {
            assembler: assembler.stats().clone(),
            frames_delivered: delivered,
            frames_dropped_overflow: dropped,
            recv_buffer_bytes: granted,
            ..local.clone()
        };
        shared.ready.notify_all();
    }
    for buf in recycled {
        assembler.recycle(buf);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_drops_column_of_its_port() {
        let table = "  sl  local_address rem_address   st tx_queue rx_queue tr tm->when retrnsmt   uid  timeout inode ref pointer drops\n\
            12: 0100007F:1002 00000000:0000 07 00000000:00000000 00:00000000 00000000     0        0 123 2 0000000000000000 17\n\
            13: 0100007F:1F90 00000000:0000 07 00000000:00000000 00:00000000 00000000     0        0 124 2 0000000000000000 0\n";
        assert_eq!(proc_udp_drops(table, 4098), Some(17));
        assert_eq!(proc_udp_drops(table, 8080), Some(0));
        assert_eq!(proc_udp_drops(table, 9), None);
    }

    #[test]
    fn reports_the_granted_receive_buffer() {
        let layout = FrameLayout { loops: 1, slots: 1, rx: 1, samples: 2 };
        let capture = DcaCapture::open(CaptureConfig::for_layout(
            "127.0.0.1:0".parse().unwrap(),
            layout,
            IqOrder::QFirst,
        ))
        .unwrap();
        assert!(capture.stats().recv_buffer_bytes > 0);
        assert_ne!(capture.local_addr().port(), 0);
    }
}
