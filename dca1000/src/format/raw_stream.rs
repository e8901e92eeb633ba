//! Plain payload streams: mmWave Studio's `adc_data.bin` and the TI DCA1000 CLI's `_Raw_<n>.bin`.

use std::{
    fs::File,
    io::{BufReader, Read as _},
    path::{Path, PathBuf},
};

use radar_hal::{FrameLayout, FrameMeta, IqOrder, RadarConfig};

use super::{RawFrameSource, frame_source_via_raw};
use crate::Error;

/// Frames stored back to back with no headers, as mmWave Studio's `adc_data.bin` (after
/// `Packet_Reorder_Zerofill`) and the TI DCA1000 CLI's `<prefix>_Raw_<n>.bin` files are.
///
/// Both tools zero-fill lost packets silently, so the frames are reported complete: the format cannot
/// say otherwise. The TI CLI splits long recordings into `_Raw_0.bin`, `_Raw_1.bin`, … on 1456-byte
/// boundaries (frames straddle files); [`ti_cli`](Self::ti_cli) reads them as one stream. With the CLI's
/// `reorderEnable: 1` every group of four 16-bit words `(a, b, c, d)` was written as `(a, c, b, d)`;
/// the reader undoes that so every frame comes out in the wire layout.
///
/// Timestamps are `index × frame period` of the configuration.
pub struct RawStreamReader {
    files: Vec<PathBuf>,
    file_idx: usize,
    current: Option<BufReader<File>>,
    layout: FrameLayout,
    iq_order: IqOrder,
    frame_bytes: usize,
    frame_period_s: f64,
    reordered: bool,
    frames_total: u64,
    trailing_bytes: u64,
    index: u64,
    scratch: Vec<u8>,
}

impl std::fmt::Debug for RawStreamReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RawStreamReader").field("files", &self.files).finish_non_exhaustive()
    }
}

impl RawStreamReader {
    /// mmWave Studio's `adc_data.bin`: wire word order unchanged.
    ///
    /// # Errors
    ///
    /// As [`open`](Self::open).
    pub fn studio_adc_data(path: impl AsRef<Path>, config: &RadarConfig) -> Result<Self, Error> {
        Self::open(vec![path.as_ref().to_path_buf()], config, false)
    }

    /// The TI DCA1000 CLI's `<prefix>_Raw_0.bin` and its continuation files `_Raw_1.bin`, … found
    /// beside it; `reordered` when the CLI ran with `reorderEnable: 1`.
    ///
    /// # Errors
    ///
    /// As [`open`](Self::open).
    pub fn ti_cli(
        first: impl AsRef<Path>,
        config: &RadarConfig,
        reordered: bool,
    ) -> Result<Self, Error> {
        let first = first.as_ref().to_path_buf();
        let mut files = vec![first.clone()];
        let name = first.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        if let Some(prefix) = name.strip_suffix("_Raw_0.bin") {
            for n in 1.. {
                let next = first.with_file_name(format!("{prefix}_Raw_{n}.bin"));
                if !next.is_file() {
                    break;
                }
                files.push(next);
            }
        }
        Self::open(files, config, reordered)
    }

    /// `files` read one after the other as one stream.
    ///
    /// # Errors
    ///
    /// [`Error::File`] when a file cannot be read; [`Error::Format`] when they hold less than one frame
    /// (with both sizes). A trailing partial frame is only a warning ([`trailing_bytes`](Self::trailing_bytes)).
    pub fn open(files: Vec<PathBuf>, config: &RadarConfig, reordered: bool) -> Result<Self, Error> {
        let frame_bytes = config.frame_bytes();
        let mut total = 0u64;
        for path in &files {
            let meta = std::fs::metadata(path)
                .map_err(|source| Error::File { path: path.clone(), source })?;
            total += meta.len();
        }
        let first = files.first().cloned().unwrap_or_default();
        if frame_bytes == 0 || total < frame_bytes as u64 {
            return Err(Error::Format {
                path: first,
                message: format!("{total} bytes hold no whole frame of {frame_bytes} bytes"),
            });
        }
        let frames_total = total / frame_bytes as u64;
        let trailing_bytes = total % frame_bytes as u64;
        if trailing_bytes != 0 {
            tracing::warn!(
                "{}: {total} bytes are {frames_total} whole frame(s) of {frame_bytes} bytes and a partial frame of {trailing_bytes} bytes, which is ignored",
                first.display()
            );
        }
        Ok(Self {
            files,
            file_idx: 0,
            current: None,
            layout: config.layout(),
            iq_order: config.iq_order,
            frame_bytes,
            frame_period_s: config.frame_period_s,
            reordered,
            frames_total,
            trailing_bytes,
            index: 0,
            scratch: Vec::new(),
        })
    }

    /// Whole frames in the files.
    pub fn frame_count(&self) -> u64 {
        self.frames_total
    }

    /// Bytes after the last whole frame.
    pub fn trailing_bytes(&self) -> u64 {
        self.trailing_bytes
    }

    fn fill(&mut self, buf: &mut [u8]) -> Result<(), Error> {
        let mut filled = 0;
        while filled < buf.len() {
            if self.current.is_none() {
                let Some(path) = self.files.get(self.file_idx) else {
                    return Err(Error::EndOfStream);
                };
                let file = File::open(path)
                    .map_err(|source| Error::File { path: path.clone(), source })?;
                self.current = Some(BufReader::with_capacity(1 << 20, file));
            }
            let Some(reader) = self.current.as_mut() else { continue };
            match reader.read(&mut buf[filled..]) {
                Ok(0) => {
                    self.current = None;
                    self.file_idx += 1;
                }
                Ok(n) => filled += n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(source) => {
                    let path = self.files.get(self.file_idx).cloned().unwrap_or_default();
                    return Err(Error::File { path, source });
                }
            }
        }
        Ok(())
    }
}

impl RawFrameSource for RawStreamReader {
    fn read_raw_frame(&mut self, bytes: &mut Vec<u8>) -> Result<FrameMeta, Error> {
        if self.index >= self.frames_total {
            return Err(Error::EndOfStream);
        }
        bytes.resize(self.frame_bytes, 0);
        self.fill(bytes)?;
        if self.reordered {
            for group in bytes.chunks_exact_mut(8) {
                // (a, c, b, d) → (a, b, c, d): swap the middle two 16-bit words.
                let (b0, b1) = (group[2], group[3]);
                group[2] = group[4];
                group[3] = group[5];
                group[4] = b0;
                group[5] = b1;
            }
        }
        let meta = FrameMeta {
            index: self.index,
            timestamp_s: self.index as f64 * self.frame_period_s,
            zero_filled: Vec::new(),
        };
        self.index += 1;
        Ok(meta)
    }
}

frame_source_via_raw!(RawStreamReader);
