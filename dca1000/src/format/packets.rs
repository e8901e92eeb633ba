//! Readers that replay recorded DCA1000 packets through the [`FrameAssembler`]: pcap/pcapng captures
//! and mmWave Studio's `adc_data_Raw_0.bin`.

use std::{
    fs::File,
    io::{BufReader, Read},
    net::{Ipv4Addr, SocketAddrV4},
    path::{Path, PathBuf},
};

use radar_hal::{FrameLayout, FrameMeta, IqOrder, RadarConfig};

use super::{PcapUdpReader, RawFrameSource, frame_source_via_raw};
use crate::{
    AssemblerConfig, AssemblerStats, Error, FrameAssembler,
    wire::{DATA_HEADER_BYTES, DataPacket, MAX_DATA_PAYLOAD_BYTES},
};

struct Packet {
    seq: u32,
    byte_count: u64,
    payload: Vec<u8>,
    timestamp_s: f64,
}

trait PacketFeed {
    fn next_packet(&mut self) -> Result<Option<Packet>, Error>;
}

/// The assembler plus a packet feed; what both readers share.
struct Replay<F> {
    path: PathBuf,
    feed: F,
    assembler: FrameAssembler,
    finished: bool,
    last_timestamp_s: f64,
    first_timestamp_s: Option<f64>,
}

impl<F: PacketFeed> Replay<F> {
    fn new(path: PathBuf, feed: F, frame_bytes: usize) -> Self {
        Self {
            path,
            feed,
            assembler: FrameAssembler::new(AssemblerConfig::new(frame_bytes)),
            finished: false,
            last_timestamp_s: 0.0,
            first_timestamp_s: None,
        }
    }

    fn next_frame(&mut self, bytes: &mut Vec<u8>) -> Result<FrameMeta, Error> {
        loop {
            if let Some(frame) = self.assembler.pop_frame() {
                let first = *self.first_timestamp_s.get_or_insert(self.last_timestamp_s);
                let old = std::mem::replace(bytes, frame.bytes);
                self.assembler.recycle(old);
                return Ok(FrameMeta {
                    index: frame.index,
                    timestamp_s: self.last_timestamp_s - first,
                    zero_filled: frame.zero_filled,
                });
            }
            if self.finished {
                return Err(Error::EndOfStream);
            }
            match self.feed.next_packet()? {
                Some(p) => {
                    self.last_timestamp_s = p.timestamp_s;
                    self.assembler.push(p.seq, p.byte_count, &p.payload);
                }
                None => {
                    self.assembler.finish(false);
                    self.finished = true;
                    let stats = self.assembler.stats();
                    if stats.trailing_partial_frames > 0 {
                        tracing::warn!(
                            path = %self.path.display(),
                            bytes = stats.trailing_partial_bytes,
                            frame_bytes = self.assembler.config().frame_bytes,
                            "the capture ends inside a frame: a trailing partial frame of {} of {} bytes was dropped",
                            stats.trailing_partial_bytes,
                            self.assembler.config().frame_bytes
                        );
                    }
                }
            }
        }
    }
}

struct PcapFeed {
    reader: PcapUdpReader,
    data_port: u16,
    ignored: u64,
    /// The card's address, when the caller knows it.
    card_ip: Option<Ipv4Addr>,
    /// The card's data source, learnt from its first data packet.
    source: Option<SocketAddrV4>,
    foreign: u64,
    first_foreign: Option<SocketAddrV4>,
}

impl PacketFeed for PcapFeed {
    fn next_packet(&mut self) -> Result<Option<Packet>, Error> {
        while let Some(d) = self.reader.next_datagram()? {
            if d.dst.port() != self.data_port {
                continue;
            }
            let packet = DataPacket::new_checked(&d.payload[..]);
            let from_card = match self.source {
                Some(source) => source == d.src,
                None if packet.is_ok() && self.card_ip.is_none_or(|ip| ip == *d.src.ip()) => {
                    self.source = Some(d.src);
                    true
                }
                None => false,
            };
            if !from_card {
                self.foreign += 1;
                if self.first_foreign.is_none() {
                    self.first_foreign = Some(d.src);
                    let card = self.source.map_or_else(
                        || self.card_ip.map_or_else(|| "unknown".into(), |ip| ip.to_string()),
                        |s| s.to_string(),
                    );
                    tracing::warn!(
                        path = %self.reader.path().display(),
                        "ignoring datagrams to port {} from {}, which is not the capture card ({card}); \
                         --dca-ip selects the card",
                        self.data_port,
                        d.src
                    );
                }
                continue;
            }
            let Ok(packet) = packet else {
                self.ignored += 1;
                continue;
            };
            return Ok(Some(Packet {
                seq: packet.seq(),
                byte_count: packet.byte_count(),
                payload: packet.payload().to_vec(),
                timestamp_s: d.timestamp.as_secs_f64(),
            }));
        }
        Ok(None)
    }
}

