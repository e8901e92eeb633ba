//! The capture directory: `capture.cfg`, `adc_data.bin`, `frames.csv`, `gaps.csv`, `capture.toml`.
//!
//! `adc_data.bin` holds frames back to back in the SDK's wire layout, frame *i* at byte `i × F`.
//! `frames.csv` has one row per frame (`index,timestamp_s,complete,zero_filled_bytes`) and `gaps.csv`
//! one row per zero-filled range (`index,start_byte,end_byte`, offsets inside the frame). The writer
//! appends a frame's rows only after its bytes are written, so a capture killed at any point leaves
//! every frame listed in `frames.csv` readable and `frames.csv` true. `capture.toml` is written at the
//! start (status `recording`) and rewritten with the statistics at the end: status `complete`,
//! `incomplete` (frames lost bytes or are missing) or `failed` (the capture ended on an error), with the
//! reason for anything but `complete`.

use std::{
    collections::HashMap,
    fs::{File, OpenOptions},
    io::{BufRead as _, BufReader, Read as _, Seek as _, SeekFrom, Write as _},
    ops::Range,
    path::{Path, PathBuf},
};

use radar_hal::{FrameLayout, FrameMeta, IqOrder, RadarConfig};
use serde::{Deserialize, Serialize};

use super::{RawFrameSource, frame_source_via_raw};
use crate::Error;

const ADC_DATA: &str = "adc_data.bin";
const FRAMES_CSV: &str = "frames.csv";
const GAPS_CSV: &str = "gaps.csv";
const CAPTURE_TOML: &str = "capture.toml";
const CAPTURE_CFG: &str = "capture.cfg";
const FRAMES_HEADER: &str = "index,timestamp_s,complete,zero_filled_bytes";
const GAPS_HEADER: &str = "index,start_byte,end_byte";
/// The largest run of missing frames the writer fills with zeros (a larger jump is refused).
const MAX_FILLED_FRAMES: u64 = 4096;

/// What `capture.toml` records about the capture, besides the statistics.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CaptureInfo {
    /// The recording tool and its version.
    pub tool_version: String,
    /// The card's FPGA version, when known (e.g. `2.8 [Record]`).
    pub card_firmware: Option<String>,
    /// The host's config address.
    pub host_addr: Option<String>,
    /// The card's config address.
    pub card_addr: Option<String>,
    /// The host's data address.
    pub data_addr: Option<String>,
    /// Wire bytes per frame.
    pub frame_bytes: u64,
    /// Loops per frame.
    pub loops: u64,
    /// Chirp slots per loop.
    pub slots: u64,
    /// RX channels.
    pub rx: u64,
    /// Samples per chirp.
    pub samples: u64,
    /// `q_first` or `i_first`.
    pub iq_order: String,
    /// Unix time the capture started, s.
    pub started_unix_s: f64,
}

impl CaptureInfo {
    /// Info for frames of `config`, with `tool_version`; the card fields are left empty.
    pub fn for_config(config: &RadarConfig, tool_version: impl Into<String>) -> Self {
        let layout = config.layout();
        Self {
            tool_version: tool_version.into(),
            frame_bytes: config.frame_bytes() as u64,
            loops: layout.loops as u64,
            slots: layout.slots as u64,
            rx: layout.rx as u64,
            samples: layout.samples as u64,
            iq_order: match config.iq_order {
                IqOrder::QFirst => "q_first",
                IqOrder::IFirst => "i_first",
            }
            .into(),
            started_unix_s: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0.0, |d| d.as_secs_f64()),
            ..Self::default()
        }
    }
}

/// How a capture ended, as `capture.toml` records it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CaptureStatus {
    /// Every frame asked for, every byte.
    Complete,
    /// It ended as asked, but frames lost bytes, are missing or the stream misbehaved.
    Incomplete,
    /// It ended on an error (the card went away, a write failed).
    Failed,
}

impl CaptureStatus {
    /// The word written to `capture.toml`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Complete => "complete",
            Self::Incomplete => "incomplete",
            Self::Failed => "failed",
        }
    }
}

impl std::fmt::Display for CaptureStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// What a [`CaptureWriter`] wrote: the counts `frames.csv` and `gaps.csv` hold.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct WrittenCounts {
    /// Rows of `frames.csv` (frames in `adc_data.bin`).
    pub frames: u64,
    /// Rows with every byte.
    pub complete: u64,
    /// Rows with zero-filled bytes (including the zero frames standing in for missing ones).
    pub incomplete: u64,
    /// Zero frames written for frames that never arrived (a jump in the frame index).
    pub missing: u64,
    /// Zero-filled bytes, the sum of `frames.csv`'s column.
    pub zero_filled_bytes: u64,
    /// Rows of `gaps.csv`.
    pub gaps: u64,
}

