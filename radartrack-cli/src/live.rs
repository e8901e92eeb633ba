//! The live loop shared by `demo` and `run`: frames in, estimates out to a file and the dashboard.

use std::time::Instant;

use anyhow::Context as _;
use dca1000::DcaCapture;
use radar_hal::{AdcFrame, ErrorKind, RadarConfig};
use radartrack_core::Pipeline;

use crate::commands::StopFlag;

use crate::{
    dashboard::Dashboard,
    output::{Plan, Sink},
    readout::Readout,
};

mod feed;

use self::feed::DashboardFeed;
pub(crate) use self::feed::DashboardFrame;

/// The `q` quantile of ascending `sorted` values (the nearest rank), 0 for none.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let rank = (sorted.len().saturating_sub(1) as f64 * q.clamp(0.0, 1.0)).round() as usize;
    sorted.get(rank).copied().unwrap_or(0.0)
}

/// What the live loop saw.
#[derive(Debug, Default, Clone, serde::Serialize)]
pub(crate) struct LiveStats {
    pub(crate) frames: u64,
    pub(crate) incomplete_frames: u64,
    pub(crate) phase_estimates: u64,
    pub(crate) doppler_estimates: u64,
    /// Median latency from a frame's last byte to its estimate being published, ms.
    pub(crate) median_latency_ms: f64,
    /// 99th percentile of the same latencies, ms.
    pub(crate) p99_latency_ms: f64,
    pub(crate) max_latency_ms: f64,
    /// The largest latency of the frames that arrived more than a second after the loop started
    /// (start-up, page loads and the first allocations left out), ms; 0 when there were none.
    pub(crate) max_latency_after_1s_ms: f64,
    /// Time from the start of the loop to the first estimate, s.
    pub(crate) first_estimate_s: f64,
    /// Frames the capture engine dropped because this loop fell behind.
    pub(crate) frames_dropped: u64,
    /// Gaps in the card's byte stream (lost packets).
    pub(crate) packet_gaps: u64,
    /// Median interval between frames as they arrived, s.
    pub(crate) frame_interval_median_s: Option<f64>,
    /// How the frames' arrival disagrees with the configuration's frame period, if it does.
    pub(crate) pace_mismatch: Option<String>,
    /// Estimates per method and the count of each reason, for the closing summary line.
    #[serde(skip)]
    pub(crate) summary: radartrack_core::EstimateSummary,
}

/// Everything the loop writes to.
pub(crate) struct LiveOutputs {
    pub(crate) writer: Option<Sink>,
    /// The one-line readout on a terminal.
    pub(crate) readout: Option<Readout>,
    pub(crate) dashboard: Option<Dashboard>,
    /// The simulated radar whose ground truth is shown (demo only).
    pub(crate) truth: Option<crate::commands::demo::LoopingTruth>,
    /// Frames to process; none: until stopped or the source ends.
    pub(crate) frame_limit: Option<u64>,
    /// Raw frames are also recorded here (capture sources only).
    pub(crate) recorder: Option<dca1000::format::CaptureWriter>,
    /// Publishes on ROS 2 (`--ros2`).
    pub(crate) ros2: Option<crate::ros2::Ros2Out>,
}