/// Frames out of a pcap or pcapng capture of DCA1000 traffic: the UDP datagrams sent to the data port,
/// assembled by byte count (gaps zero-filled and reported).
///
/// Timestamps are the capture time of the packet that completed each frame, relative to the first
/// frame.
///
/// Only one sender's datagrams are data: the card at [`with_card_ip`](Self::with_card_ip), or else the
/// sender of the first data packet; datagrams to the data port from any other address or port are
/// counted ([`foreign_datagrams`](Self::foreign_datagrams)) and skipped.
pub struct PcapFrameReader {
    replay: Replay<PcapFeed>,
    layout: FrameLayout,
    iq_order: IqOrder,
    scratch: Vec<u8>,
}

impl std::fmt::Debug for PcapFrameReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PcapFrameReader").field("path", &self.replay.path).finish_non_exhaustive()
    }
}

impl PcapFrameReader {
    /// Opens `path`, taking frames of `config`'s layout from datagrams sent to UDP `data_port`
    /// (4098 by default on the card).
    ///
    /// # Errors
    ///
    /// As [`PcapUdpReader::open`].
    pub fn open(
        path: impl AsRef<Path>,
        config: &RadarConfig,
        data_port: u16,
    ) -> Result<Self, Error> {
        let reader = PcapUdpReader::open(path.as_ref())?;
        let feed = PcapFeed {
            reader,
            data_port,
            ignored: 0,
            card_ip: None,
            source: None,
            foreign: 0,
            first_foreign: None,
        };
        Ok(Self {
            replay: Replay::new(path.as_ref().to_path_buf(), feed, config.frame_bytes()),
            layout: config.layout(),
            iq_order: config.iq_order,
            scratch: Vec::new(),
        })
    }

    /// The assembler's counters so far.
    pub fn stats(&self) -> &AssemblerStats {
        self.replay.assembler.stats()
    }

    /// Takes data only from the card at `card_ip` (any sender's first data packet when `None`).
    pub fn with_card_ip(mut self, card_ip: Option<Ipv4Addr>) -> Self {
        self.replay.feed.card_ip = card_ip;
        self
    }

    /// Datagrams from the card to the data port too short or too long to be data packets.
    pub fn ignored_datagrams(&self) -> u64 {
        self.replay.feed.ignored
    }

    /// Datagrams to the data port from other senders than the card, skipped.
    pub fn foreign_datagrams(&self) -> u64 {
        self.replay.feed.foreign
    }

    /// The card's data source address, once its first packet was read.
    pub fn card_source(&self) -> Option<SocketAddrV4> {
        self.replay.feed.source
    }
}

impl RawFrameSource for PcapFrameReader {
    fn read_raw_frame(&mut self, bytes: &mut Vec<u8>) -> Result<FrameMeta, Error> {
        self.replay.next_frame(bytes)
    }
}

frame_source_via_raw!(PcapFrameReader);

/// Bytes of the per-packet header in `adc_data_Raw_0.bin`: u32 seq, u32 length, u48 byte count.
const STUDIO_RECORD_HEADER_BYTES: usize = 14;

struct StudioFeed {
    path: PathBuf,
    reader: BufReader<File>,
    offset: u64,
}