#[derive(Debug, Serialize, Deserialize)]
struct CaptureToml {
    status: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    reason: Option<String>,
    frames: u64,
    info: CaptureInfo,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    statistics: Option<toml::Table>,
}

/// Writes a capture directory as frames arrive.
///
/// # Examples
///
/// ```
/// use dca1000::format::{CaptureDirReader, CaptureInfo, CaptureWriter};
/// use radar_hal::{FrameMeta, RadarConfig};
///
/// let dir = tempfile::tempdir()?;
/// let mut config = RadarConfig::radartrack();
/// config.loops_per_frame = 1;
/// let mut writer = CaptureWriter::create(dir.path(), "% cfg\n", CaptureInfo::for_config(&config, "doc"))?;
/// let frame = vec![7u8; config.frame_bytes()];
/// writer.write_frame(&frame, &FrameMeta { index: 0, timestamp_s: 1.5, zero_filled: vec![] })?;
/// writer.finish(&())?;
/// let reader = CaptureDirReader::open(dir.path(), &config)?;
/// assert_eq!(reader.records().len(), 1);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct CaptureWriter {
    dir: PathBuf,
    info: CaptureInfo,
    adc: File,
    frames_csv: File,
    gaps_csv: File,
    next_index: u64,
    first_index: Option<u64>,
    zeros: Vec<u8>,
    counts: WrittenCounts,
}

impl CaptureWriter {
    /// Creates the directory (if needed) and its files; `cfg_text` is what was sent to the radar.
    ///
    /// # Errors
    ///
    /// [`Error::File`] when a file cannot be created; [`Error::InvalidConfig`] when the directory
    /// already holds a capture (nothing is overwritten) or the frame size is zero.
    pub fn create(dir: impl AsRef<Path>, cfg_text: &str, info: CaptureInfo) -> Result<Self, Error> {
        let dir = dir.as_ref().to_path_buf();
        if info.frame_bytes == 0 {
            return Err(Error::InvalidConfig {
                what: "capture frame size",
                message: "0 bytes per frame".into(),
            });
        }
        std::fs::create_dir_all(&dir)
            .map_err(|source| Error::File { path: dir.clone(), source })?;
        let adc_path = dir.join(ADC_DATA);
        if adc_path.exists() {
            return Err(Error::InvalidConfig {
                what: "capture directory",
                message: format!(
                    "{} already holds a capture; choose an empty directory",
                    dir.display()
                ),
            });
        }
        write_file(&dir.join(CAPTURE_CFG), cfg_text.as_bytes())?;
        let create = |name: &str, header: &str| -> Result<File, Error> {
            let path = dir.join(name);
            let mut file = OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
                .map_err(|source| Error::File { path: path.clone(), source })?;
            if !header.is_empty() {
                writeln!(file, "{header}").map_err(|source| Error::File { path, source })?;
            }
            Ok(file)
        };
        let adc = create(ADC_DATA, "")?;
        let frames_csv = create(FRAMES_CSV, FRAMES_HEADER)?;
        let gaps_csv = create(GAPS_CSV, GAPS_HEADER)?;
        let writer = Self {
            dir,
            info,
            adc,
            frames_csv,
            gaps_csv,
            next_index: 0,
            first_index: None,
            zeros: Vec::new(),
            counts: WrittenCounts::default(),
        };
        writer.write_toml("recording", None, None)?;
        Ok(writer)
    }

    /// The directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Frames written so far (including zero frames standing in for dropped ones).
    pub fn frames_written(&self) -> u64 {
        self.next_index
    }

    /// What was written so far, as `frames.csv` and `gaps.csv` count it.
    pub fn written(&self) -> WrittenCounts {
        self.counts
    }

