//! `radartrack run`: capture, estimate and show live.

use dca1000::format::{CaptureInfo, CaptureWriter};

use crate::{
    args::RunArgs,
    commands::{StopFlag, capture},
    dashboard::DashboardInfo,
    hardware,
    live::{self, LiveOutputs},
};

pub(crate) fn run(args: &RunArgs) -> anyhow::Result<Option<u8>> {
    let stop = StopFlag::install()?;
    // Outputs are checked before the radar is touched.
    let plan = live::plan_estimates(&args.output)?;
    if let Some(dir) = &args.record {
        crate::commands::prepare_out_dir(dir, args.output.force)?;
    }
    let hardware_id = format!("IWR1843 via DCA1000 at {}", args.hardware.dca_ip);
    let ros2 = crate::ros2::Ros2Out::start(&args.ros2, &hardware_id)?;
    let mut hw = hardware::bring_up(&args.hardware)?;
    let recorder = match &args.record {
        Some(dir) => {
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
    let writer = live::open_estimates(plan.as_ref())?;
    let config = hw.config.clone();
    let mut outputs = LiveOutputs {
        writer,
        readout: crate::readout::Readout::on_terminal(),
        dashboard,
        truth: None,
        frame_limit: args.frames,
        recorder,
        ros2,
    };
    let started = hw.start();
    let result = started.and_then(|()| live::run(&mut hw.capture, &config, &mut outputs, &stop));
    let stopped = hw.stop();
    if let Some(ros2) = outputs.ros2.take() {
        ros2.finish();
    }
    // Finish both files before reporting any error, so neither is left without its end.
    let recorded = outputs.recorder.take().map(|w| {
        let (interval, mismatch) = result
            .as_ref()
            .map_or((None, None), |s| (s.frame_interval_median_s, s.pace_mismatch.clone()));
        let summary = capture::summarize(&w, &hw, stop.is_set(), interval);
        let outcome = match (&result, &stopped) {
            (Err(e), _) | (Ok(_), Err(e)) => Err(anyhow::anyhow!("{e:#}")),
            (Ok(_), Ok(())) => Ok(()),
        };
        let (status, reason) = capture::judge(&outcome, &summary, mismatch);
        if status != dca1000::format::CaptureStatus::Complete {
            tracing::warn!("the recording is {status}: {}", reason.as_deref().unwrap_or_default());
        }
        w.finish_as(status, reason.as_deref(), &summary)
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
