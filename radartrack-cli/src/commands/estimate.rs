//! `radartrack estimate`: offline estimation of a recorded capture.

use std::io::IsTerminal as _;

use radar_hal::{AdcFrame, ErrorKind};
use radartrack_core::{DspWorkers, Estimators, Pipeline, PipelineOptions};

use crate::{
    args::{EstimateArgs, Method},
    commands::{StopFlag, input, replay::Replay},
    output::Plan,
};

/// The most frame threads by default: with the caller's estimation beside them three keep four
/// cores busy, and each one more holds a frame and its DSP output (peak RSS 43 MB with two, for the
/// RadarTrack profile; the target is 64 MB).
const MAX_FRAME_THREADS: usize = 3;

pub(crate) fn run(args: &EstimateArgs) -> anyhow::Result<Option<u8>> {
    // Every output is checked before the work starts, so a wrong --out fails at once.
    let plan = Plan::new(args.out.as_deref(), args.format, args.force)?;
    let input = input::open(
        &args.input,
        args.cfg.as_deref(),
        args.input_format,
        args.data_port,
        args.dca_ip,
        args.allow_partial,
    )?;
    let estimators = match args.method {
        Method::Phase => Estimators::Phase,
        Method::Doppler => Estimators::Doppler,
        Method::Both => Estimators::Both,
    };
    let mut options = PipelineOptions { estimators, ..PipelineOptions::default() };
    // Only the dashboard draws the range profile: without it the DSP skips the profile's sums.
    options.dsp.range_profile = args.dashboard.is_some();
    if args.allow_incomplete {
        tracing::info!(
            "--allow-incomplete is no longer needed: incomplete frames are always estimated when they can be"
        );
    }

    // On more than one core, frames are estimated several at a time: their DSP on worker threads
    // (radartrack_core::DspWorkers), the rest on this one in frame order, with the same results. On
    // one core this thread runs the whole chain, and so it does for a replay at the recording's
    // pace (the dashboard, ROS 2), where frames come one per frame period and each one's processing
    // time is reported.
    let workers = match args.threads {
        _ if args.dashboard.is_some() || args.ros2.ros2 => 1,
        Some(n) => usize::try_from(n).unwrap_or(1),
        None => options.dsp.threads.min(MAX_FRAME_THREADS),
    };
    if workers > 1 {
        options.dsp.threads = 1;
    }
    let mut pipeline = Pipeline::with_options(&input.config, options)
        .map_err(|e| crate::exit::usage(format!("cannot process this configuration: {e}")))?;
    let mut overlap =
        match workers {
            0 | 1 => None,
            n => Some(DspWorkers::new(&input.config, pipeline.dsp_params(), n).map_err(|e| {
                crate::exit::usage(format!("cannot process this configuration: {e}"))
            })?),
        };
    let mut output = plan.open(false)?;
    let stop = StopFlag::install()?;
    let mut replay = match &args.dashboard {
        Some(addr) => Some(Replay::start(addr, &args.input, &input.config)?),
        None => None,
    };
    let mut ros2 =
        crate::ros2::Ros2Out::start(&args.ros2, &format!("recording {}", args.input.display()))?;
    // Published frames go out at the recording's own pace, as the radar made them.
    let mut pace = ros2.as_ref().map(|_| crate::ros2::Pace::new(input.config.frame_period_s));
    let mut health = radartrack_ros2::convert::CaptureHealth::default();
    let progress = progress_bar(input.frames, plan.is_file() && replay.is_none());
    let buffers = 2 + overlap.as_ref().map_or(0, DspWorkers::capacity);
    let (mut reader, recycle) = Prefetch::start(input.source, buffers);
    let (mut frames, mut incomplete) = (0u64, 0u64);
    let mut summary = radartrack_core::EstimateSummary::default();
    let mut interrupted = false;
    // When each frame in flight was read, for the processing time the ROS 2 health reports.
    let read_at = std::cell::RefCell::new(std::collections::VecDeque::new());
    // The next frame; `None` at the end of the input and on Ctrl-C.
    let next = || -> anyhow::Result<Option<(AdcFrame, radar_hal::FrameMeta)>> {
        if stop.is_set() {
            interrupted = true;
            return Ok(None);
        }
        match reader.next() {
            Ok(x) => {
                read_at.borrow_mut().push_back(std::time::Instant::now());
                Ok(Some(x))
            }
            Err(e) if e.kind() == ErrorKind::EndOfStream => Ok(None),
            Err(e) => Err(anyhow::anyhow!(input::naming(&args.input, &e))),
        }
    };
    // What becomes of one estimate, `pipeline` holding its frame's points.
    let each = |pipeline: &Pipeline,
                estimate: &radartrack_core::SpeedEstimate,
                frame: AdcFrame,
                meta: &radar_hal::FrameMeta|
     -> anyhow::Result<bool> {
        let started = read_at.borrow_mut().pop_front().unwrap_or_else(std::time::Instant::now);
        if let Some(r) = replay.as_mut() {
            r.publish(estimate, meta, pipeline, &stop);
        }
        recycle.recycle(frame);
        incomplete += u64::from(!estimate.complete);
        summary.add(estimate);
        output.write(estimate)?;
        output.write_points(estimate.timestamp_s, pipeline.points(), pipeline.labels())?;
        if let Some(r) = ros2.as_mut() {
            health.record(estimate, started.elapsed().as_secs_f64() * 1e3);
            if let Some(p) = pace.as_mut() {
                p.wait(meta.index, &stop);
            }
            r.frame(estimate, pipeline, &health);
        }
        frames += 1;
        progress.inc(1);
        Ok(true)
    };
    match overlap.as_mut() {
        Some(workers) => workers.run(&mut pipeline, next, each)?,
        None => pipeline.process_each(next, each)?,
    }
    progress.finish_and_clear();
    if let Some(r) = ros2.take() {
        r.finish();
    }
    if interrupted {
        tracing::warn!("interrupted after {frames} frames: the output keeps its .partial name");
        return Ok(stop.exit_code());
    }
    output.finish()?;
    tracing::info!("{frames} frames estimated, {incomplete} incomplete");
    summary_line(&summary);
    if let Some(r) = replay {
        r.linger(&stop);
    }
    Ok(None)
}