    /// Appends one frame. Frame indices are rebased so the first frame written is row 0; a gap in the
    /// indices (frames the capture dropped) is filled with zero frames marked incomplete, so row *i*
    /// is always at byte `i × F`.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidConfig`] for a frame of the wrong size or an index that goes backwards or jumps
    /// by more than 4096 frames; [`Error::File`] when writing fails (a full disk).
    pub fn write_frame(&mut self, bytes: &[u8], meta: &FrameMeta) -> Result<(), Error> {
        if bytes.len() as u64 != self.info.frame_bytes {
            return Err(Error::InvalidConfig {
                what: "capture frame",
                message: format!(
                    "{} bytes, the capture's frames are {} bytes",
                    bytes.len(),
                    self.info.frame_bytes
                ),
            });
        }
        let first = *self.first_index.get_or_insert(meta.index);
        let row = meta.index.checked_sub(first).filter(|row| *row >= self.next_index);
        let Some(row) = row.filter(|row| row - self.next_index <= MAX_FILLED_FRAMES) else {
            return Err(Error::InvalidConfig {
                what: "capture frame index",
                message: format!(
                    "frame {} after row {} (first frame {first})",
                    meta.index, self.next_index
                ),
            });
        };
        while self.next_index < row {
            self.zeros.resize(bytes.len(), 0);
            let zeros = std::mem::take(&mut self.zeros);
            let missing = FrameMeta {
                index: self.next_index,
                timestamp_s: meta.timestamp_s,
                zero_filled: std::iter::once(0..zeros.len()).collect(),
            };
            let result = self.append(&zeros, &missing);
            self.zeros = zeros;
            result?;
            self.counts.missing += 1;
        }
        self.append(bytes, meta)
    }

    fn append(&mut self, bytes: &[u8], meta: &FrameMeta) -> Result<(), Error> {
        let row = self.next_index;
        let err = |name: &str| {
            let path = self.dir.join(name);
            move |source| Error::File { path, source }
        };
        self.adc.write_all(bytes).map_err(err(ADC_DATA))?;
        let mut gaps = String::new();
        for r in &meta.zero_filled {
            gaps.push_str(&format!("{row},{},{}\n", r.start, r.end));
        }
        if !gaps.is_empty() {
            self.gaps_csv.write_all(gaps.as_bytes()).map_err(err(GAPS_CSV))?;
        }
        let line = format!(
            "{row},{:.6},{},{}\n",
            meta.timestamp_s,
            u8::from(meta.is_complete()),
            meta.zero_filled_bytes()
        );
        self.frames_csv.write_all(line.as_bytes()).map_err(err(FRAMES_CSV))?;
        self.next_index += 1;
        self.counts.frames += 1;
        if meta.is_complete() {
            self.counts.complete += 1;
        } else {
            self.counts.incomplete += 1;
        }
        self.counts.zero_filled_bytes += meta.zero_filled_bytes() as u64;
        self.counts.gaps += meta.zero_filled.len() as u64;
        Ok(())
    }

    /// Flushes everything to disk and rewrites `capture.toml` with `statistics` (any serde value that
    /// is a table, e.g. [`CaptureStats`](crate::CaptureStats); `()` for none).
    ///
    /// # Errors
    ///
    /// [`Error::File`] when writing fails.
    pub fn finish(self, statistics: &impl Serialize) -> Result<PathBuf, Error> {
        self.finish_as(CaptureStatus::Complete, None, statistics)
    }

    /// As [`finish`](Self::finish), recording `status` and, for anything but complete, its `reason`.
    ///
    /// # Errors
    ///
    /// [`Error::File`] when writing fails.
    pub fn finish_as(
        self,
        status: CaptureStatus,
        reason: Option<&str>,
        statistics: &impl Serialize,
    ) -> Result<PathBuf, Error> {
        let synced = self
            .adc
            .sync_all()
            .map_err(|source| Error::File { path: self.dir.join(ADC_DATA), source });
        let table = toml::Table::try_from(statistics).ok().filter(|t| !t.is_empty());
        // The status is written even when the data could not be synced (a full disk), so the directory
        // never claims less trouble than it had.
        let written = self.write_toml(status.as_str(), reason, table);
        synced?;
        written?;
        Ok(self.dir)
    }

    fn write_toml(
        &self,
        status: &str,
        reason: Option<&str>,
        statistics: Option<toml::Table>,
    ) -> Result<(), Error> {
        let doc = CaptureToml {
            status: status.into(),
            reason: reason.map(str::to_owned),
            frames: self.next_index,
            info: self.info.clone(),
            statistics,
        };
        let text = toml::to_string(&doc).map_err(|e| Error::Format {
            path: self.dir.join(CAPTURE_TOML),
            message: e.to_string(),
        })?;
        // Write then rename, so a reader never sees half a file.
        let tmp = self.dir.join("capture.toml.tmp");
        write_file(&tmp, text.as_bytes())?;
        let path = self.dir.join(CAPTURE_TOML);
        std::fs::rename(&tmp, &path).map_err(|source| Error::File { path, source })
    }
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    std::fs::write(path, bytes).map_err(|source| Error::File { path: path.to_path_buf(), source })
}

