//! pcap and pcapng files: UDP datagrams out of Ethernet/IPv4 captures as tcpdump records them.

use std::{
    fs::File,
    io::{BufReader, Read as _, Seek as _},
    net::{Ipv4Addr, SocketAddrV4},
    path::{Path, PathBuf},
    time::Duration,
};

use pcap_file::{
    DataLink,
    pcap::PcapReader,
    pcapng::{Block, PcapNgReader},
};

use crate::Error;

/// One UDP datagram found in a capture.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UdpDatagram {
    /// Capture timestamp since the Unix epoch.
    pub timestamp: Duration,
    /// Source address and port.
    pub src: SocketAddrV4,
    /// Destination address and port.
    pub dst: SocketAddrV4,
    /// The UDP payload.
    pub payload: Vec<u8>,
}

enum Inner {
    Pcap(PcapReader<BufReader<File>>),
    PcapNg { reader: PcapNgReader<BufReader<File>>, links: Vec<DataLink> },
}

/// Reads the IPv4 UDP datagrams of a pcap or pcapng file, skipping everything else (ARP, TCP,
/// fragments, other link types).
pub struct PcapUdpReader {
    path: PathBuf,
    inner: Inner,
}

impl std::fmt::Debug for PcapUdpReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PcapUdpReader").field("path", &self.path).finish_non_exhaustive()
    }
}

const PCAPNG_MAGIC: [u8; 4] = [0x0A, 0x0D, 0x0D, 0x0A];

impl PcapUdpReader {
    /// Opens `path`, telling pcap from pcapng by its magic number.
    ///
    /// # Errors
    ///
    /// [`Error::File`] when it cannot be read, [`Error::Format`] when it is neither format.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, Error> {
        let path = path.as_ref().to_path_buf();
        let file_err = |source| Error::File { path: path.clone(), source };
        let mut file = File::open(&path).map_err(file_err)?;
        let mut magic = [0u8; 4];
        let n = file.read(&mut magic).map_err(file_err)?;
        file.rewind().map_err(file_err)?;
        let reader = BufReader::new(file);
        let format_err = |e: pcap_file::PcapError| Error::Format {
            path: path.clone(),
            message: format!("not a pcap or pcapng capture ({e})"),
        };
        let inner = if n == 4 && magic == PCAPNG_MAGIC {
            Inner::PcapNg {
                reader: PcapNgReader::new(reader).map_err(format_err)?,
                links: Vec::new(),
            }
        } else {
            Inner::Pcap(PcapReader::new(reader).map_err(format_err)?)
        };
        Ok(Self { path, inner })
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The next UDP datagram, `None` at the end of the file.
    ///
    /// # Errors
    ///
    /// [`Error::Format`] for a corrupt record.
    pub fn next_datagram(&mut self) -> Result<Option<UdpDatagram>, Error> {
        loop {
            let (link, timestamp, data) = match &mut self.inner {
                Inner::Pcap(reader) => {
                    let link = reader.header().datalink;
                    match reader.next_packet() {
                        None => return Ok(None),
                        Some(Err(e)) => return Err(corrupt(&self.path, &e)),
                        Some(Ok(p)) => (link, p.timestamp, p.data.into_owned()),
                    }
                }
                Inner::PcapNg { reader, links } => match reader.next_block() {
                    None => return Ok(None),
                    Some(Err(e)) => return Err(corrupt(&self.path, &e)),
                    Some(Ok(Block::InterfaceDescription(idb))) => {
                        links.push(idb.linktype);
                        continue;
                    }
                    Some(Ok(Block::EnhancedPacket(epb))) => {
                        let Some(link) =
                            usize::try_from(epb.interface_id).ok().and_then(|i| links.get(i))
                        else {
                            continue;
                        };
                        (*link, epb.timestamp, epb.data.into_owned())
                    }
                    Some(Ok(Block::SimplePacket(spb))) => {
                        let Some(link) = links.first() else { continue };
                        (*link, Duration::ZERO, spb.data.into_owned())
                    }
                    Some(Ok(_)) => continue,
                },
            };
            if let Some(datagram) = parse_frame(link, &data, timestamp) {
                return Ok(Some(datagram));
            }
        }
    }
}

