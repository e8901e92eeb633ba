//! `radartrack convert`: any supported capture format into a capture directory.

use anyhow::Context as _;
use dca1000::format::{CaptureInfo, CaptureWriter};
use radar_hal::{AdcFrame, ErrorKind};

use crate::{args::ConvertArgs, commands::input, commands::prepare_out_dir};

pub(crate) fn run(args: &ConvertArgs) -> anyhow::Result<()> {
    let mut input = input::open(
        &args.input,
        args.cfg.as_deref(),
        args.input_format,
        args.data_port,
        args.dca_ip,
        args.allow_partial,
    )?;
    prepare_out_dir(&args.out, args.force)?;
    let mut info =
        CaptureInfo::for_config(&input.config, concat!("radartrack ", env!("CARGO_PKG_VERSION")));
    info.card_firmware =
        Some(format!("converted from {} ({:?})", args.input.display(), input.kind));
    let mut writer = CaptureWriter::create(&args.out, &input.cfg_text, info)?;
    let mut frame = AdcFrame::new(input.source.layout());
    let mut bytes = vec![0u8; input.config.frame_bytes()];
    loop {
        let meta = match input.source.read_frame(&mut frame) {
            Ok(meta) => meta,
            Err(e) if e.kind() == ErrorKind::EndOfStream => break,
            Err(e) => return Err(anyhow::anyhow!(input::naming(&args.input, &e))),
        };
        radar_hal::wire::encode(frame.samples(), input.config.iq_order, &mut bytes)?;
        writer.write_frame(&bytes, &meta).context("cannot write the capture")?;
    }
    let frames = writer.frames_written();
    writer.finish(&ConvertSummary { frames, trailing_bytes: input.trailing_bytes })?;
    tracing::info!("{frames} frames converted");
    Ok(())
}

#[derive(serde::Serialize)]
struct ConvertSummary {
    frames: u64,
    trailing_bytes: u64,
}
