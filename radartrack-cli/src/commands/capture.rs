//! `radartrack capture`: record raw frames losslessly from the DCA1000.

use std::time::{Duration, Instant};

use anyhow::Context as _;
use dca1000::format::{CaptureInfo, CaptureWriter};
use radar_hal::ErrorKind;

use crate::{
    args::CaptureArgs,
    commands::StopFlag,
    hardware::{self, Hardware},
};

/// Consecutive read timeouts (one second each by default) after which a silent card is an error.
pub(crate) const MAX_SILENT_READS: u32 = 10;

/// The statistics section of a capture's `capture.toml`.
#[derive(Debug, serde::Serialize)]
pub(crate) struct CaptureSummary {
    pub(crate) frames_written: u64,
    pub(crate) interrupted: bool,
    pub(crate) card: dca1000::CaptureStats,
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
    let result = hw.start().and_then(|()| record(&mut hw, &mut writer, args, &stop));
    let stopped = hw.stop();
    let frames_written = writer.frames_written();
    let interrupted = stop.is_set();
    let summary = CaptureSummary { frames_written, interrupted, card: hw.capture.stats() };
    let finished = writer.finish(&summary);
    result?;
    stopped?;
    finished.with_context(|| format!("cannot finish {}", args.out.display()))?;
    report(&summary);
    Ok(stop.exit_code())
}

/// Records until the frame count, the duration or a signal; returns the frames written.
pub(crate) fn record(
    hw: &mut Hardware,
    writer: &mut CaptureWriter,
    args: &CaptureArgs,
    stop: &StopFlag,
) -> anyhow::Result<()> {
    let started = Instant::now();
    let deadline = args.duration.map(|s| started + Duration::from_secs_f64(s));
    let mut bytes = Vec::new();
    let mut silent = 0u32;
    while !stop.is_set()
        && args.frames.is_none_or(|n| writer.frames_written() < n)
        && deadline.is_none_or(|d| Instant::now() < d)
    {
        match hw.capture.read_raw_frame_at(&mut bytes).map_err(radar_hal::Error::from) {
            Ok((meta, _)) => {
                silent = 0;
                if !meta.is_complete() {
                    tracing::warn!(
                        "frame {} incomplete: {} bytes zero-filled",
                        meta.index,
                        meta.zero_filled_bytes()
                    );
                }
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
    Ok(())
}

#[expect(
    clippy::print_stderr,
    reason = "the closing statistics are for the person at the terminal"
)]
fn report(s: &CaptureSummary) {
    let a = &s.card.assembler;
    eprintln!(
        "radartrack: {} frames written ({} complete, {} incomplete); {} packets, {} gaps, {} bytes zero-filled, {} late, {} duplicate, {} dropped by a slow consumer",
        s.frames_written,
        a.frames_complete,
        a.frames_incomplete,
        a.packets,
        a.gaps,
        a.zero_filled_bytes,
        a.late_packets,
        a.duplicate_packets,
        s.card.frames_dropped_overflow
    );
}