#[expect(clippy::print_stderr, reason = "the closing summary is for the person at the terminal")]
fn summary_line(summary: &radartrack_core::EstimateSummary) {
    eprintln!("radartrack: {summary}");
}

fn progress_bar(frames: Option<u64>, to_file: bool) -> indicatif::ProgressBar {
    // A progress bar only on a terminal, and never interleaved with estimates on the same terminal.
    if !std::io::stderr().is_terminal() || (!to_file && std::io::stdout().is_terminal()) {
        return indicatif::ProgressBar::hidden();
    }
    let bar = frames.map_or_else(indicatif::ProgressBar::new_spinner, indicatif::ProgressBar::new);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{spinner} {pos}/{len} frames {per_sec} eta {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar
}

/// Reads and decodes frames on a second thread while the pipeline estimates earlier ones; a fixed
/// number of buffers circulate, so memory stays the same whatever the input's length.
struct Prefetch {
    full: std::sync::mpsc::Receiver<Result<(AdcFrame, radar_hal::FrameMeta), radar_hal::Error>>,
    _reader: std::thread::JoinHandle<()>,
}

/// Gives a frame's buffer back to the [`Prefetch`] thread.
struct Recycle(std::sync::mpsc::SyncSender<AdcFrame>);

impl Prefetch {
    fn start(mut source: Box<dyn radar_hal::FrameSource>, buffers: usize) -> (Self, Recycle) {
        let layout = source.layout();
        let (full_tx, full) = std::sync::mpsc::sync_channel(1);
        let (empty, empty_rx) = std::sync::mpsc::sync_channel::<AdcFrame>(buffers);
        for _ in 0..buffers {
            let _ = empty.send(AdcFrame::new(layout));
        }
        let reader = std::thread::spawn(move || {
            while let Ok(mut frame) = empty_rx.recv() {
                let read = source.read_frame(&mut frame).map(|meta| (frame, meta));
                let last = read.is_err();
                if full_tx.send(read).is_err() || last {
                    return;
                }
            }
        });
        (Self { full, _reader: reader }, Recycle(empty))
    }

    fn next(&mut self) -> Result<(AdcFrame, radar_hal::FrameMeta), radar_hal::Error> {
        self.full.recv().unwrap_or_else(|_| Err(radar_hal::Error::end_of_stream()))
    }
}

impl Recycle {
    fn recycle(&self, frame: AdcFrame) {
        let _ = self.0.send(frame);
    }
}