/// Runs until the source ends, `frame_limit` frames were processed, or `stop` is set.
///
/// # Errors
///
/// A source error other than the end of the stream or a timeout (after `max_timeouts` in a row), or an
/// output error.
pub(crate) fn run(
    capture: &mut DcaCapture,
    config: &RadarConfig,
    out: &mut LiveOutputs,
    stop: &StopFlag,
) -> anyhow::Result<LiveStats> {
    let mut pipeline =
        Pipeline::new(config).context("cannot plan the DSP for this configuration")?;
    let mut frame = AdcFrame::new(config.layout());
    let mut bytes = Vec::new();
    let mut stats = LiveStats::default();
    let mut latencies_ms = Vec::new();
    let started = Instant::now();
    let mut timeouts = 0u32;
    let mut first_timestamp_s: Option<f64> = None;
    let mut pace = crate::commands::capture::FramePace::new(config.frame_period_s);
    let feed = out.dashboard.take().map(DashboardFeed::start).transpose()?;
    while !stop.is_set() && out.frame_limit.is_none_or(|n| stats.frames < n) {
        let read = capture.read_raw_frame_at(&mut bytes).map_err(radar_hal::Error::from).and_then(
            |(meta, at)| {
                if let Some(recorder) = out.recorder.as_mut() {
                    recorder.write_frame(&bytes, &meta)?;
                }
                radar_hal::wire::decode(&bytes, config.iq_order, frame.samples_mut())?;
                Ok((meta, at))
            },
        );
        let (meta, arrived) = match read {
            Ok(x) => {
                timeouts = 0;
                x
            }
            Err(e) if e.kind() == ErrorKind::EndOfStream => break,
            Err(e) if e.kind() == ErrorKind::Timeout && timeouts < 10 => {
                timeouts += 1;
                tracing::warn!("no frame within the read timeout ({timeouts} in a row): {e}");
                continue;
            }
            Err(e) => return Err(e).context("the frame source failed"),
        };
        pace.frame(meta.index, meta.timestamp_s);
        let estimate = pipeline.process(&frame, &meta);
        stats.frames += 1;
        stats.incomplete_frames += u64::from(!estimate.complete);
        stats.phase_estimates += u64::from(estimate.phase_speed_mps.is_some());
        stats.doppler_estimates += u64::from(estimate.doppler_speed_mps.is_some());
        stats.summary.add(&estimate);
        if let Some(w) = out.writer.as_mut() {
            w.write(&estimate)?;
        }
        // The estimate is out (file or standard output): what follows is for people and other programs.
        let latency_ms = arrived.elapsed().as_secs_f64() * 1e3;
        if let Some(truth) = &out.truth {
            truth.observe(meta.index);
        }
        if let Some(r) = out.readout.as_mut() {
            r.update(&estimate);
        }
        if let Some(ros2) = out.ros2.as_mut() {
            stats.max_latency_ms = stats.max_latency_ms.max(latency_ms);
            ros2.frame(&estimate, &pipeline, &ros2_health(&stats, &capture.stats(), latency_ms));
        }
        if let Some(feed) = &feed {
            let capture_stats = capture.stats();
            let t0 = *first_timestamp_s.get_or_insert(meta.timestamp_s);
            let truth = out.truth.as_ref();
            let mut f = feed.frame();
            f.estimate.clone_from(&estimate);
            f.copy_pipeline(&pipeline);
            f.truth_speed_mps = truth.map(|t| t.speed_mps(meta.index));
            f.latency_ms = Some(latency_ms);
            f.frames = stats.frames;
            f.incomplete_frames = stats.incomplete_frames;
            f.packets_lost = capture_stats.assembler.gaps;
            f.frames_dropped = capture_stats.frames_dropped_overflow;
            // The page plots against time since the run started; files keep the source's clock.
            f.timestamp_s = Some(meta.timestamp_s - t0);
            f.doppler_bin_mps = Some(config.velocity_resolution_mps());
            f.set_scene(truth.and_then(|t| t.scene(meta.index)));
            feed.offer(f);
        }
        if stats.frames == 1 {
            stats.first_estimate_s = started.elapsed().as_secs_f64();
        }
        latencies_ms.push(latency_ms);
        if started.elapsed().as_secs_f64() > 1.0 {
            stats.max_latency_after_1s_ms = stats.max_latency_after_1s_ms.max(latency_ms);
        }
    }
    if let Some(r) = out.readout.take() {
        r.finish();
    }
    if let Some(feed) = feed {
        let (dashboard, feed_stats) = feed.finish();
        out.dashboard = dashboard;
        if feed_stats.dropped > 0 {
            tracing::info!(
                dropped = feed_stats.dropped,
                published = feed_stats.published,
                "dashboard updates dropped while the page fell more than {} frames behind (it got the \
                 newer ones)",
                feed::MAX_PENDING
            );
        }
    }
    let capture_stats = capture.stats();
    stats.frames_dropped = capture_stats.frames_dropped_overflow;
    stats.packet_gaps = capture_stats.assembler.gaps;
    stats.frame_interval_median_s = pace.median_interval_s();
    stats.pace_mismatch = pace.mismatch();
    latencies_ms.sort_by(f64::total_cmp);
    stats.median_latency_ms = latencies_ms.get(latencies_ms.len() / 2).copied().unwrap_or(0.0);
    stats.p99_latency_ms = quantile(&latencies_ms, 0.99);
    stats.max_latency_ms = latencies_ms.last().copied().unwrap_or(0.0);
    Ok(stats)
}