/// One row of `frames.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameRecord {
    /// Row (frame) index.
    pub index: u64,
    /// Host timestamp, s.
    pub timestamp_s: f64,
    /// Whether every byte arrived.
    pub complete: bool,
    /// Zero-filled bytes.
    pub zero_filled_bytes: u64,
}

/// Reads a capture directory written by [`CaptureWriter`] (or killed while writing).
#[derive(Debug)]
pub struct CaptureDirReader {
    dir: PathBuf,
    adc: BufReader<File>,
    records: Vec<FrameRecord>,
    gaps: HashMap<u64, Vec<Range<usize>>>,
    layout: FrameLayout,
    iq_order: IqOrder,
    frame_bytes: usize,
    next_row: usize,
    trailing_bytes: u64,
    scratch: Vec<u8>,
}

impl CaptureDirReader {
    /// Opens `dir` with frames of `config`'s layout.
    ///
    /// # Errors
    ///
    /// [`Error::File`] when `adc_data.bin` or `frames.csv` cannot be read; [`Error::Format`] when a CSV
    /// row is malformed, when `capture.toml` records another frame size (both numbers given), or when
    /// `frames.csv` lists more frames than `adc_data.bin` holds.
    pub fn open(dir: impl AsRef<Path>, config: &RadarConfig) -> Result<Self, Error> {
        let dir = dir.as_ref().to_path_buf();
        let frame_bytes = config.frame_bytes();
        check_toml_frame_size(&dir, frame_bytes)?;
        let adc_path = dir.join(ADC_DATA);
        let adc = File::open(&adc_path)
            .map_err(|source| Error::File { path: adc_path.clone(), source })?;
        let size =
            adc.metadata().map_err(|source| Error::File { path: adc_path.clone(), source })?.len();
        let whole = size / frame_bytes.max(1) as u64;
        let trailing_bytes = size % frame_bytes.max(1) as u64;
        let mut records = read_frames_csv(&dir.join(FRAMES_CSV))?;
        if records.len() as u64 > whole {
            return Err(Error::Format {
                path: dir.join(FRAMES_CSV),
                message: format!(
                    "lists {} frames but {ADC_DATA} holds {size} bytes = {whole} frames of {frame_bytes} bytes",
                    records.len()
                ),
            });
        }
        let unlisted = whole - records.len() as u64;
        if unlisted > 0 || trailing_bytes > 0 {
            tracing::warn!(
                dir = %dir.display(),
                "{ADC_DATA} holds {unlisted} whole frames and {trailing_bytes} bytes beyond the {} frames in {FRAMES_CSV} (a capture stopped mid-write); they are ignored",
                records.len()
            );
        }
        records.truncate(whole as usize);
        let gaps = read_gaps_csv(&dir.join(GAPS_CSV), frame_bytes)?;
        Ok(Self {
            dir,
            adc: BufReader::with_capacity(1 << 20, adc),
            records,
            gaps,
            layout: config.layout(),
            iq_order: config.iq_order,
            frame_bytes,
            next_row: 0,
            trailing_bytes: unlisted * frame_bytes as u64 + trailing_bytes,
            scratch: Vec::new(),
        })
    }

    /// The rows of `frames.csv`.
    pub fn records(&self) -> &[FrameRecord] {
        &self.records
    }

    /// Bytes of `adc_data.bin` past the last listed frame.
    pub fn trailing_bytes(&self) -> u64 {
        self.trailing_bytes
    }

    /// Positions the reader at frame row `row`.
    ///
    /// # Errors
    ///
    /// [`Error::File`] when seeking fails.
    pub fn seek_frame(&mut self, row: usize) -> Result<(), Error> {
        let offset = row as u64 * self.frame_bytes as u64;
        self.adc
            .seek(SeekFrom::Start(offset))
            .map_err(|source| Error::File { path: self.dir.join(ADC_DATA), source })?;
        self.next_row = row;
        Ok(())
    }
}

impl RawFrameSource for CaptureDirReader {
    fn read_raw_frame(&mut self, bytes: &mut Vec<u8>) -> Result<FrameMeta, Error> {
        let Some(record) = self.records.get(self.next_row) else {
            return Err(Error::EndOfStream);
        };
        bytes.resize(self.frame_bytes, 0);
        self.adc
            .read_exact(bytes)
            .map_err(|source| Error::File { path: self.dir.join(ADC_DATA), source })?;
        let mut zero_filled = self.gaps.get(&record.index).cloned().unwrap_or_default();
        if zero_filled.is_empty() && !record.complete {
            // gaps.csv missing or cut: the count is all that is known.
            let known =
                usize::try_from(record.zero_filled_bytes).unwrap_or(0).min(self.frame_bytes);
            zero_filled = std::iter::once(0..known).collect();
        }
        self.next_row += 1;
        Ok(FrameMeta { index: record.index, timestamp_s: record.timestamp_s, zero_filled })
    }
}

