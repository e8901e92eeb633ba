//! Opening a recorded capture in any supported format as a frame source.

use std::path::{Path, PathBuf};

use dca1000::format::{CaptureDirReader, PcapFrameReader, RawStreamReader, StudioRawReader};
use radar_hal::{AdcFrame, ErrorKind, FrameLayout, FrameMeta, FrameSource, RadarConfig};

use crate::{args::InputFormat, commands::load_cfg, exit::usage};

/// A recorded capture opened for reading.
pub(crate) struct Input {
    pub(crate) config: RadarConfig,
    pub(crate) cfg_text: String,
    pub(crate) source: Box<dyn FrameSource>,
    /// Frames the input holds, when the format tells.
    pub(crate) frames: Option<u64>,
    /// Bytes after the last whole frame (reported, not fatal).
    pub(crate) trailing_bytes: u64,
    pub(crate) kind: InputFormat,
}

/// What `path` holds, by its kind and name.
pub(crate) fn detect(path: &Path) -> InputFormat {
    if path.is_dir() {
        return InputFormat::Dir;
    }
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default().to_ascii_lowercase();
    if name.ends_with(".pcap") || name.ends_with(".pcapng") {
        InputFormat::Pcap
    } else if name.starts_with("adc_data_raw_") {
        InputFormat::StudioRaw
    } else if name.contains("_raw_") && name.ends_with(".bin") {
        InputFormat::TiCli
    } else {
        InputFormat::AdcData
    }
}

/// Opens `path` (format `kind`, or detected) with the configuration from `cfg` or, for a capture
/// directory, its `capture.cfg`. Every failure is a usage error naming the path; so is a raw file
/// (`adc_data.bin`, TI CLI) that is not a whole number of the configuration's frames, unless
/// `allow_partial` (then the leftover bytes are ignored with a warning). A pcap's data packets are taken
/// only from `dca_ip` when it is given (else from the first sender of data packets).
pub(crate) fn open(
    path: &Path,
    cfg: Option<&Path>,
    kind: InputFormat,
    data_port: u16,
    dca_ip: Option<std::net::IpAddr>,
    allow_partial: bool,
) -> anyhow::Result<Input> {
    if !path.exists() {
        return Err(usage(format!("input not found: {}", path.display())));
    }
    let kind = if kind == InputFormat::Auto { detect(path) } else { kind };
    let cfg_path: PathBuf = match (cfg, kind) {
        (Some(c), _) => c.to_path_buf(),
        (None, InputFormat::Dir) => path.join("capture.cfg"),
        (None, _) => {
            return Err(usage(format!(
                "{} needs --cfg FILE: raw data does not say how the radar was configured",
                path.display()
            )));
        }
    };
    let loaded = load_cfg(&cfg_path)?;
    let config = loaded.config;
    let named = |e: dca1000::Error| usage(naming(path, &e));
    let (source, frames, trailing_bytes): (Box<dyn FrameSource>, Option<u64>, u64) = match kind {
        InputFormat::Dir => {
            let r = CaptureDirReader::open(path, &config).map_err(named)?;
            let (n, t) = (r.records().len() as u64, r.trailing_bytes());
            if n == 0 {
                return Err(usage(format!(
                    "{}: frames.csv lists no frame (frames it did not list are read with --input-format adc-data --cfg {})",
                    path.display(),
                    cfg_path.display()
                )));
            }
            (Box::new(r), Some(n), t)
        }
        InputFormat::AdcData | InputFormat::TiCli => {
            if kind == InputFormat::AdcData && !allow_partial {
                let size = std::fs::metadata(path)
                    .map_err(|e| usage(format!("cannot read {}: {e}", path.display())))?
                    .len();
                refuse_partial(path, &config, &cfg_path, size)?;
            }
            let r = if kind == InputFormat::TiCli {
                RawStreamReader::ti_cli(path, &config, true).map_err(named)?
            } else {
                RawStreamReader::open(vec![path.to_path_buf()], &config, false).map_err(named)?
            };
            let (n, t) = (r.frame_count(), r.trailing_bytes());
            if !allow_partial {
                refuse_partial(path, &config, &cfg_path, n * config.frame_bytes() as u64 + t)?;
            }
            (Box::new(r), Some(n), t)
        }
        // Packet formats do not tell their frame count up front: read the first frame now, so an input
        // without one is an error before any output exists.
        InputFormat::StudioRaw => (
            peek(path, &config, Box::new(StudioRawReader::open(path, &config).map_err(named)?))?,
            None,
            0,
        ),
        InputFormat::Pcap => (
            peek(
                path,
                &config,
                Box::new(
                    PcapFrameReader::open(path, &config, data_port)
                        .map_err(named)?
                        .with_card_ip(pcap_card_ip(dca_ip)?),
                ),
            )?,
            None,
            0,
        ),
        InputFormat::Auto => unreachable!("detected above"),
    };
    // The readers warn of a trailing partial frame themselves.
    Ok(Input { config, cfg_text: loaded.cfg.to_string(), source, frames, trailing_bytes, kind })
}

