//! `radartrack estimate --dashboard ADDR`: a recording replayed into the live dashboard at its own pace,
//! one frame per frame period of its configuration, with the ground truth of a simulated capture.

use std::{
    collections::HashMap,
    net::{SocketAddr, ToSocketAddrs as _},
    path::Path,
    time::{Duration, Instant},
};

use radar_hal::FrameMeta;
use radartrack_core::{Pipeline, SpeedEstimate};

use crate::{
    commands::StopFlag,
    dashboard::{Dashboard, DashboardInfo},
    exit::usage,
    live::LiveStats,
};

/// The dashboard a replay publishes to, and its clock.
pub(crate) struct Replay {
    dashboard: Dashboard,
    truth: HashMap<u64, f64>,
    frame_period: Duration,
    doppler_bin_mps: f64,
    started: Option<Instant>,
    first_timestamp_s: Option<f64>,
    stats: LiveStats,
}

/// Resolves `addr` (`127.0.0.1:8080`, `localhost:8080`, `[::1]:8080`) to the first address it names.
pub(crate) fn resolve(addr: &str) -> anyhow::Result<SocketAddr> {
    addr.to_socket_addrs()
        .map_err(|e| {
            usage(format!("--dashboard {addr}: expected HOST:PORT, e.g. 127.0.0.1:8080 ({e})"))
        })?
        .next()
        .ok_or_else(|| usage(format!("--dashboard {addr}: the name has no address")))
}

impl Replay {
    /// Serves the dashboard at `addr` for a replay of `input` (whose `truth.csv`, for a simulated
    /// capture directory, is plotted too).
    pub(crate) fn start(
        addr: &str,
        input: &Path,
        config: &radar_hal::RadarConfig,
    ) -> anyhow::Result<Self> {
        let addr = resolve(addr)?;
        let truth_path = input.join("truth.csv");
        let truth: HashMap<u64, f64> = if input.is_dir() && truth_path.is_file() {
            crate::commands::plot::read_truth(&truth_path)?.into_iter().collect()
        } else {
            HashMap::new()
        };
        let info = DashboardInfo {
            title: "radartrack replay".into(),
            source: format!("recording {}", input.display()),
            truth_available: !truth.is_empty(),
        };
        let dashboard = Dashboard::start(addr, info)
            .map_err(|e| usage(format!("cannot serve the dashboard: {e:#}")))?;
        say(&format!(
            "dashboard at {} (replaying one frame every {:.0} ms)",
            dashboard.url(),
            config.frame_period_s * 1e3
        ));
        Ok(Self {
            dashboard,
            truth,
            frame_period: Duration::from_secs_f64(config.frame_period_s.max(0.0)),
            doppler_bin_mps: config.velocity_resolution_mps(),
            started: None,
            first_timestamp_s: None,
            stats: LiveStats::default(),
        })
    }

    /// Waits for the frame's turn, then publishes its estimate (stopping the wait early on a signal).
    pub(crate) fn publish(
        &mut self,
        estimate: &SpeedEstimate,
        meta: &FrameMeta,
        pipeline: &Pipeline,
        stop: &StopFlag,
    ) {
        let started = *self.started.get_or_insert_with(Instant::now);
        let due = started
            + self.frame_period.saturating_mul(self.stats.frames.try_into().unwrap_or(u32::MAX));
        while !stop.is_set() {
            let now = Instant::now();
            if now >= due {
                break;
            }
            std::thread::sleep((due - now).min(Duration::from_millis(50)));
        }
        self.stats.frames += 1;
        self.stats.incomplete_frames += u64::from(!estimate.complete);
        let t0 = *self.first_timestamp_s.get_or_insert(meta.timestamp_s);
        let mut f = crate::live::DashboardFrame {
            estimate: estimate.clone(),
            truth_speed_mps: self.truth.get(&meta.index).copied(),
            frames: self.stats.frames,
            incomplete_frames: self.stats.incomplete_frames,
            timestamp_s: Some(meta.timestamp_s - t0),
            doppler_bin_mps: Some(self.doppler_bin_mps),
            ..crate::live::DashboardFrame::default()
        };
        f.copy_pipeline(pipeline);
        self.dashboard.publish(&f.event().to_string());
    }

    /// After the last frame: keeps the page up until Ctrl-C (or SIGTERM), so it can still be looked at.
    pub(crate) fn linger(self, stop: &StopFlag) {
        say(&format!(
            "replay finished after {} frames; the dashboard stays up at {} until Ctrl-C",
            self.stats.frames,
            self.dashboard.url()
        ));
        while !stop.is_set() {
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

#[expect(clippy::print_stderr, reason = "the dashboard address is for the person at the terminal")]
fn say(line: &str) {
    eprintln!("radartrack: {line}");
}