fn corrupt(path: &Path, e: &pcap_file::PcapError) -> Error {
    Error::Format { path: path.to_path_buf(), message: format!("corrupt capture record: {e}") }
}

/// Parses one link-layer frame down to its UDP payload; `None` for anything that is not IPv4 UDP.
pub(crate) fn parse_frame(link: DataLink, data: &[u8], timestamp: Duration) -> Option<UdpDatagram> {
    let ip = match link {
        DataLink::ETHERNET => {
            let mut ethertype = u16::from_be_bytes([*data.get(12)?, *data.get(13)?]);
            let mut offset = 14;
            while ethertype == 0x8100 || ethertype == 0x88A8 {
                ethertype = u16::from_be_bytes([*data.get(offset + 2)?, *data.get(offset + 3)?]);
                offset += 4;
            }
            if ethertype != 0x0800 {
                return None;
            }
            data.get(offset..)?
        }
        DataLink::LINUX_SLL => {
            if u16::from_be_bytes([*data.get(14)?, *data.get(15)?]) != 0x0800 {
                return None;
            }
            data.get(16..)?
        }
        DataLink::NULL | DataLink::LOOP => {
            let family = data.get(..4)?;
            if family != [2, 0, 0, 0] && family != [0, 0, 0, 2] {
                return None;
            }
            data.get(4..)?
        }
        DataLink::RAW | DataLink::IPV4 => data,
        _ => return None,
    };
    parse_ipv4_udp(ip, timestamp)
}

fn parse_ipv4_udp(ip: &[u8], timestamp: Duration) -> Option<UdpDatagram> {
    let first = *ip.first()?;
    if first >> 4 != 4 {
        return None;
    }
    let ihl = usize::from(first & 0x0F) * 4;
    let total = usize::from(u16::from_be_bytes([*ip.get(2)?, *ip.get(3)?]));
    let flags_frag = u16::from_be_bytes([*ip.get(6)?, *ip.get(7)?]);
    // A fragment (more-fragments set or a non-zero offset) cannot be parsed alone.
    if flags_frag & 0x3FFF != 0 || *ip.get(9)? != 17 || ihl < 20 || total < ihl {
        return None;
    }
    let src_ip = Ipv4Addr::new(ip[12], ip[13], ip[14], ip[15]);
    let dst_ip = Ipv4Addr::new(*ip.get(16)?, *ip.get(17)?, *ip.get(18)?, *ip.get(19)?);
    // Ethernet pads short frames to 60 bytes: trust the IP and UDP lengths, not the frame length.
    let udp = ip.get(ihl..total.min(ip.len()))?;
    let src_port = u16::from_be_bytes([*udp.first()?, *udp.get(1)?]);
    let dst_port = u16::from_be_bytes([*udp.get(2)?, *udp.get(3)?]);
    let udp_len = usize::from(u16::from_be_bytes([*udp.get(4)?, *udp.get(5)?]));
    let payload = udp.get(8..udp_len.min(udp.len()).max(8))?;
    Some(UdpDatagram {
        timestamp,
        src: SocketAddrV4::new(src_ip, src_port),
        dst: SocketAddrV4::new(dst_ip, dst_port),
        payload: payload.to_vec(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ignores_non_ip_and_truncated_frames() {
        assert_eq!(parse_frame(DataLink::ETHERNET, &[0; 10], Duration::ZERO), None);
        let mut arp = [0u8; 60];
        arp[12] = 0x08;
        arp[13] = 0x06;
        assert_eq!(parse_frame(DataLink::ETHERNET, &arp, Duration::ZERO), None);
        let mut ip = [0u8; 30];
        ip[12] = 0x08;
        ip[14] = 0x45; // IPv4 header cut short
        assert_eq!(parse_frame(DataLink::ETHERNET, &ip, Duration::ZERO), None);
    }

    #[test]
    fn rejects_a_file_that_is_not_a_capture() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.pcap");
        std::fs::write(&path, b"hello, not a pcap").unwrap();
        let err = PcapUdpReader::open(&path).unwrap_err();
        assert!(
            err.to_string().contains("x.pcap") && err.to_string().contains("not a pcap"),
            "{err}"
        );
    }
}
