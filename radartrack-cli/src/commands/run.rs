//! `radartrack run`: capture, estimate and show live.

use dca1000::format::{CaptureInfo, CaptureWriter};

use crate::{
    args::RunArgs,
    commands::{StopFlag, capture::CaptureSummary},
    dashboard::DashboardInfo,
    hardware,
    live::{self, LiveOutputs},
};

pub(crate) fn run(args: &RunArgs) -> anyhow::Result<Option<u8>> {
    let stop = StopFlag::install()?;
    let mut hw = hardware::bring_up(&args.hardware)?;
    let recorder = match &args.record {
        Some(dir) => {
            crate::commands::prepare_out_dir(dir)?;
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
    let info = DashboardInfo {
        title: "radartrack".into(),
        source: format!("IWR1843 via DCA1000 at {}", hw.card_addr),
        truth_available: false,
    };
    let dashboard = live::start_dashboard(&args.dashboard, info)?;
    let writer = live::estimate_file(args.out.as_deref())?;
    let config = hw.config.clone();
    let mut outputs =
        LiveOutputs { writer, dashboard, truth: None, frame_limit: args.frames, recorder };
    let started = hw.start();
    let result = started.and_then(|()| live::run(&mut hw.capture, &config, &mut outputs, &stop));
    let stopped = hw.stop();
    // Finish both files before reporting any error, so neither is left without its end.
    let recorded = outputs.recorder.take().map(|w| {
        let summary = CaptureSummary {
            frames_written: w.frames_written(),
            interrupted: stop.is_set(),
            card: hw.capture.stats(),
        };
        w.finish(&summary)
    });
    let estimated = outputs.writer.take().map(|w| w.finish());
    if let Some(r) = recorded {
        r?;
    }
    if let Some(r) = estimated {
        r?;
    }
    let stats = result?;
    stopped?;
    tracing::info!("{} frames, {} incomplete", stats.frames, stats.incomplete_frames);
    summary_line(&stats.summary);
    Ok(stop.exit_code())
}

#[expect(clippy::print_stderr, reason = "the closing summary is for the person at the terminal")]
fn summary_line(summary: &radartrack_core::EstimateSummary) {
    eprintln!("radartrack: {summary}");
}