/// `--dca-ip` for a pcap: pcaps hold IPv4 traffic only.
fn pcap_card_ip(dca_ip: Option<std::net::IpAddr>) -> anyhow::Result<Option<std::net::Ipv4Addr>> {
    match dca_ip {
        None => Ok(None),
        Some(std::net::IpAddr::V4(ip)) => Ok(Some(ip)),
        Some(ip) => Err(usage(format!("--dca-ip {ip}: the pcap reader takes IPv4 senders only"))),
    }
}

/// `err` as a message that names `path` once (most reader errors name their file already).
pub(crate) fn naming(path: &Path, err: &dyn std::fmt::Display) -> String {
    let message = err.to_string();
    let name = path.display().to_string();
    if message.contains(&name) { message } else { format!("{name}: {message}") }
}

/// A raw file of `size` bytes that is not a whole number of frames: a usage error saying the frame size
/// the configuration expects (a wrong `--cfg` is the usual cause).
fn refuse_partial(
    path: &Path,
    config: &RadarConfig,
    cfg_path: &Path,
    size: u64,
) -> anyhow::Result<()> {
    let frame_bytes = config.frame_bytes() as u64;
    let trailing = size % frame_bytes.max(1);
    if trailing == 0 {
        return Ok(());
    }
    Err(usage(format!(
        "{}: {size} bytes are not a whole number of frames: {} gives frames of {frame_bytes} bytes, so {} whole frames and {trailing} bytes left over (check --cfg, or pass --allow-partial to use the whole frames)",
        path.display(),
        cfg_path.display(),
        size / frame_bytes.max(1)
    )))
}

fn no_frame(path: &Path, config: &RadarConfig) -> anyhow::Error {
    usage(format!(
        "{}: holds no whole frame of {} bytes (the configuration's frame size)",
        path.display(),
        config.frame_bytes()
    ))
}

/// Reads the first frame of `source`: an input without one is a usage error naming it.
fn peek(
    path: &Path,
    config: &RadarConfig,
    mut source: Box<dyn FrameSource>,
) -> anyhow::Result<Box<dyn FrameSource>> {
    let mut frame = AdcFrame::new(source.layout());
    match source.read_frame(&mut frame) {
        Ok(meta) => Ok(Box::new(Peeked { first: Some((frame, meta)), source })),
        Err(e) if e.kind() == ErrorKind::EndOfStream => Err(no_frame(path, config)),
        Err(e) => Err(usage(naming(path, &e))),
    }
}

/// A source whose first frame was read ahead by [`peek`].
struct Peeked {
    first: Option<(AdcFrame, FrameMeta)>,
    source: Box<dyn FrameSource>,
}

impl FrameSource for Peeked {
    fn layout(&self) -> FrameLayout {
        self.source.layout()
    }

    fn read_frame(&mut self, frame: &mut AdcFrame) -> Result<FrameMeta, radar_hal::Error> {
        match self.first.take() {
            Some((mut first, meta)) => {
                std::mem::swap(frame, &mut first);
                Ok(meta)
            }
            None => self.source.read_frame(frame),
        }
    }
}
