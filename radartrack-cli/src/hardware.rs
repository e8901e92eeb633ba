//! The real capture path: the DCA1000 over UDP and, optionally, the IWR1843 over its UART.

use std::net::{IpAddr, SocketAddr};

use anyhow::Context as _;
use dca1000::{
    CaptureConfig, Dca1000, Dca1000Config, DcaCapture, StreamOrigin,
    wire::{FpgaConfig, FpgaVersion, PacketConfig},
};
use iwr1843_config::{CfgFile, Firmware, Iwr1843};
use radar_hal::RadarConfig;

use crate::{args::HardwareArgs, commands::load_cfg, exit::usage};

/// Frames queued between the receive thread and the consumer, in bytes (57 RadarTrack frames, 5.7 s).
pub(crate) const QUEUE_BUDGET_BYTES: usize = 128 << 20;

/// A brought-up capture path.
pub(crate) struct Hardware {
    pub(crate) card: Dca1000,
    pub(crate) capture: DcaCapture,
    pub(crate) radar: Option<Iwr1843>,
    pub(crate) cfg: CfgFile,
    pub(crate) config: RadarConfig,
    pub(crate) version: FpgaVersion,
    pub(crate) card_addr: SocketAddr,
}

/// The RadarTrack profile as studio_cli lines, used when no `--cfg` is given.
fn default_cfg() -> anyhow::Result<(CfgFile, RadarConfig)> {
    let config = RadarConfig::radartrack();
    let cfg = iwr1843_config::from_radar_config(&config, Firmware::StudioCli)?;
    Ok((cfg, config))
}

/// Brings the card up in TI's order (which resets the radar and the FPGA, so a configured radar is never
/// reused), opens the receive path and, with `--serial`, the radar's CLI, validating the configuration
/// for its firmware before anything is sent. Nothing is written anywhere.
pub(crate) fn bring_up(args: &HardwareArgs) -> anyhow::Result<Hardware> {
    let (cfg, config) = match &args.cfg {
        Some(path) => {
            let loaded = load_cfg(path)?;
            (loaded.cfg, loaded.config)
        }
        None => default_cfg()?,
    };
    let (radar, cfg) = match &args.serial {
        Some(port) => {
            let (radar, sent) = open_radar(port, args.firmware, &cfg, args.strict)?;
            (Some(radar), sent)
        }
        None => (None, cfg),
    };
    let host_ip: IpAddr = args.host_ip;
    let card_config = Dca1000Config {
        host_ip,
        card_ip: args.dca_ip,
        host_config_port: args.config_port,
        card_config_port: args.config_port,
        host_data_port: args.data_port,
        reset_settle: std::time::Duration::from_millis(args.reset_settle_ms),
        ..Dca1000Config::default()
    };
    let card_addr = card_config.card_addr();
    let packets = PacketConfig::with_delay_us(args.packet_delay_us)
        .map_err(|e| usage(format!("--packet-delay-us {}: {e}", args.packet_delay_us)))?;
    // Data only from the card's address (its source port learnt from its first packet).
    let mut capture_config = CaptureConfig::new(SocketAddr::new(host_ip, args.data_port), &config)
        .with_origin(StreamOrigin::AfterReset)
        .from_card(args.dca_ip);
    // A recorder must ride out a burst after a stall (the card empties its DDR buffer at line rate) and a
    // slow disk: queue up to QUEUE_BUDGET_BYTES of frames (filled only when the consumer falls behind).
    capture_config.queue_frames = (QUEUE_BUDGET_BYTES / config.frame_bytes().max(1)).clamp(8, 4096);
    let capture = DcaCapture::open(capture_config)
        .with_context(|| format!("cannot receive data on {host_ip}:{}", args.data_port))?;
    let mut card = Dca1000::open(card_config).with_context(|| {
        format!("cannot open the capture card control socket on {host_ip}:{}", args.config_port)
    })?;
    let version = card
        .bring_up(&FpgaConfig::default(), &packets)
        .with_context(|| format!("capture card at {card_addr}"))?;
    tracing::info!("capture card at {card_addr}: FPGA {version}");
    Ok(Hardware { card, capture, radar, cfg, config, version, card_addr })
}

/// Opens the radar CLI at `port`, detecting the firmware when none is given, and checks `cfg` against it.
/// Returns the radar and the configuration to send: `cfg` without the commands the firmware does not
/// implement (with one warning listing them), or with `strict` `cfg` itself, refused if it has any.
pub(crate) fn open_radar(
    port: &str,
    firmware: Option<Firmware>,
    cfg: &CfgFile,
    strict: bool,
) -> anyhow::Result<(Iwr1843, CfgFile)> {
    let radar = match firmware {
        Some(fw) => Iwr1843::open(port, fw),
        None => Iwr1843::open_detected(port),
    }
    .map_err(|e| {
        // Name the port once: most of these errors name it already.
        let named = e.to_string().contains(port);
        let e = anyhow::Error::new(e);
        if named { e } else { e.context(format!("radar CLI on {port}")) }
    })?;
    tracing::info!("radar CLI on {port}: {} firmware", radar.firmware().name());
    let cfg = crate::commands::cfg::lenient_for(cfg, radar.firmware(), strict);
    let violations = iwr1843_config::validate(&cfg, radar.firmware());
    if let Some(first) = violations.first() {
        return Err(usage(format!(
            "the configuration breaks {} limit(s) of the {} firmware on {port}, nothing was sent; the first: {}",
            violations.len(),
            radar.firmware().name(),
            crate::commands::info::describe(first)
        )));
    }
    Ok((radar, cfg))
}

impl Hardware {
    /// Starts recording on the card, then configures and starts the radar (the card first, so the byte
    /// stream begins on a frame boundary).
    pub(crate) fn start(&mut self) -> anyhow::Result<()> {
        self.card.record_start().with_context(|| format!("capture card at {}", self.card_addr))?;
        if let Some(radar) = &mut self.radar {
            let path = radar.path().to_owned();
            radar
                .send_cfg(&self.cfg, |cmd, answer| {
                    tracing::info!("{}: {} -> {answer}", cmd.line_no, cmd.value)
                })
                .with_context(|| format!("radar CLI on {path}"))?;
        } else {
            tracing::warn!("no --serial: waiting for data from a radar started elsewhere");
        }
        Ok(())
    }

    /// Stops the radar and the card; both are attempted even if the first fails.
    pub(crate) fn stop(&mut self) -> anyhow::Result<()> {
        let radar = match &mut self.radar {
            Some(radar) => {
                radar.transport().stop_sensor().map(|_| ()).context("cannot stop the radar")
            }
            None => Ok(()),
        };
        let card = self
            .card
            .record_stop()
            .with_context(|| format!("cannot stop the capture card at {}", self.card_addr));
        self.capture.stop();
        radar.and(card)
    }
}
