//! `radartrack emulate-dca`: the DCA1000EVM capture card played on loopback UDP.
//!
//! It runs [`Dca1000Emulator`] with frames from the simulated radar (a built-in scene) or dca1000's
//! deterministic [`PatternSource`], prints one JSON line with its addresses when it is ready, and on
//! `--frames N` (after one recording of N frames and the host's RECORD_STOP), SIGINT or SIGTERM prints
//! what it did as one JSON line on standard output and exits 0.
//!
//! Replies go to the address and port each command came from, from the card's config socket; the
//! real card answers from its port 1024 to the host's configured port 4096, which is the same place
//! for a client (TI's CLI, xwr, radartrack) that binds 4096 and sends from it. The unsolicited
//! SYSTEM_ERROR status at the end of a recording goes to the last command's sender.

use std::{
    fs::File,
    io::{BufWriter, Write as _},
    net::SocketAddr,
    path::{Path, PathBuf},
    time::{Duration, Instant},
};

use anyhow::Context as _;
use dca1000::{
    Dca1000Emulator,
    emulator::{EmulatorConfig, EmulatorReport, Faults, Pacing, PatternSource},
    wire::CommandCode,
};
use radar_hal::{
    AdcFrame, ErrorKind, FrameLayout, FrameMeta, FrameSource, IqOrder, RadarConfig, sim::SimRadar,
};

use crate::{args::EmulateDcaArgs, exit::usage};

/// How long the emulator waits for RECORD_STOP after the last of `--frames N` was streamed.
const STOP_GRACE: Duration = Duration::from_secs(10);
/// How often the main thread looks at the emulator and the signal flag.
const POLL: Duration = Duration::from_millis(10);

pub(crate) fn run(args: &EmulateDcaArgs) -> anyhow::Result<()> {
    for (name, p) in
        [("--loss", args.loss), ("--reorder", args.reorder), ("--duplicate", args.duplicate)]
    {
        if !(0.0..=1.0).contains(&p) {
            return Err(usage(format!("{name} must be a probability between 0 and 1, got {p}")));
        }
    }
    if let Some(path) = &args.sent {
        crate::output::check_file(path, args.force)?;
    }
    if !args.card_ip.is_loopback() || !args.data_dest.ip().is_loopback() {
        return Err(usage(format!(
            "the emulator runs on loopback only: --card-ip {} and --data-dest {} must be 127.x.x.x or ::1",
            args.card_ip, args.data_dest
        )));
    }
    let config = match &args.cfg {
        Some(path) => crate::commands::load_cfg(path)?.config,
        None => RadarConfig::radartrack(),
    };
    let source = frame_source(args, &config)?;
    let source: Box<dyn FrameSource> = match &args.sent {
        Some(path) => Box::new(Recording::create(source, config.iq_order, path)?),
        None => source,
    };
    let stop = crate::commands::StopFlag::install()?;

    let emu_config = EmulatorConfig {
        config_addr: SocketAddr::new(args.card_ip, args.config_port),
        data_bind_addr: SocketAddr::new(args.card_ip, 0),
        data_dest: args.data_dest,
        iq_order: config.iq_order,
        pacing: match args.packet_delay_us {
            None => Pacing::FromCard,
            Some(0) => Pacing::Unpaced,
            Some(us) => Pacing::PacketDelay(Duration::from_micros(u64::from(us))),
        },
        frame_period: Some(Duration::from_secs_f64(config.frame_period_s)),
        frame_limit: args.frames,
        faults: Faults {
            seed: args.seed,
            loss: args.loss,
            reorder: args.reorder,
            duplicate: args.duplicate,
            ..Faults::default()
        },
        ..EmulatorConfig::loopback(args.data_dest)
    };
    let emulator = Dca1000Emulator::spawn(emu_config, source)
        .context("cannot start the capture card emulator")?;
    print_line(&serde_json::json!({
        "ready": {
            "config_addr": emulator.config_addr().to_string(),
            "data_addr": emulator.data_addr().to_string(),
            "data_dest": args.data_dest.to_string(),
            "frame_bytes": config.frame_bytes(),
        }
    }))?;
    tracing::info!("capture card emulator answering on {}", emulator.config_addr());

    let mut finished_at: Option<Instant> = None;
    while !stop.is_set() {
        if let Some(limit) = args.frames {
            let report = emulator.report();
            if recording_done(&report, limit) {
                let since = *finished_at.get_or_insert_with(Instant::now);
                if stopped_by_host(&report) || since.elapsed() >= STOP_GRACE {
                    break;
                }
            }
        }
        std::thread::sleep(POLL);
    }
    let report = emulator.shutdown();
    print_line(&report_json(&report, config.frame_bytes()))
}

