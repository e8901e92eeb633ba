//! `radartrack capture`: record raw frames losslessly from the DCA1000.

use std::time::{Duration, Instant};

use anyhow::Context as _;
use dca1000::format::{CaptureInfo, CaptureStatus, CaptureWriter, WrittenCounts};
use radar_hal::ErrorKind;

use crate::{
    args::CaptureArgs,
    commands::StopFlag,
    hardware::{self, Hardware},
};

/// Consecutive read timeouts (one second each by default) after which a silent card is an error.
pub(crate) const MAX_SILENT_READS: u32 = 10;

/// Frame intervals looked at before the arrival rate is compared with the configuration's frame period.
const PACE_FRAMES: usize = 16;

/// A median frame interval further than this factor from the configured frame period is a mismatch.
const PACE_TOLERANCE: f64 = 2.0;

/// The statistics section of a capture's `capture.toml`.
#[derive(Debug, serde::Serialize)]
pub(crate) struct CaptureSummary {
    pub(crate) frames_written: u64,
    pub(crate) interrupted: bool,
    /// What `frames.csv` and `gaps.csv` hold.
    pub(crate) written: WrittenCounts,
    /// Median interval between frames as they arrived, s (after [`PACE_FRAMES`] frames).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(crate) frame_interval_median_s: Option<f64>,
    /// Replies the control client ignored (not from the card, or to another command).
    pub(crate) control_ignored: dca1000::IgnoredReplies,
    pub(crate) card: dca1000::CaptureStats,
}

/// `--frames` of `capture`: a count of at least one frame.
pub(crate) fn parse_frame_count(s: &str) -> Result<u64, String> {
    match s.parse::<u64>() {
        Ok(0) => Err("must be ≥ 1 (a capture of no frame records nothing)".into()),
        Ok(n) => Ok(n),
        Err(_) => Err(format!("must be ≥ 1 (a whole number of frames), got {s:?}")),
    }
}

pub(crate) fn run(args: &CaptureArgs) -> anyhow::Result<Option<u8>> {
    if let Some(d) = args.duration
        && !(d.is_finite() && d > 0.0)
    {
        return Err(crate::exit::usage(format!(
            "--duration must be a positive number of seconds, got {d}"
        )));
    }
    let stop = StopFlag::install()?;
    let mut hw = hardware::bring_up(&args.hardware)?;
    crate::commands::prepare_out_dir(&args.out, args.force)?;
    let mut info =
        CaptureInfo::for_config(&hw.config, concat!("radartrack ", env!("CARGO_PKG_VERSION")));
    info.card_firmware = Some(hw.version.to_string());
    info.card_addr = Some(hw.card_addr.to_string());
    info.data_addr = Some(hw.capture.local_addr().to_string());
    let mut writer = CaptureWriter::create(&args.out, &hw.cfg.to_string(), info)?;
    let mut pace = FramePace::new(hw.config.frame_period_s);
    let result = hw.start().and_then(|()| record(&mut hw, &mut writer, args, &stop, &mut pace));
    let stopped = hw.stop();
    let result = result.and(stopped);
    let summary = summarize(&writer, &hw, stop.is_set(), pace.median_interval_s());
    let (status, reason) = judge(&result, &summary, pace.mismatch());
    let finished = writer.finish_as(status, reason.as_deref(), &summary);
    report(&summary, status, reason.as_deref());
    result?;
    finished.with_context(|| format!("cannot finish {}", args.out.display()))?;
    Ok(stop.exit_code())
}

/// The statistics of a recording so far.
pub(crate) fn summarize(
    writer: &CaptureWriter,
    hw: &Hardware,
    interrupted: bool,
    frame_interval_median_s: Option<f64>,
) -> CaptureSummary {
    CaptureSummary {
        frames_written: writer.frames_written(),
        interrupted,
        written: writer.written(),
        frame_interval_median_s,
        control_ignored: hw.card.ignored_replies(),
        card: hw.capture.stats(),
    }
}