impl PacketFeed for StudioFeed {
    fn next_packet(&mut self) -> Result<Option<Packet>, Error> {
        let mut header = [0u8; STUDIO_RECORD_HEADER_BYTES];
        let got = read_full(&mut self.reader, &mut header)
            .map_err(|source| Error::File { path: self.path.clone(), source })?;
        if got == 0 {
            return Ok(None);
        }
        if got < header.len() {
            tracing::warn!(path = %self.path.display(), "the file ends inside a packet header at byte {}; {got} bytes ignored", self.offset);
            return Ok(None);
        }
        let seq = u32::from_le_bytes([header[0], header[1], header[2], header[3]]);
        let len = u32::from_le_bytes([header[4], header[5], header[6], header[7]]) as usize;
        let byte_count = u64::from_le_bytes([
            header[8], header[9], header[10], header[11], header[12], header[13], 0, 0,
        ]);
        if len > MAX_DATA_PAYLOAD_BYTES {
            return Err(Error::Format {
                path: self.path.clone(),
                message: format!(
                    "packet at byte {} claims {len} payload bytes, more than the DCA1000's {MAX_DATA_PAYLOAD_BYTES}: not an adc_data_Raw file",
                    self.offset
                ),
            });
        }
        let mut payload = vec![0u8; len];
        let got = read_full(&mut self.reader, &mut payload)
            .map_err(|source| Error::File { path: self.path.clone(), source })?;
        if got < len {
            tracing::warn!(path = %self.path.display(), "the file ends inside a packet at byte {}: {got} of {len} payload bytes", self.offset);
            payload.truncate(got);
        }
        self.offset += (STUDIO_RECORD_HEADER_BYTES + got) as u64;
        Ok(Some(Packet { seq, byte_count, payload, timestamp_s: 0.0 }))
    }
}

fn read_full(reader: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut filled = 0;
    while filled < buf.len() {
        match reader.read(&mut buf[filled..]) {
            Ok(0) => break,
            Ok(n) => filled += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(filled)
}

/// Frames out of mmWave Studio's `adc_data_Raw_0.bin` (recorded with sequence numbers on): every
/// packet stored as u32 sequence number, u32 payload length, u48 byte count, payload (reference note
/// §B.3). Assembled by byte count, so gaps are found and reported.
///
/// Timestamps are `index × frame period` of the configuration: the file stores no time.
pub struct StudioRawReader {
    replay: Replay<StudioFeed>,
    layout: FrameLayout,
    iq_order: IqOrder,
    frame_period_s: f64,
    scratch: Vec<u8>,
}

impl std::fmt::Debug for StudioRawReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StudioRawReader").field("path", &self.replay.path).finish_non_exhaustive()
    }
}

impl StudioRawReader {
    /// Opens `path` with frames of `config`'s layout and I/Q order (mmWave Studio's default is
    /// [`IqOrder::IFirst`]; the caller says which).
    ///
    /// # Errors
    ///
    /// [`Error::File`] when the file cannot be opened.
    pub fn open(path: impl AsRef<Path>, config: &RadarConfig) -> Result<Self, Error> {
        let path = path.as_ref().to_path_buf();
        let file =
            File::open(&path).map_err(|source| Error::File { path: path.clone(), source })?;
        let feed = StudioFeed { path: path.clone(), reader: BufReader::new(file), offset: 0 };
        Ok(Self {
            replay: Replay::new(path, feed, config.frame_bytes()),
            layout: config.layout(),
            iq_order: config.iq_order,
            frame_period_s: config.frame_period_s,
            scratch: Vec::new(),
        })
    }

    /// The assembler's counters so far.
    pub fn stats(&self) -> &AssemblerStats {
        self.replay.assembler.stats()
    }
}

impl RawFrameSource for StudioRawReader {
    fn read_raw_frame(&mut self, bytes: &mut Vec<u8>) -> Result<FrameMeta, Error> {
        let mut meta = self.replay.next_frame(bytes)?;
        meta.timestamp_s = meta.index as f64 * self.frame_period_s;
        Ok(meta)
    }
}

frame_source_via_raw!(StudioRawReader);

/// Writes one `adc_data_Raw_0.bin` record (for tests).
#[cfg(test)]
pub(crate) fn write_studio_raw(
    out: &mut impl std::io::Write,
    seq: u32,
    byte_count: u64,
    payload: &[u8],
) -> std::io::Result<()> {
    let mut header = [0u8; STUDIO_RECORD_HEADER_BYTES];
    header[0..4].copy_from_slice(&seq.to_le_bytes());
    header[4..8].copy_from_slice(&(payload.len() as u32).to_le_bytes());
    header[8..14].copy_from_slice(&byte_count.to_le_bytes()[..6]);
    out.write_all(&header)?;
    out.write_all(payload)
}

const _: () = assert!(STUDIO_RECORD_HEADER_BYTES == DATA_HEADER_BYTES + 4);
