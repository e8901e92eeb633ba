//! `radartrack estimate`: offline estimation of a recorded capture.

use std::{
    io::IsTerminal as _,
    sync::{
        Arc,
        atomic::{AtomicBool, Ordering},
    },
};

use anyhow::Context as _;
use radar_hal::{AdcFrame, ErrorKind};
use radartrack_core::{Estimators, Pipeline, PipelineOptions};

use crate::{
    args::{EstimateArgs, Method},
    commands::input,
    mcap_sink::McapWriter,
    sink::EstimateWriter,
};

/// Exit code after SIGINT or SIGTERM: the shell convention 128 + SIGINT.
pub(crate) const INTERRUPTED_EXIT: u8 = 130;

/// Registers SIGINT and SIGTERM to set the returned flag.
pub(crate) fn stop_flag() -> anyhow::Result<Arc<AtomicBool>> {
    let flag = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&flag))
            .context("cannot install the signal handler")?;
    }
    Ok(flag)
}

/// Where estimates go.
enum Output {
    Text(EstimateWriter),
    Mcap(McapWriter),
}

pub(crate) fn run(args: &EstimateArgs) -> anyhow::Result<Option<u8>> {
    let mut input =
        input::open(&args.input, args.cfg.as_deref(), args.input_format, args.data_port)?;
    let estimators = match args.method {
        Method::Phase => Estimators::Phase,
        Method::Doppler => Estimators::Doppler,
        Method::Both => Estimators::Both,
    };
    let options = PipelineOptions { estimators, ..PipelineOptions::default() };
    let mut pipeline = Pipeline::with_options(&input.config, options)
        .map_err(|e| crate::exit::usage(format!("cannot process this configuration: {e}")))?;
    let mut output = match &args.out {
        Some(path) if path.extension().is_some_and(|e| e == "mcap") => {
            Output::Mcap(McapWriter::create(path)?)
        }
        Some(path) => Output::Text(EstimateWriter::file(args.format, path)?),
        None => Output::Text(EstimateWriter::stdout(args.format)?),
    };
    let stop = stop_flag()?;
    let progress = progress_bar(input.frames, args.out.is_some());
    let mut frame = AdcFrame::new(input.source.layout());
    let (mut frames, mut incomplete) = (0u64, 0u64);
    let interrupted = loop {
        if stop.load(Ordering::Relaxed) {
            break true;
        }
        let meta = match input.source.read_frame(&mut frame) {
            Ok(meta) => meta,
            Err(e) if e.kind() == ErrorKind::EndOfStream => break false,
            Err(e) => return Err(e).with_context(|| format!("reading {}", args.input.display())),
        };
        let estimate = pipeline.process(&frame, &meta);
        incomplete += u64::from(!estimate.complete);
        match &mut output {
            Output::Text(w) => w.write(&estimate)?,
            Output::Mcap(w) => w.write(&estimate)?,
        }
        frames += 1;
        progress.inc(1);
    };
    progress.finish_and_clear();
    if interrupted {
        tracing::warn!("interrupted after {frames} frames: the output keeps its .partial name");
        return Ok(Some(INTERRUPTED_EXIT));
    }
    match output {
        Output::Text(w) => w.finish()?,
        Output::Mcap(w) => w.finish()?,
    }
    summary(frames, incomplete, input.trailing_bytes, input.config.frame_bytes());
    Ok(None)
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

fn summary(frames: u64, incomplete: u64, trailing_bytes: u64, frame_bytes: usize) {
    tracing::info!("{frames} frames estimated, {incomplete} incomplete");
    if trailing_bytes > 0 {
        tracing::warn!(
            "a trailing partial frame of {trailing_bytes} bytes (frames are {frame_bytes} bytes) was not estimated"
        );
    }
}