/// How a recording ended: failed on an error; incomplete when frames lost bytes, are missing, the stream
/// moved or its pace disagrees with the configuration; complete otherwise. The reason says which.
pub(crate) fn judge<T>(
    result: &anyhow::Result<T>,
    summary: &CaptureSummary,
    pace_mismatch: Option<String>,
) -> (CaptureStatus, Option<String>) {
    if let Err(e) = result {
        return (CaptureStatus::Failed, Some(format!("{e:#}")));
    }
    let (w, a) = (&summary.written, &summary.card.assembler);
    let mut problems = Vec::new();
    if w.incomplete > 0 {
        problems.push(format!(
            "{} of {} frames incomplete ({} bytes zero-filled, {} of them frames that never arrived)",
            w.incomplete, w.frames, w.zero_filled_bytes, w.missing
        ));
    }
    if a.resyncs > 0 {
        problems.push(format!(
            "the card's byte count moved {} time(s) ({} stream bytes lost)",
            a.resyncs, a.resync_gap_bytes
        ));
    }
    if a.frames_skipped > 0 {
        problems.push(format!("{} frames skipped by a jump in the byte count", a.frames_skipped));
    }
    if summary.card.frames_dropped_overflow > 0 {
        problems.push(format!(
            "{} frames dropped because writing fell behind",
            summary.card.frames_dropped_overflow
        ));
    }
    if let Some(mismatch) = pace_mismatch {
        problems.push(mismatch);
    }
    if problems.is_empty() {
        (CaptureStatus::Complete, None)
    } else {
        (CaptureStatus::Incomplete, Some(problems.join("; ")))
    }
}

/// Records until the frame count, the duration or a signal.
///
/// # Errors
///
/// A write error, a receiver error, a card silent for [`MAX_SILENT_READS`] reads, or a stream that went
/// away before the frame count or the duration was reached.
pub(crate) fn record(
    hw: &mut Hardware,
    writer: &mut CaptureWriter,
    args: &CaptureArgs,
    stop: &StopFlag,
    pace: &mut FramePace,
) -> anyhow::Result<()> {
    let started = Instant::now();
    let deadline = args.duration.map(|s| started + Duration::from_secs_f64(s));
    let mut bytes = Vec::new();
    let mut silent = 0u32;
    let mut last_frame = started;
    while !stop.is_set()
        && args.frames.is_none_or(|n| writer.frames_written() < n)
        && deadline.is_none_or(|d| Instant::now() < d)
    {
        match hw.capture.read_raw_frame_at(&mut bytes).map_err(radar_hal::Error::from) {
            Ok((meta, _)) => {
                silent = 0;
                last_frame = Instant::now();
                if !meta.is_complete() {
                    tracing::warn!(
                        "frame {} incomplete: {} bytes zero-filled",
                        meta.index,
                        meta.zero_filled_bytes()
                    );
                }
                pace.frame(meta.index, meta.timestamp_s);
                writer.write_frame(&bytes, &meta).context("cannot write the capture")?;
            }
            Err(e) if e.kind() == ErrorKind::Timeout => {
                silent += 1;
                if silent >= MAX_SILENT_READS {
                    return Err(e).with_context(|| {
                        format!(
                            "no data from the capture card at {} for {silent} reads in a row",
                            hw.card_addr
                        )
                    });
                }
                tracing::warn!(
                    "no data from the capture card at {} ({silent} reads in a row)",
                    hw.card_addr
                );
            }
            Err(e) => return Err(e).context("the capture failed"),
        }
    }
    let quiet_s = last_frame.elapsed().as_secs_f64();
    if !stop.is_set() && silent > 0 && quiet_s > 2.0 * hw.config.frame_period_s {
        anyhow::bail!(
            "the stream went away: no frame from the capture card at {} for the last {quiet_s:.1} s, \
             {} of the frames asked for written",
            hw.card_addr,
            writer.frames_written()
        );
    }
    Ok(())
}