frame_source_via_raw!(CaptureDirReader);

fn check_toml_frame_size(dir: &Path, frame_bytes: usize) -> Result<(), Error> {
    let path = dir.join(CAPTURE_TOML);
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok(());
    };
    let doc: CaptureToml = toml::from_str(&text)
        .map_err(|e| Error::Format { path: path.clone(), message: e.to_string() })?;
    if doc.status == CaptureStatus::Failed.as_str()
        || doc.status == CaptureStatus::Incomplete.as_str()
    {
        tracing::warn!(
            path = %path.display(),
            "the capture is {}: {}",
            doc.status,
            doc.reason.as_deref().unwrap_or("no reason recorded")
        );
    }
    if doc.info.frame_bytes != frame_bytes as u64 {
        return Err(Error::Format {
            path,
            message: format!(
                "the capture has frames of {} bytes but the configuration gives {frame_bytes} bytes",
                doc.info.frame_bytes
            ),
        });
    }
    Ok(())
}

fn csv_lines(path: &Path, header: &str) -> Result<Vec<(usize, Vec<String>)>, Error> {
    let file =
        File::open(path).map_err(|source| Error::File { path: path.to_path_buf(), source })?;
    let mut out = Vec::new();
    for (i, line) in BufReader::new(file).lines().enumerate() {
        let line = line.map_err(|source| Error::File { path: path.to_path_buf(), source })?;
        if i == 0 {
            if line.trim() != header {
                return Err(Error::Format {
                    path: path.to_path_buf(),
                    message: format!("line 1 is {line:?}, expected {header:?}"),
                });
            }
            continue;
        }
        if line.trim().is_empty() {
            continue;
        }
        out.push((i + 1, line.split(',').map(|s| s.trim().to_owned()).collect()));
    }
    Ok(out)
}

fn parse_field<T: std::str::FromStr>(
    path: &Path,
    line_no: usize,
    fields: &[String],
    i: usize,
    name: &str,
) -> Result<T, Error> {
    fields.get(i).and_then(|f| f.parse().ok()).ok_or_else(|| Error::Format {
        path: path.to_path_buf(),
        message: format!("line {line_no}: field {name} missing or not a number"),
    })
}

fn read_frames_csv(path: &Path) -> Result<Vec<FrameRecord>, Error> {
    let mut records = Vec::new();
    let lines = csv_lines(path, FRAMES_HEADER)?;
    let last = lines.len();
    for (n, (line_no, fields)) in lines.into_iter().enumerate() {
        let parsed = (|| {
            Ok::<_, Error>(FrameRecord {
                index: parse_field(path, line_no, &fields, 0, "index")?,
                timestamp_s: parse_field(path, line_no, &fields, 1, "timestamp_s")?,
                complete: parse_field::<u8>(path, line_no, &fields, 2, "complete")? != 0,
                zero_filled_bytes: parse_field(path, line_no, &fields, 3, "zero_filled_bytes")?,
            })
        })();
        match parsed {
            Ok(r) => records.push(r),
            // A kill can cut the very last line short; anything earlier is corruption.
            Err(_) if n + 1 == last => {
                tracing::warn!(path = %path.display(), "line {line_no} is cut short; ignored");
            }
            Err(e) => return Err(e),
        }
    }
    Ok(records)
}

fn read_gaps_csv(
    path: &Path,
    frame_bytes: usize,
) -> Result<HashMap<u64, Vec<Range<usize>>>, Error> {
    let mut gaps: HashMap<u64, Vec<Range<usize>>> = HashMap::new();
    if !path.exists() {
        return Ok(gaps);
    }
    for (line_no, fields) in csv_lines(path, GAPS_HEADER)? {
        let Ok(index) = parse_field::<u64>(path, line_no, &fields, 0, "index") else { continue };
        let Ok(start) = parse_field::<usize>(path, line_no, &fields, 1, "start_byte") else {
            continue;
        };
        let Ok(end) = parse_field::<usize>(path, line_no, &fields, 2, "end_byte") else { continue };
        if end > frame_bytes {
            tracing::warn!(path = %path.display(), "line {line_no}: range {start}..{end} lies outside the {frame_bytes}-byte frame; ignored");
            continue;
        }
        if start < end {
            gaps.entry(index).or_default().push(start..end);
        }
    }
    Ok(gaps)
}
