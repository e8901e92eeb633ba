//! `radartrack run`: capture, estimate and show live.

use std::sync::atomic::Ordering;

use dca1000::format::{CaptureInfo, CaptureWriter};

use crate::{
    args::RunArgs,
    commands::estimate::{INTERRUPTED_EXIT, stop_flag},
    dashboard::{Dashboard, DashboardInfo},
    exit::usage,
    hardware,
    live::{self, LiveOutputs, LiveSource},
    sink::EstimateWriter,
};

pub(crate) fn run(args: &RunArgs) -> anyhow::Result<Option<u8>> {
    let stop = stop_flag()?;
    let mut hw = hardware::bring_up(&args.hardware)?;
    let recorder = match &args.record {
        Some(dir) => {
            hardware::check_out_dir(dir)?;
            let mut info = CaptureInfo::for_config(
                &hw.config,
                concat!("radartrack ", env!("CARGO_PKG_VERSION")),
            );
            info.card_firmware = Some(hw.version.to_string());
            info.card_addr = Some(hw.card_addr.to_string());
            Some(CaptureWriter::create(dir, &hw.cfg.to_string(), info)?)
        }
        None => None,
    };
    let dashboard = if args.dashboard.no_dashboard {
        None
    } else {
        let info = DashboardInfo {
            title: "radartrack".into(),
            source: format!("IWR1843 via DCA1000 at {}", hw.card_addr),
            truth_available: false,
        };
        let d = Dashboard::start(args.dashboard.dashboard, info).map_err(|e| {
            usage(format!("cannot serve the dashboard on {}: {e:#}", args.dashboard.dashboard))
        })?;
        announce(&d);
        Some(d)
    };
    let writer = match &args.out {
        Some(path) => Some(EstimateWriter::live_file(crate::args::Format::Csv, path)?),
        None => None,
    };
    let config = hw.config.clone();
    let mut outputs =
        LiveOutputs { writer, dashboard, truth: None, frame_limit: args.frames, recorder };
    let started = hw.start();
    let result = started.and_then(|()| {
        live::run(&mut LiveSource::Capture(&mut hw.capture), &config, &mut outputs, &stop)
    });
    let stopped = hw.stop();
    if let Some(w) = outputs.recorder.take() {
        w.finish(&hw.capture.stats())?;
    }
    if let Some(w) = outputs.writer.take() {
        w.finish()?;
    }
    let stats = result?;
    stopped?;
    tracing::info!("{} frames, {} incomplete", stats.frames, stats.incomplete_frames);
    Ok(stop.load(Ordering::Relaxed).then_some(INTERRUPTED_EXIT))
}

#[expect(clippy::print_stderr, reason = "the dashboard address is for the person at the terminal")]
fn announce(d: &Dashboard) {
    eprintln!("radartrack: dashboard at {}", d.url());
}