/// Compares the frames' arrival times with the configuration's frame period: a capture whose `--cfg`
/// does not match the radar's cuts the stream into frames of the wrong size, which arrive at the wrong
/// rate (a 107 kB frame cut from a 2.2 MB stream every 1.5 ms instead of every 33 ms).
#[derive(Debug)]
pub(crate) struct FramePace {
    period_s: f64,
    last: Option<(u64, f64)>,
    intervals_s: Vec<f64>,
    median_s: Option<f64>,
}

impl FramePace {
    pub(crate) fn new(period_s: f64) -> Self {
        Self { period_s, last: None, intervals_s: Vec::new(), median_s: None }
    }

    /// A frame arrived (host time `timestamp_s`); warns once when the pace is settled and wrong.
    pub(crate) fn frame(&mut self, index: u64, timestamp_s: f64) {
        if self.median_s.is_some() {
            return;
        }
        if let Some((last_index, last_s)) = self.last
            && index > last_index
        {
            self.intervals_s.push((timestamp_s - last_s) / (index - last_index) as f64);
        }
        self.last = Some((index, timestamp_s));
        if self.intervals_s.len() >= PACE_FRAMES {
            self.intervals_s.sort_by(f64::total_cmp);
            self.median_s = self.intervals_s.get(self.intervals_s.len() / 2).copied();
            if let Some(mismatch) = self.mismatch() {
                tracing::warn!("{mismatch}");
            }
        }
    }

    /// The median frame interval, once known.
    pub(crate) fn median_interval_s(&self) -> Option<f64> {
        self.median_s
    }

    /// What is wrong with the pace, if anything.
    pub(crate) fn mismatch(&self) -> Option<String> {
        let median = self.median_s?;
        let ratio = median / self.period_s;
        if (1.0 / PACE_TOLERANCE..=PACE_TOLERANCE).contains(&ratio) {
            return None;
        }
        Some(format!(
            "frames arrive every {:.1} ms but the configuration's frame period is {:.1} ms: the --cfg \
             does not match what the radar sends, so the frames are cut wrong",
            median * 1e3,
            self.period_s * 1e3
        ))
    }
}

#[expect(
    clippy::print_stderr,
    reason = "the closing statistics are for the person at the terminal"
)]
pub(crate) fn report(s: &CaptureSummary, status: CaptureStatus, reason: Option<&str>) {
    let (w, a) = (&s.written, &s.card.assembler);
    eprintln!(
        "radartrack: {} frames written ({} complete, {} incomplete, {} missing; {} gaps, {} bytes zero-filled), capture {status}{}; \
         the card's stream: {} packets, {} late, {} duplicate, {} implausible, {} foreign datagrams, {} resyncs, {} frames dropped by a slow consumer",
        w.frames,
        w.complete,
        w.incomplete,
        w.missing,
        w.gaps,
        w.zero_filled_bytes,
        reason.map(|r| format!(": {r}")).unwrap_or_default(),
        a.packets,
        a.late_packets,
        a.duplicate_packets,
        a.implausible_packets,
        s.card.foreign_datagrams,
        a.resyncs,
        s.card.frames_dropped_overflow
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_count_must_be_at_least_one() {
        assert_eq!(parse_frame_count("3"), Ok(3));
        assert!(parse_frame_count("0").unwrap_err().contains("≥ 1"));
        assert!(parse_frame_count("-5").unwrap_err().contains("≥ 1"));
    }

    #[test]
    fn a_pace_twenty_times_too_fast_is_a_mismatch_and_a_right_one_is_not() {
        let mut fast = FramePace::new(0.033);
        let mut right = FramePace::new(0.033);
        for i in 0..=PACE_FRAMES as u64 {
            fast.frame(i, i as f64 * 0.0015);
            right.frame(i * 2, i as f64 * 0.066); // every other frame lost: still the right pace
        }
        assert!(fast.mismatch().unwrap().contains("1.5 ms"), "{:?}", fast.mismatch());
        assert_eq!(right.mismatch(), None);
    }
}