/// The frames to stream, endless (the emulator's frame limit ends a recording).
fn frame_source(
    args: &EmulateDcaArgs,
    config: &RadarConfig,
) -> anyhow::Result<Box<dyn FrameSource>> {
    if args.pattern {
        return Ok(Box::new(PatternSource::new(config.layout(), None, args.seed)));
    }
    let name = args.scene.as_deref().unwrap_or("corridor");
    let scene = crate::commands::simulate::scene_by_name(name)?;
    let sim = SimRadar::new(config.clone(), scene, args.seed)
        .map_err(|e| usage(format!("cannot simulate this configuration: {e}")))?;
    Ok(Box::new(sim))
}

/// One recording of `limit` frames has been streamed and is over.
fn recording_done(report: &EmulatorReport, limit: u64) -> bool {
    report.recordings >= 1 && !report.streaming && report.frames_sent >= limit
}

/// The host sent RECORD_STOP after the last RECORD_START.
fn stopped_by_host(report: &EmulatorReport) -> bool {
    let start = u16::from(CommandCode::RecordStart);
    let stop = u16::from(CommandCode::RecordStop);
    let last_start = report.commands.iter().rposition(|&c| c == start);
    last_start.is_some_and(|i| report.commands[i..].contains(&stop))
}

fn report_json(report: &EmulatorReport, frame_bytes: usize) -> serde_json::Value {
    let commands: Vec<String> = report
        .commands
        .iter()
        .map(|&raw| match CommandCode::try_from(raw) {
            Ok(code) => code.ti_name().to_owned(),
            Err(_) => format!("{raw:#06x}"),
        })
        .collect();
    let dropped: Vec<[u64; 2]> = report.dropped.iter().map(|r| [r.start, r.end]).collect();
    serde_json::json!({
        "report": {
            "frame_bytes": frame_bytes,
            "recordings": report.recordings,
            "frames_sent": report.frames_sent,
            "stream_bytes": report.stream_bytes,
            "packets_sent": report.packets_sent,
            "first_byte_counts": report.first_byte_counts,
            "dropped": dropped,
            "dropped_bytes": report.dropped.iter().map(|r| r.end - r.start).sum::<u64>(),
            "reordered_packets": report.reordered_packets,
            "duplicated_packets": report.duplicated_packets,
            "completions_sent": report.completions_sent,
            "commands": commands,
            "ignored_commands": report.ignored_commands,
            "packet_delay_ticks": report.packet_config.map(|c| c.delay_ticks),
        }
    })
}

fn print_line(value: &serde_json::Value) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    writeln!(out, "{value}")?;
    out.flush()?;
    Ok(())
}

/// A frame source that also writes the wire bytes of every frame it hands out to a file.
struct Recording {
    inner: Box<dyn FrameSource>,
    order: IqOrder,
    path: PathBuf,
    file: BufWriter<File>,
    bytes: Vec<u8>,
}

impl Recording {
    fn create(inner: Box<dyn FrameSource>, order: IqOrder, path: &Path) -> anyhow::Result<Self> {
        let file = File::create(path)
            .map_err(|e| usage(format!("cannot create --sent file {}: {e}", path.display())))?;
        Ok(Self {
            inner,
            order,
            path: path.to_path_buf(),
            file: BufWriter::new(file),
            bytes: Vec::new(),
        })
    }
}

impl FrameSource for Recording {
    fn layout(&self) -> FrameLayout {
        self.inner.layout()
    }

    fn read_frame(&mut self, frame: &mut AdcFrame) -> Result<FrameMeta, radar_hal::Error> {
        let meta = self.inner.read_frame(frame)?;
        self.bytes.resize(frame.layout().frame_bytes(), 0);
        radar_hal::wire::encode(frame.samples(), self.order, &mut self.bytes)?;
        self.file.write_all(&self.bytes).and_then(|()| self.file.flush()).map_err(|e| {
            radar_hal::Error::with_source(
                ErrorKind::Io,
                format!("cannot write the sent frames to {}", self.path.display()),
                e,
            )
        })?;
        Ok(meta)
    }
}