/// The figures `/diagnostics` reports.
fn ros2_health(
    stats: &LiveStats,
    capture: &dca1000::CaptureStats,
    latency_ms: f64,
) -> radartrack_ros2::convert::CaptureHealth {
    radartrack_ros2::convert::CaptureHealth {
        frames: stats.frames,
        incomplete_frames: stats.incomplete_frames,
        packet_gaps: capture.assembler.gaps,
        frames_dropped: capture.frames_dropped_overflow,
        phase_estimates: stats.phase_estimates,
        doppler_estimates: stats.doppler_estimates,
        latency_ms,
        max_latency_ms: stats.max_latency_ms,
        messages_dropped: 0,
    }
}

/// Serves the dashboard unless `--no-dashboard`, and tells the person at the terminal where.
///
/// # Errors
///
/// A usage error naming the address when it cannot be served.
pub(crate) fn start_dashboard(
    args: &crate::args::DashboardArgs,
    info: crate::dashboard::DashboardInfo,
) -> anyhow::Result<Option<Dashboard>> {
    if args.no_dashboard {
        return Ok(None);
    }
    // The error names the address already.
    let d = Dashboard::start(args.dashboard, info)
        .map_err(|e| crate::exit::usage(crate::exit::message(&e)))?;
    announce(&d);
    Ok(Some(d))
}

#[expect(clippy::print_stderr, reason = "the dashboard address is for the person at the terminal")]
fn announce(d: &Dashboard) {
    eprintln!("radartrack: dashboard at {}", d.url());
}

/// Where a live run's estimates go, checked before the run starts: the `--out` file (its extension
/// decides the format), else standard output when it is not a terminal (a terminal gets the readout).
///
/// # Errors
///
/// As [`Plan::new`].
pub(crate) fn plan_estimates(args: &crate::args::LiveOutputArgs) -> anyhow::Result<Option<Plan>> {
    let plan = Plan::new(args.out.as_deref(), args.format, args.force)?;
    if !plan.is_file() && std::io::IsTerminal::is_terminal(&std::io::stdout()) {
        return Ok(None);
    }
    Ok(Some(plan))
}

/// Opens the planned output, flushed every frame.
///
/// # Errors
///
/// When the file cannot be created.
pub(crate) fn open_estimates(plan: Option<&Plan>) -> anyhow::Result<Option<Sink>> {
    plan.map(|p| p.open(true)).transpose()
}

#[cfg(test)]
mod tests {
    use super::quantile;

    #[test]
    fn p99_of_a_hundred_latencies_is_the_99th_and_none_is_zero() {
        let sorted: Vec<f64> = (1..=100).map(f64::from).collect();
        // The values are small integers, exact in f64: compare their bits.
        let bits = |x: f64| x.to_bits();
        assert_eq!(bits(quantile(&sorted, 0.99)), bits(99.0));
        assert_eq!(bits(quantile(&sorted, 0.5)), bits(51.0));
        assert_eq!(bits(quantile(&sorted[..1], 0.99)), bits(1.0));
        assert_eq!(bits(quantile(&[], 0.99)), bits(0.0));
    }
}
